#!/usr/bin/python3
"""benchmarks/bonus.cpp in plain PyTorch (float32, CPU): the HyperX hyper-state novelty bonus
(RND with a random prior) at the Treasure Mountain preset.

Shapes as benchmarks/bonus.cpp: hyper-states of state 4 and belief 50 (mean and logvar of a
latent of 25); one prior and one predictor, both [256, 256] with output 128; the prior embeds
each part to 64 (Linear), ReLU over the concatenation, ReLU layers, linear output, every
parameter multiplied by 10; the predictor is a ReLU MLP on the concatenated parts; Adam with
lr 1e-4. These are the structures of the reference's exploration/rnd (RNDPriorNetwork,
RNDPredictorNetwork, RNDRewardBonus), written here as separate modules.

Timed:
  bonus/rollout_2400             the bonus of one rollout batch of 2400 hyper-states (16
                                 environments x 150 steps) under no_grad: prior and predictor
                                 forward, mean over outputs of the squared difference;
  bonus/rollout_2400_with_stats  the same after merging the batch into each part's running
                                 mean and variance (float32 tensors, torch's unbiased batch
                                 variance), as the reference's reward(update_normalisation=True)
                                 does with every rollout;
  update/batch_121               one predictor update on 121 hyper-states (11 x 11, the
                                 reference's draw for rnd_batch_size 128) as the reference
                                 does it: the prior's parameters keep requires_grad (the
                                 reference only calls eval() on it) and its forward is not
                                 under no_grad, so backward also runs through the prior and
                                 accumulates its gradients; MSE, zero_grad, backward, Adam;
  update_frozen_prior/batch_121  the same with the prior under no_grad, as hyperx's
                                 RndEnsemble::update computes it (the predictor's step is
                                 identical).

Each benchmark is warmed up, then timed in `--repetitions` runs of at least `--min-time`
seconds (at least one call); the median (and the spread) of the per-call times is reported.

Run it with Debian's interpreter, which has python3-torch:
  /usr/bin/python3 tools/bench_torch_bonus.py 1 [--out torch_bonus1.json]
  /usr/bin/python3 tools/bench_torch_bonus.py 2
Debian's torch calls whatever libblas.so.3 resolves to (update-alternatives); the output
records the BLAS library actually mapped into the process (/proc/self/maps), its thread count
and core type, and the environment variables below.

Two settings of the environment change these timings a lot on Linux with glibc, so compare
like with like:
  * glibc's malloc returns large freed blocks to the system (mmap threshold, heap trimming),
    so the rollout batch's activations (2400 x 256 floats, 2.4 MB each) are page-faulted
    afresh on every call; MALLOC_MMAP_THRESHOLD_=1000000000 MALLOC_TRIM_THRESHOLD_=1000000000
    keep them in the heap (this affects benchmarks/bonus.cpp in the same way);
  * with 2 threads, GNU OpenMP's worker spins (OMP_WAIT_POLICY active by default) while
    OpenBLAS's own 2 threads run the GEMMs: 3 busy threads on 2 cores. OMP_WAIT_POLICY=PASSIVE
    avoids that.
"""

import argparse
import json
import os
import platform
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from torch_bench_common import (add_timing_arguments, blas_info, selected,  # noqa: E402
                                set_thread_environment)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("threads", nargs="?", type=int, default=1,
                   help="torch.set_num_threads and OPENBLAS_NUM_THREADS (default 1)")
    add_timing_arguments(p, repetitions=7, min_time=1.0, warmup=1.0,
                         out_help="write the results as JSON here")
    return p.parse_args(argv)


if __name__ == "__main__":
    ARGS = parse_args()
    set_thread_environment(ARGS.threads)  # before importing torch

import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402
from torch import nn  # noqa: E402

# Treasure Mountain preset (hyperx::bonus::BonusConfig's defaults, the reference's
# config/treasure_hunt/args_treasure_hyperx.py).
STATE, LATENT = 4, 25
BELIEF = 2 * LATENT
LAYERS, OUTPUT, EMBEDDING, WEIGHT_SCALE, LR = [256, 256], 128, 64, 10.0, 1e-4
ROLLOUT, UPDATE = 16 * 150, 11 * 11
PRIOR_PARAMETERS, PREDICTOR_PARAMETERS = 135296, 112768  # hyperx's arena sizes
# Recorded with the results: they change the timings (see the module's docstring).
ENVIRONMENT = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "OMP_WAIT_POLICY",
               "MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")


def mlp(widths):
    return nn.ModuleList(nn.Linear(a, b) for a, b in zip(widths[:-1], widths[1:]))


def relu_layers(layers, h):
    for i, layer in enumerate(layers):
        h = layer(h)
        if i + 1 < len(layers):
            h = F.relu(h)
    return h


class Prior(nn.Module):
    """Per-part embeddings, ReLU over their concatenation, ReLU layers, linear output."""

    def __init__(self, part_dims):
        super().__init__()
        self.embed = nn.ModuleList(nn.Linear(d, EMBEDDING) for d in part_dims)
        self.layers = mlp([EMBEDDING * len(part_dims)] + LAYERS + [OUTPUT])
        with torch.no_grad():
            for p in self.parameters():
                p.mul_(WEIGHT_SCALE)
        self.eval()  # as the reference: eval mode, parameters still require grad

    def forward(self, parts):
        return relu_layers(self.layers, F.relu(torch.cat([e(x) for e, x in zip(self.embed, parts)], -1)))


