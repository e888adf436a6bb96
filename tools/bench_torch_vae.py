#!/usr/bin/python3
"""benchmarks/vae_update.cpp in plain PyTorch (float32, CPU): the VariBAD belief model at the
Treasure Mountain preset.

Timed, with the shapes of vae_update.cpp:
  update/<grid>     one VAE update: encoder over 15 trajectories of H = 100 (prior + 100
                    beliefs each), one reparameterised sample per belief, the reward and state
                    decoders on all 101 ELBO terms x 100 transitions x 15 trajectories
                    (151,500 decodes per decoder), KL to the previous belief, backward, Adam
                    (lr 1e-3) over encoder and decoders.
  encoder_step      one encoder step for 16 environments under no_grad (embed, one GRU step,
                    mean/logvar heads; no sampling).
  reencode_running  re-encoding the running trajectories of 16 environments, 60 steps each,
                    zero-padded to H = 100, under no_grad, then picking each one's current
                    belief and hidden state.

The ELBO has the semantics of the reference's VaribadVAE.compute_loss (vae_avg_elbo_terms
True: mean over ELBO terms; vae_avg_reconstruction_terms False: sum over decodes; mean over
trajectories; KL mean over terms, summed over trajectories; rewards divided by
max(1, max |r|); total = rew + state + kl, all coefficients 1). The reward decoder sees
[z; e(s'); e(a); e(s)] with one state feature extractor for both states, the state decoder
[z; e(s); e(a)]. Three ways to evaluate the decoder grid, all the same loss:
  reference   as the reference code: the raw inputs are expanded to (101, 100, 15, dim) and
              embedded once per pair;
  naive       as hyperx's GridMode::Naive: embeddings once per transition, [z; e] materialised
              per pair, the first layer one GEMM over all pairs;
  factorised  as hyperx's GridMode::Factorised: first layer W [z; e] + b = W_z z + (W_e e + b),
              each side once, broadcast-added over the grid (autograd does the rest).
At startup the three are checked against each other (loss and every gradient) on one batch.

Module and attribute names follow the reference (models/encoder.py, models/decoder.py), so its
state_dict loads into these modules unchanged.

Allocation can matter more than arithmetic here. Torch's CPU allocator is glibc malloc, which
serves blocks above its mmap threshold (adaptive, at most 32 MiB; the grid's activations, e.g.
(101, 100, 15, 64) floats, are 39 MB) with fresh mmap pages and unmaps them when freed, so an
update can pay first-touch page faults on several hundred MB (the JSON records page faults and
user/system time per call). Where faults are
expensive (a virtual machine) this can dominate; glibc's own switches keep freed memory in the
heap instead:
  MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736 /usr/bin/python3 tools/bench_torch_vae.py 1
(the same variables reach any glibc program, e.g. benchmarks/vae_update.cpp, whose naive grid
materialises a 64 MB input matrix per update).

Run it with Debian's interpreter, which has python3-torch:
  /usr/bin/python3 tools/bench_torch_vae.py 1 [--out torch_vae1.json]
  /usr/bin/python3 tools/bench_torch_vae.py 2
Debian's torch calls whatever libblas.so.3 resolves to (update-alternatives); the JSON records
the BLAS library actually mapped into the process, its thread count and core type.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from torch_bench_common import (add_timing_arguments, context, emit, prepare,  # noqa: E402
                                run_cases, set_thread_environment)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("threads", nargs="?", type=int, default=1,
                   help="torch.set_num_threads and OMP_NUM_THREADS (default 1)")
    p.add_argument("--blas-threads", type=int, default=None,
                   help="OPENBLAS_NUM_THREADS (default: the same as threads)")
    add_timing_arguments(p, repetitions=5, min_time=1.0, warmup=1.0)
    return p.parse_args(argv)


if __name__ == "__main__":
    ARGS = parse_args()
    set_thread_environment(ARGS.threads, ARGS.blas_threads)  # before importing torch

import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402
from torch import nn  # noqa: E402

# Treasure Mountain preset, as benchmarks/vae_update.cpp and hyperx::vae::VaeConfig's defaults.
H, TRAJS, ENVS, RUNNING_STEPS = 100, 15, 16, 60
STATE_DIM, ACTION_DIM = 4, 2
ACTION_EMB, STATE_EMB, REWARD_EMB = 16, 32, 16
GRU_HIDDEN, LATENT = 128, 25
REWARD_LAYERS, STATE_LAYERS = (64, 32), (64, 32)
LR = 1e-3
GRIDS = ("reference", "naive", "factorised")


# ---- the model ------------------------------------------------------------------------------

class FeatureExtractor(nn.Module):
    """relu(Linear(x)), under the reference's attribute name `fc`."""

    def __init__(self, inp, out):
        super().__init__()
        self.fc = nn.Linear(inp, out)

    def forward(self, x):
        return F.relu(self.fc(x))


