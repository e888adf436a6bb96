"""What the PyTorch benchmarks (tools/bench_torch*.py) share: thread setup, timing, the BLAS
report, the run context and the JSON output.

This module does not import torch at load time: the benchmarks call set_thread_environment
before torch is imported (the BLAS sizes its thread pool when it is loaded), and the functions
below that need torch import it when they run, after the benchmark has.
"""

import ctypes
import json
import os
import platform
import re
import resource
import statistics
import sys
import time


def add_timing_arguments(parser, repetitions, min_time, warmup,
                         min_time_help="seconds per timed run, at least one call",
                         out_help="write the JSON here (default: stdout only)"):
    """The options every benchmark script takes, with its own defaults."""
    parser.add_argument("--repetitions", type=int, default=repetitions,
                        help=f"timed runs per benchmark (default {repetitions})")
    parser.add_argument("--min-time", type=float, default=min_time,
                        help=f"{min_time_help} (default {min_time})")
    parser.add_argument("--warmup", type=float, default=warmup,
                        help=f"seconds of warm-up (default {warmup})")
    parser.add_argument("--filter", default="", help="regular expression on benchmark names")
    parser.add_argument("--out", default="", help=out_help)


def set_thread_environment(threads, blas_threads=None):
    """OPENBLAS_NUM_THREADS (blas_threads, or threads if not given) and OMP_NUM_THREADS.

    Call before importing torch: OpenBLAS sizes its thread pool when it is loaded, and
    torch.set_num_threads does not reach a generic (non-MKL) BLAS.
    """
    os.environ["OPENBLAS_NUM_THREADS"] = str(blas_threads or threads)
    os.environ["OMP_NUM_THREADS"] = str(threads)


def prepare(threads, free_large_block=False):
    """Thread count, seed 1, the BLAS loaded (one small GEMM) before blas_info.

    free_large_block: free one 16 MB block first. glibc serves blocks above its mmap threshold
    (initially 128 KiB) with fresh mmap pages and raises the threshold (up to 32 MiB) when such
    a block is freed; until then every large temporary (e.g. torch's Adam's 800 KB ones) costs
    page faults on every call. Any real training process has long passed this point. Blocks
    above 32 MiB are always fresh mmaps, in training as in a benchmark.
    """
    import torch

    torch.set_num_threads(threads)
    torch.manual_seed(1)
    torch.mm(torch.rand(64, 64), torch.rand(64, 64))
    if free_large_block:
        del_me = torch.empty(4 << 20)
        del_me.fill_(0)
        del del_me


def measure(fn, warmup, min_time, repetitions, per_ns=1e-9, min_warmup_calls=2):
    """Per-call times of fn in `repetitions` timed runs of a fixed iteration count, after a
    warm-up of `warmup` seconds (and at least `min_warmup_calls` calls) that also chooses the
    count so that one run lasts about `min_time` seconds (at least one call).

    Times are wall clock, in ns times per_ns (1e-9: seconds; 1: ns). Returns the median, every
    run's per-call time, the iteration count, and the user and system CPU seconds and minor
    page faults per call over the timed runs.
    """
    deadline = time.perf_counter() + warmup
    calls = 0
    start = time.perf_counter()
    while True:
        fn()
        calls += 1
        if time.perf_counter() >= deadline and calls >= min_warmup_calls:
            break
    per_call = (time.perf_counter() - start) / calls
    iterations = max(1, int(min_time / per_call))
    samples = []
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    for _ in range(repetitions):
        t0 = time.perf_counter_ns()
        for _ in range(iterations):
            fn()
        samples.append((time.perf_counter_ns() - t0) * per_ns / iterations)
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    n = repetitions * iterations
    usage = {"user_s": (r1.ru_utime - r0.ru_utime) / n, "sys_s": (r1.ru_stime - r0.ru_stime) / n,
             "minor_faults": (r1.ru_minflt - r0.ru_minflt) / n}
    return statistics.median(samples), samples, iterations, usage


def blas_info(key="mapped_libraries", resolve_links=False):
    """The BLAS shared objects mapped into this process (from /proc/self/maps, under `key`,
    their real paths if resolve_links), and OpenBLAS's own report if it is loaded."""
    libs = set()
    with open("/proc/self/maps") as maps:
        for line in maps:
            fields = line.split()
            path = fields[-1] if len(fields) >= 6 else ""
            if re.search(r"blas|lapack|mkl", os.path.basename(path)):
                libs.add(os.path.realpath(path) if resolve_links else path)
    info = {key: sorted(libs)}
    for path in sorted(libs):
        if "openblas" in os.path.basename(path):
            lib = ctypes.CDLL(path)
            lib.openblas_get_config.restype = ctypes.c_char_p
            lib.openblas_get_corename.restype = ctypes.c_char_p
            info["openblas_config"] = lib.openblas_get_config().decode()
            info["openblas_core"] = lib.openblas_get_corename().decode()
            info["openblas_num_threads"] = lib.openblas_get_num_threads()
    return info


def context(args, **extra):
    """The JSON "context" of a run: torch, Python, threads, the timing options, load average,
    date, then `extra` in the order given, then the BLAS report."""
    import torch

    with open("/proc/loadavg") as f:
        load = f.read().split()[:3]
    return {
        "torch_version": torch.__version__,
        "python": sys.executable + " " + platform.python_version(),
        "torch_num_threads": torch.get_num_threads(),
        "requested_threads": args.threads,
        "repetitions": args.repetitions,
        "min_time_s": args.min_time,
        "load_avg": load,
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        **extra,
        "blas": blas_info(),
    }


def selected(cases, pattern):
    """The (name, case) pairs whose name matches the regular expression (all for "")."""
    regex = re.compile(pattern)
    return [(name, case) for name, case in cases if regex.search(name)]


def run_cases(cases, args, name_width, with_usage=False):
    """Time every selected case; make() returns (fn, items). Entries in ms, one line each on
    stderr; with_usage adds the CPU time and page faults per call."""
    results = []
    for name, make in selected(cases, args.filter):
        fn, items = make()
        median, samples, iterations, usage = measure(fn, args.warmup, args.min_time,
                                                     args.repetitions)
        entry = {"name": name, "median_ms": median * 1e3,
                 "samples_ms": [s * 1e3 for s in samples], "iterations": iterations,
                 "items_per_second": items / median}
        spread = (max(samples) - min(samples)) / median * 100
        line = f"{name:<{name_width}} {median * 1e3:10.3f} ms  (x{iterations}, spread {spread:4.1f}%"
        if with_usage:
            entry["per_call"] = {"user_ms": usage["user_s"] * 1e3, "sys_ms": usage["sys_s"] * 1e3,
                                 "minor_faults": usage["minor_faults"]}
            line += (f"; per call user {usage['user_s'] * 1e3:.3f} ms, sys "
                     f"{usage['sys_s'] * 1e3:.3f} ms, {usage['minor_faults']:.0f} page faults")
        results.append(entry)
        print(line + ")", file=sys.stderr)
    return results


def emit(report, out=""):
    """The report as indented JSON on stdout, and into the file `out` if given."""
    text = json.dumps(report, indent=2)
    if out:
        with open(out, "w") as f:
            f.write(text + "\n")
    print(text)