class Predictor(nn.Module):
    """A ReLU MLP on the concatenated parts."""

    def __init__(self, part_dims):
        super().__init__()
        self.layers = mlp([sum(part_dims)] + LAYERS + [OUTPUT])

    def forward(self, parts):
        return relu_layers(self.layers, torch.cat(parts, -1))


class RunningMeanStd:
    """Per-feature running mean and variance, merged batch by batch (float32 tensors)."""

    def __init__(self, dim):
        self.mean, self.var, self.count = torch.zeros(dim), torch.ones(dim), 1e-4

    def update(self, x):
        b_mean, b_var, b_count = x.mean(dim=0), x.var(dim=0), x.shape[0]
        delta = b_mean - self.mean
        total = self.count + b_count
        self.mean = self.mean + delta * b_count / total
        m2 = self.var * self.count + b_var * b_count + delta.pow(2) * self.count * b_count / total
        self.var, self.count = m2 / total, total


def hyper_states(n, gen):
    state = torch.rand(n, STATE, generator=gen) * 2 - 1
    mean = torch.rand(n, LATENT, generator=gen) * 3 - 1.5
    logvar = torch.rand(n, LATENT, generator=gen) * 2 - 3
    return [state, torch.cat([mean, logvar], -1)]


class Rnd:
    def __init__(self, seed):
        torch.manual_seed(seed)
        dims = [STATE, BELIEF]
        self.prior, self.predictor = Prior(dims), Predictor(dims)
        self.optimiser = torch.optim.Adam(self.predictor.parameters(), lr=LR)
        self.rms = [RunningMeanStd(d) for d in dims]
        n_prior = sum(p.numel() for p in self.prior.parameters())
        n_predictor = sum(p.numel() for p in self.predictor.parameters())
        assert (n_prior, n_predictor) == (PRIOR_PARAMETERS, PREDICTOR_PARAMETERS), \
            f"{n_prior}, {n_predictor} parameters; hyperx has {PRIOR_PARAMETERS}, {PREDICTOR_PARAMETERS}"

    def bonus(self, parts, update_statistics):
        with torch.no_grad():
            if update_statistics:
                for rms, x in zip(self.rms, parts):
                    rms.update(x)
            return (self.prior(parts) - self.predictor(parts)).pow(2).mean(dim=-1).unsqueeze(-1)

    def update(self, parts, frozen_prior):
        if frozen_prior:
            with torch.no_grad():
                target = self.prior(parts)
        else:
            target = self.prior(parts)
        loss = (target - self.predictor(parts)).pow(2).mean(dim=1).mean(dim=0)
        self.optimiser.zero_grad()
        loss.backward()
        self.optimiser.step()
        return loss


def cases():
    gen = torch.Generator().manual_seed(2)
    rollout, batch = hyper_states(ROLLOUT, gen), hyper_states(UPDATE, gen)
    rnd = Rnd(1)
    return {
        "bonus/rollout_2400": (lambda: rnd.bonus(rollout, False), ROLLOUT),
        "bonus/rollout_2400_with_stats": (lambda: rnd.bonus(rollout, True), ROLLOUT),
        "update/batch_121": (lambda: rnd.update(batch, False), UPDATE),
        "update_frozen_prior/batch_121": (lambda: rnd.update(batch, True), UPDATE),
    }


def measure(fn, warmup, min_time, repetitions):
    """Per-call wall and process CPU seconds of each timed run, after `warmup` seconds."""
    end = time.perf_counter() + warmup
    while time.perf_counter() < end:
        fn()
    runs, cpu = [], []
    for _ in range(repetitions):
        calls, start, start_cpu = 0, time.perf_counter(), time.process_time()
        while True:
            fn()
            calls += 1
            elapsed = time.perf_counter() - start
            if elapsed >= min_time:
                break
        runs.append(elapsed / calls)
        cpu.append((time.process_time() - start_cpu) / calls)
    return runs, cpu


def cpu_name():
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor()


def main():
    torch.set_num_threads(ARGS.threads)
    torch.set_grad_enabled(True)
    results = {}
    all_cases = cases()  # loads OpenBLAS (the first GEMM) before the report below
    all_cases["bonus/rollout_2400"][0]()
    blas = blas_info(key="mapped", resolve_links=True)
    assert any("openblas" in p for p in blas["mapped"]), f"OpenBLAS is not loaded: {blas}"
    env = {k: os.environ.get(k) for k in ENVIRONMENT}
    header = {"torch": torch.__version__, "threads": torch.get_num_threads(), "cpu": cpu_name(),
              "load_average": os.getloadavg(), "blas": blas, "environment": env}
    print(json.dumps(header, indent=1))
    for name, (fn, items) in selected(all_cases.items(), ARGS.filter):
        runs, cpu = measure(fn, ARGS.warmup, ARGS.min_time, ARGS.repetitions)
        median = statistics.median(runs)
        # CPU / wall: about 1 for one thread when nothing else competes for the core.
        load = statistics.median(c / r for c, r in zip(cpu, runs))
        results[name] = {"median_s": median, "min_s": min(runs), "max_s": max(runs),
                         "runs_s": runs, "cpu_s": cpu, "cpu_per_wall": load, "items": items,
                         "items_per_s": items / median}
        print(f"{name:32s} median {median * 1e3:9.3f} ms  (min {min(runs) * 1e3:.3f}, "
              f"max {max(runs) * 1e3:.3f})  {items / median / 1e3:8.1f}k items/s  "
              f"cpu/wall {load:.2f}", flush=True)
    header["load_average_after"] = os.getloadavg()
    if ARGS.out:
        with open(ARGS.out, "w") as f:
            json.dump({**header, "results": results}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