class Encoder(nn.Module):
    """q(m | tau_:t): embeddings of (a_t, s_{t+1}, r_{t+1}), a GRU, linear mean/logvar heads."""

    def __init__(self):
        super().__init__()
        self.state_encoder = FeatureExtractor(STATE_DIM, STATE_EMB)
        self.action_encoder = FeatureExtractor(ACTION_DIM, ACTION_EMB)
        self.reward_encoder = FeatureExtractor(1, REWARD_EMB)
        self.gru = nn.GRU(ACTION_EMB + STATE_EMB + REWARD_EMB, GRU_HIDDEN, num_layers=1)
        for name, p in self.gru.named_parameters():  # the reference's initialisation
            if "bias" in name:
                nn.init.constant_(p, 0)
            else:
                nn.init.orthogonal_(p)
        self.fc_mu = nn.Linear(GRU_HIDDEN, LATENT)
        self.fc_logvar = nn.Linear(GRU_HIDDEN, LATENT)

    def embed(self, actions, states, rewards):
        return torch.cat((self.action_encoder(actions), self.state_encoder(states),
                          self.reward_encoder(rewards)), dim=-1)

    def sequence(self, actions, states, rewards):
        """(T, B, .) inputs -> mean, logvar, hidden of the T + 1 beliefs (b_0 the prior)."""
        x = self.embed(actions, states, rewards)
        h0 = x.new_zeros(1, x.shape[1], GRU_HIDDEN)
        out, _ = self.gru(x, h0)
        g = torch.cat((h0, out))
        return self.fc_mu(g), self.fc_logvar(g), g

    def step(self, actions, states, rewards, hidden):
        """(B, .) inputs, hidden (1, B, H) -> mean, logvar, new hidden."""
        x = self.embed(actions, states, rewards).unsqueeze(0)
        _, hidden = self.gru(x, hidden)
        return self.fc_mu(hidden[0]), self.fc_logvar(hidden[0]), hidden


class Decoder(nn.Module):
    """MLP on [z; embeddings], ReLU hidden layers, linear output."""

    def __init__(self, embed_width, layers, out):
        super().__init__()
        self.state_encoder = FeatureExtractor(STATE_DIM, STATE_EMB)
        self.action_encoder = FeatureExtractor(ACTION_DIM, ACTION_EMB)
        widths = [LATENT + embed_width, *layers]
        self.fc_layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(widths[:-1], widths[1:]))
        self.fc_out = nn.Linear(widths[-1], out)

    def rest(self, h):
        """ReLU of the first pre-activation, then the remaining layers."""
        h = F.relu(h)
        for layer in self.fc_layers[1:]:
            h = F.relu(layer(h))
        return self.fc_out(h)

    def mlp(self, x):
        return self.rest(self.fc_layers[0](x))

    def grid(self, z, e, mode):
        """Predictions for every (ELBO term, transition) pair: z (E, B, L), e (D, B, F) or, for
        the reference layout, already (E, D, B, F) -> (E, D, B, out)."""
        E, D = z.shape[0], e.shape[-3]
        if mode == "factorised":
            first = self.fc_layers[0]
            a = F.linear(z, first.weight[:, :LATENT])                      # (E, B, h1)
            c = F.linear(e, first.weight[:, LATENT:], first.bias)          # (D, B, h1)
            return self.rest(a.unsqueeze(1) + c.unsqueeze(0))
        zz = z.unsqueeze(1).expand(E, D, *z.shape[1:])
        if mode == "naive":
            e = e.unsqueeze(0).expand(E, *e.shape)
        return self.mlp(torch.cat((zz, e), dim=-1))


