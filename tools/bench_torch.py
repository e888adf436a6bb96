#!/usr/bin/python3
"""The kernel benchmarks of benchmarks/kernels.cpp, in PyTorch (float32, CPU).

Same shapes and the same operations, same names, so tools/compare_benchmarks.py can put the
two side by side. Each benchmark is warmed up, then timed in `--repetitions` runs of a fixed
iteration count chosen so one run lasts about `--min-time` seconds; the JSON holds the median
and every run's ns per iteration, plus the GEMM rate in GFLOP/s counted as in kernels.cpp.

Run it with Debian's interpreter, which has python3-torch: /usr/bin/python3 tools/bench_torch.py
Debian's torch calls whatever libblas.so.3 resolves to (update-alternatives); the JSON records
the BLAS library actually mapped into the process, its thread count and core type.

Differences from the hyperx benchmarks, by necessity:
  * nn.GRU has no reset masks, so the torch GRU sequence runs without them (hyperx's do the
    extra per-step multiply).
  * torch is row-major. The GEMMs use torch.mm on the transposed operands (n x k times k x m),
    which is the same memory layout as Eigen's column-major m x k times k x n and reaches
    the BLAS as the same column-major sgemm call.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from torch_bench_common import (add_timing_arguments, context, emit, measure,  # noqa: E402
                                prepare, selected, set_thread_environment)


def parse_args():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("threads", nargs="?", type=int, default=1,
                   help="torch.set_num_threads and OPENBLAS_NUM_THREADS (default 1)")
    p.add_argument("--blas-threads", type=int, default=0,
                   help="OPENBLAS_NUM_THREADS if different from the torch threads (default: same)")
    add_timing_arguments(p, repetitions=5, min_time=0.5, warmup=0.3,
                         min_time_help="seconds per timed run, as Google Benchmark's min time")
    return p.parse_args()


ARGS = parse_args()
set_thread_environment(ARGS.threads, ARGS.blas_threads)  # before importing torch

import torch  # noqa: E402

# Treasure Mountain preset, as benchmarks/kernels.cpp.
ENVS, GRU_INPUT, GRU_HIDDEN, STEPS, VAE_BATCH = 16, 64, 128, 100, 15
PPO_MINIBATCH, POLICY_WIDTHS, ADAM_PARAMS = 300, (54, 128, 128, 128), 200_000


def gemm_flops(m, k, n):
    return 2.0 * m * k * n


def gru_forward_flops(steps, batch):
    return gemm_flops(3 * GRU_HIDDEN, GRU_INPUT, steps * batch) + gemm_flops(
        3 * GRU_HIDDEN, GRU_HIDDEN, steps * batch)


def gemm_case(m, k, n):
    # (n x k)(k x m): the same memory as Eigen's column-major (m x k)(k x n), see the docstring.
    b_t = torch.rand(n, k) * 2 - 1
    a_t = torch.rand(k, m) * 2 - 1
    c_t = torch.empty(n, m)
    return (lambda: torch.mm(b_t, a_t, out=c_t)), n, gemm_flops(m, k, n)


def gru_forward_case():
    gru = torch.nn.GRU(GRU_INPUT, GRU_HIDDEN)
    x = (torch.rand(STEPS, VAE_BATCH, GRU_INPUT) * 2 - 1).requires_grad_()
    h0 = torch.zeros(1, VAE_BATCH, GRU_HIDDEN)
    # Autograd on, so the forward keeps what backward needs, as hyperx's cache does.
    return (lambda: gru(x, h0)), STEPS * VAE_BATCH, gru_forward_flops(STEPS, VAE_BATCH)


def gru_backward_case():
    gru = torch.nn.GRU(GRU_INPUT, GRU_HIDDEN)
    x = (torch.rand(STEPS, VAE_BATCH, GRU_INPUT) * 2 - 1).requires_grad_()
    h0 = torch.zeros(1, VAE_BATCH, GRU_HIDDEN)
    out, _ = gru(x, h0)
    dout = torch.rand_like(out) * 2 - 1

    # One forward graph, replayed: parameter gradients and dL/dx accumulate, as in hyperx.
    def run():
        out.backward(dout, retain_graph=True)

    return run, STEPS * VAE_BATCH, 2.0 * gru_forward_flops(STEPS, VAE_BATCH)


def gru_step_case():
    cell = torch.nn.GRUCell(GRU_INPUT, GRU_HIDDEN)
    x = torch.rand(ENVS, GRU_INPUT) * 2 - 1
    state = {"h": torch.zeros(ENVS, GRU_HIDDEN)}

    def run():
        with torch.no_grad():  # acting: no graph, like Gru::step
            state["h"] = cell(x, state["h"])

    return run, ENVS, gru_forward_flops(1, ENVS)


def mlp_case():
    layers = []
    for i in range(len(POLICY_WIDTHS) - 1):
        layers += [torch.nn.Linear(POLICY_WIDTHS[i], POLICY_WIDTHS[i + 1]), torch.nn.Tanh()]
    mlp = torch.nn.Sequential(*layers)
    x = torch.rand(PPO_MINIBATCH, POLICY_WIDTHS[0]) * 2 - 1  # no grad: no dL/dx, as in hyperx
    dy = torch.rand(PPO_MINIBATCH, POLICY_WIDTHS[-1]) * 2 - 1

    def run():
        mlp(x).backward(dy)

    flops = 0.0
    for i in range(len(POLICY_WIDTHS) - 1):
        layer = gemm_flops(POLICY_WIDTHS[i + 1], POLICY_WIDTHS[i], PPO_MINIBATCH)
        flops += 2 * layer + (layer if i > 0 else 0)
    return run, PPO_MINIBATCH, flops


def adam_case():
    # One flat tensor, like hyperx's parameter arena.
    p = torch.nn.Parameter(torch.rand(ADAM_PARAMS) * 2 - 1)
    p.grad = (torch.rand(ADAM_PARAMS) * 2 - 1) * 1e-2
    opt = torch.optim.Adam([p], lr=1e-3)
    return opt.step, ADAM_PARAMS, 0.0


CASES = [
    ("BM_Gemm/decoder_grid_64x105x151500", lambda: gemm_case(64, 105, 151500)),
    ("BM_Gemm/decoder_grid_32x64x151500", lambda: gemm_case(32, 64, 151500)),
    ("BM_Gemm/gru_input_proj_384x64x1500", lambda: gemm_case(384, 64, 1500)),
    ("BM_Gemm/gru_recurrent_step_384x128x16", lambda: gemm_case(384, 128, 16)),
    ("BM_GruForward/I64_H128_T100_B15_masks", gru_forward_case),
    ("BM_GruBackward/I64_H128_T100_B15_masks", gru_backward_case),
    ("BM_GruStep/I64_H128_B16", gru_step_case),
    ("BM_MlpForwardBackward/54x128x128x128_tanh_N300", mlp_case),
    ("BM_AdamStep/200000_params", adam_case),
]
NOTES = {
    "BM_GruForward/I64_H128_T100_B15_masks": "torch nn.GRU: no reset masks",
    "BM_GruBackward/I64_H128_T100_B15_masks": "torch nn.GRU: no reset masks",
    "BM_GruStep/I64_H128_B16": "torch nn.GRUCell under no_grad",
}


def main():
    # Frees one 16 MB block first: until glibc has raised its mmap threshold, every 800 KB
    # temporary of torch's Adam costs page faults (measured: ~4 ms instead of ~0.2 ms per step).
    prepare(ARGS.threads, free_large_block=True)
    results = []
    for name, make in selected(CASES, ARGS.filter):
        fn, items, flops = make()
        median, samples, iterations, _ = measure(fn, ARGS.warmup, ARGS.min_time, ARGS.repetitions,
                                                 per_ns=1, min_warmup_calls=1)
        entry = {"name": name, "median_ns": median, "samples_ns": samples,
                 "iterations": iterations, "items_per_second": items / (median * 1e-9)}
        if flops > 0:
            entry["GFLOP_per_s"] = flops / median  # flop per ns = GFLOP/s
        if name in NOTES:
            entry["note"] = NOTES[name]
        results.append(entry)
        rate = f"  {entry['GFLOP_per_s']:8.2f} GFLOP/s" if flops > 0 else ""
        print(f"{name:<52} {median / 1e3:12.1f} us{rate}", file=sys.stderr)
    emit({"context": context(ARGS), "benchmarks": results}, ARGS.out)


if __name__ == "__main__":
    main()
