#!/usr/bin/env python3
"""Markdown tables from benchmark JSON: hyperx (Google Benchmark) next to PyTorch, and the
Eigen-vs-OpenBLAS GEMM table. Standard library only.

  tools/compare_benchmarks.py kernels.json --torch "torch 1 thread=torch1.json" \
      --torch "torch 2 threads=torch2.json" [--blas "default core=gemm_blas.json" ...]

kernels.json and gemm_blas.json come from --benchmark_out=FILE --benchmark_out_format=json;
with --benchmark_repetitions the median aggregate is used, otherwise the single run. The torch
files come from tools/bench_torch.py --out FILE.
"""

import argparse
import json
import re


def load_google(path):
    """{name: (ns per iteration, GFLOP/s or None)}, preferring the median aggregate."""
    with open(path) as f:
        data = json.load(f)
    scale = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}
    found, medians = {}, {}
    for b in data["benchmarks"]:
        name = re.sub(r"/(real_time|min_time:[0-9.]+)", "", b.get("run_name", b["name"]))
        value = (b["real_time"] * scale[b["time_unit"]], b.get("GFLOP"))
        if b.get("run_type") == "aggregate":
            if b.get("aggregate_name") == "median":
                medians[name] = value
        else:
            found.setdefault(name, value)
    found.update(medians)
    return found, data.get("context", {})


def load_any(path):
    """bench_torch.py output, or any Google Benchmark JSON (e.g. the EIGEN_USE_BLAS build)."""
    with open(path) as f:
        data = json.load(f)
    if data["benchmarks"] and "median_ns" in data["benchmarks"][0]:
        return {b["name"]: (b["median_ns"], b.get("GFLOP_per_s")) for b in data["benchmarks"]}
    return load_google(path)[0]


def fmt_time(ns):
    if ns is None:
        return "-"
    if ns >= 1e6:
        return f"{ns / 1e6:.2f} ms"
    if ns >= 1e5:
        return f"{ns / 1e3:.0f} µs"
    return f"{ns / 1e3:.1f} µs"


def fmt_rate(g):
    return "-" if g is None else f"{g:.1f}"


def labelled(spec):
    label, _, path = spec.partition("=")
    if not path:
        raise argparse.ArgumentTypeError(f"expected LABEL=PATH, got {spec!r}")
    return label, path


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("kernels", nargs="?", help="hyperx_kernel_benchmarks JSON")
    p.add_argument("--torch", type=labelled, action="append", default=[],
                   help="LABEL=bench_torch.py JSON, or another Google Benchmark JSON (repeatable)")
    p.add_argument("--blas", type=labelled, action="append", default=[],
                   help="LABEL=hyperx_gemm_blas_benchmarks JSON (repeatable)")
    args = p.parse_args()

    if args.kernels:
        hx, _ = load_google(args.kernels)
        torch = [(label, load_any(path)) for label, path in args.torch]
        head = ["Benchmark", "hyperx", "GFLOP/s"]
        for label, _ in torch:
            head += [label, "GFLOP/s", "time / hyperx"]
        print("| " + " | ".join(head) + " |")
        print("|" + "|".join(["---"] + ["--:"] * (len(head) - 1)) + "|")
        for name, (ns, gf) in hx.items():
            row = [f"`{name}`", fmt_time(ns), fmt_rate(gf)]
            for _, results in torch:
                t_ns, t_gf = results.get(name, (None, None))
                ratio = f"{t_ns / ns:.2f}x" if t_ns else "-"
                row += [fmt_time(t_ns), fmt_rate(t_gf), ratio]
            print("| " + " | ".join(row) + " |")
        print()

    if args.blas:
        # Rows: shapes; columns: each file's benchmark families (BM_Gemm = Eigen).
        # Eigen's column comes from the first file only: OPENBLAS_CORETYPE does not touch it.
        columns, rows = [], {}
        for i, (label, path) in enumerate(args.blas):
            results, _ = load_google(path)
            for name, (ns, gf) in results.items():
                family, _, shape = name.partition("/")
                if family == "BM_Gemm":
                    if i > 0:
                        continue
                    column = "Eigen"
                else:
                    column = family.replace("BM_Gemm", "").replace("_", " ") + f" ({label})"
                if column not in columns:
                    columns.append(column)
                rows.setdefault(shape, {})[column] = (ns, gf)
        print("| GEMM (m x k x n) | " + " | ".join(columns) + " |")
        print("|---|" + "|".join(["--:"] * len(columns)) + "|")
        for shape, cells in rows.items():
            row = [f"`{shape}`"]
            for c in columns:
                ns, gf = cells.get(c, (None, None))
                row.append(f"{fmt_time(ns)} ({fmt_rate(gf)} GFLOP/s)" if ns else "-")
            print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