class RewardDecoder(Decoder):
    def __init__(self):
        super().__init__(2 * STATE_EMB + ACTION_EMB, REWARD_LAYERS, 1)

    def features(self, prev_obs, next_obs, actions):
        # one state feature extractor for s' and s: [e(s'); e(a); e(s)]
        return torch.cat((self.state_encoder(next_obs), self.action_encoder(actions),
                          self.state_encoder(prev_obs)), dim=-1)


class StateDecoder(Decoder):
    def __init__(self):
        super().__init__(STATE_EMB + ACTION_EMB, STATE_LAYERS, STATE_DIM)

    def features(self, prev_obs, next_obs, actions):
        return torch.cat((self.state_encoder(prev_obs), self.action_encoder(actions)), dim=-1)


class Model(nn.Module):
    def __init__(self):
        super().__init__()
        self.encoder = Encoder()
        self.reward_decoder = RewardDecoder()
        self.state_decoder = StateDecoder()


# ---- the ELBO -------------------------------------------------------------------------------

def kl_to_previous(mean, logvar):
    """KL(q_t || q_{t-1}) for t = 0..T with q_{-1} = N(0, I): (T + 1, B)."""
    K = mean.shape[-1]
    all_means = torch.cat((torch.zeros_like(mean[:1]), mean))
    all_logvars = torch.cat((torch.zeros_like(logvar[:1]), logvar))
    mu, m = all_means[1:], all_means[:-1]
    log_e, log_s = all_logvars[1:], all_logvars[:-1]
    return 0.5 * (log_s.sum(-1) - log_e.sum(-1) - K + (torch.exp(log_e) / torch.exp(log_s)).sum(-1)
                  + ((m - mu) / torch.exp(log_s) * (m - mu)).sum(-1))


def reconstruction(loss):
    """(E, D, B) -> mean over ELBO terms, sum over decodes, mean over trajectories."""
    return loss.mean(dim=0).sum(dim=0).mean()


def elbo(model, batch, mode, eps=None):
    """The loss terms of one batch {prev_obs, next_obs, actions, rewards: (T, B, .)}."""
    mean, logvar, _ = model.encoder.sequence(batch["actions"], batch["next_obs"], batch["rewards"])
    std = torch.exp(0.5 * logvar)
    z = (torch.randn_like(std) if eps is None else eps) * std + mean    # (T + 1, B, L)
    E = z.shape[0]
    inputs = (batch["prev_obs"], batch["next_obs"], batch["actions"])
    if mode == "reference":  # the raw inputs expanded over the ELBO terms, embedded per pair
        inputs = tuple(x.unsqueeze(0).expand(E, *x.shape) for x in inputs)
    rew_target = batch["rewards"] / torch.clamp(batch["rewards"].abs().max(), min=1.0)
    losses = {}
    for name, dec, target in (("reward", model.reward_decoder, rew_target),
                              ("state", model.state_decoder, batch["next_obs"])):
        pred = dec.grid(z, dec.features(*inputs), mode)                   # (E, D, B, out)
        losses[name] = reconstruction((pred - target).pow(2).mean(dim=-1))
    losses["kl"] = kl_to_previous(mean, logvar).mean(dim=0).sum(dim=0)
    losses["total"] = losses["reward"] + losses["state"] + losses["kl"]
    return losses


def random_batch(steps, batch, generator=None):
    """Uniform(-1, 1) inputs, as vae_update.cpp (so max |r| <= 1 and targets are raw)."""
    def u(*shape):
        return torch.rand(*shape, generator=generator) * 2 - 1
    return {"prev_obs": u(steps, batch, STATE_DIM), "next_obs": u(steps, batch, STATE_DIM),
            "actions": u(steps, batch, ACTION_DIM), "rewards": u(steps, batch, 1)}


def check_grids(model, batch):
    """The three grid layouts give the same loss and every gradient, computed in float64 so
    that rounding (float32 sums over 151,500 pairs in different orders) does not hide a bug."""
    model = model.double()
    batch = {k: v.double() for k, v in batch.items()}
    eps = torch.randn(batch["rewards"].shape[0] + 1, batch["rewards"].shape[1], LATENT,
                      dtype=torch.float64)
    ref = None
    worst = 0.0
    for mode in GRIDS:
        model.zero_grad()
        losses = elbo(model, batch, mode, eps)
        losses["total"].backward()
        got = [losses["total"].detach().clone()] + [p.grad.clone() for p in model.parameters()]
        if ref is None:
            ref = got
            continue
        for a, b in zip(got, ref):
            err = ((a - b).abs().max() / b.abs().max().clamp(min=1.0)).item()
            worst = max(worst, err)
    model.zero_grad()
    assert worst < 1e-10, f"grid layouts disagree: {worst:.2e}"
    return worst


# ---- the benchmarks -------------------------------------------------------------------------

def update_case(mode):
    model = Model()
    opt = torch.optim.Adam(model.parameters(), lr=LR)
    batch = random_batch(H, TRAJS)

    def run():
        opt.zero_grad()
        elbo(model, batch, mode)["total"].backward()
        opt.step()
    return run, H * (H + 1) * TRAJS


def encoder_step_case():
    enc = Encoder()
    a, s, r = (torch.rand(ENVS, d) * 2 - 1 for d in (ACTION_DIM, STATE_DIM, 1))
    h = torch.zeros(1, ENVS, GRU_HIDDEN)

    def run():
        with torch.no_grad():
            enc.step(a, s, r, h)
    return run, ENVS


def running_batch():
    """16 running trajectories of RUNNING_STEPS steps in zero-padded (H, 16, .) buffers."""
    b = {k: torch.zeros(H, ENVS, d) for k, d in
         (("prev_obs", STATE_DIM), ("next_obs", STATE_DIM), ("actions", ACTION_DIM), ("rewards", 1))}
    filled = random_batch(RUNNING_STEPS, ENVS)
    for k in b:
        b[k][:RUNNING_STEPS] = filled[k]
    return b, torch.full((ENVS,), RUNNING_STEPS, dtype=torch.long)


def reencode_case():
    enc = Encoder()
    b, lens = running_batch()
    cols = torch.arange(ENVS)

    def run():
        with torch.no_grad():
            mean, logvar, hidden = enc.sequence(b["actions"], b["next_obs"], b["rewards"])
            return mean[lens, cols], logvar[lens, cols], hidden[lens, cols]
    return run, ENVS * H


CASES = [(f"update/{g}", (lambda g=g: update_case(g))) for g in GRIDS] + [
    ("encoder_step/16_envs", encoder_step_case),
    ("reencode_running/16x100", reencode_case),
]


def main():
    # Frees one 16 MB block first (see prepare): blocks above 32 MiB, the grid's activations
    # here, are fresh mmaps anyway, in training as in this benchmark.
    prepare(ARGS.threads, free_large_block=True)
    worst = check_grids(Model(), random_batch(H, TRAJS))
    print(f"grid layouts agree: worst relative difference {worst:.1e}", file=sys.stderr)
    results = run_cases(CASES, ARGS, name_width=40, with_usage=True)
    extra = {
        "cpu_capability": [line.strip() for line in torch.__config__.show().splitlines()
                           if "CPU capability" in line],
        "environment": {k: v for k, v in sorted(os.environ.items())
                        if k.startswith(("MALLOC_", "GLIBC_TUNABLES", "ATEN_", "OPENBLAS_", "OMP_"))},
    }
    emit({"context": context(ARGS, **extra), "grid_check_worst": worst, "benchmarks": results},
         ARGS.out)


if __name__ == "__main__":
    main()
