#!/usr/bin/python3
"""benchmarks/ppo_update.cpp in plain PyTorch (float32, CPU): the belief-conditioned
actor-critic at the Treasure Mountain preset.

Timed, with the shapes of ppo_update.cpp:
  ppo_update   one PPO update on a full rollout of 150 steps x 16 environments (2400 samples)
               whose returns are already computed: advantages A = R - V normalised by their
               mean and std + 1e-5, the input normalisers updated from the rollout (running
               mean/var with torch's unbiased batch variance), the old log-probs recomputed
               with them (under no_grad; the reference runs this with autograd on and detaches
               the result), then 2 epochs x 8 shuffled minibatches of 300: evaluate, the
               clipped PPO loss (clip 0.05, value_loss_coef 0.5, entropy_coef 0.001, clipped
               smooth-L1 value loss), zero_grad, backward, clip_grad_norm_(0.5), Adam step
               (lr 7e-4, eps 1e-8). Each timed update starts from the same parameters,
               normalisers and Adam state (restored inside the timed call, as in
               ppo_update.cpp; < 0.1 % of the time).
  act          acting for 16 environments under no_grad: one forward pass (value and action
               mean), a Gaussian sample and its log-prob (as hyperx's ActorCritic::act; the
               reference's act returns no log-prob).

The policy is the reference's (models/policy.py): state (4) and latent (50: mean and logvar
of 25) normalised by (x - mean) / sqrt(var + 1e-8) where var != 0, no embeddings, separate
actor and critic trunks of tanh layers [128, 128, 128], critic_linear, and a diagonal Gaussian
(fc_mean, std = max(1e-6, exp(logstd))) over 2 actions without tanh on the mean. The data
are uniform(-1, 1), as in ppo_update.cpp.

Run it with Debian's interpreter, which has python3-torch:
  /usr/bin/python3 tools/bench_torch_ppo.py 1 [--out torch_ppo1.json]
  /usr/bin/python3 tools/bench_torch_ppo.py 2
Debian's torch calls whatever libblas.so.3 resolves to (update-alternatives); the JSON records
the BLAS library actually mapped into the process (from /proc/self/maps), its thread count and
core type.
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
                   help="torch.set_num_threads and OPENBLAS_NUM_THREADS (default 1)")
    p.add_argument("--blas-threads", type=int, default=0,
                   help="OPENBLAS_NUM_THREADS if not the same as threads (a diagnostic)")
    add_timing_arguments(p, repetitions=7, min_time=1.0, warmup=2.0)
    return p.parse_args(argv)


if __name__ == "__main__":
    ARGS = parse_args()
    set_thread_environment(ARGS.threads, ARGS.blas_threads)  # before importing torch

import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402
from torch import nn  # noqa: E402

# Treasure Mountain preset (the reference's config/treasure_hunt, hyperx's PpoConfig defaults).
STEPS, ENVS = 150, 16
STATE_DIM, LATENT_DIM, ACTION_DIM = 4, 50, 2
LAYERS = (128, 128, 128)
EPOCHS, MINIBATCHES = 2, 8
CLIP, VALUE_COEF, ENTROPY_COEF, MAX_GRAD_NORM = 0.05, 0.5, 0.001, 0.5
LR, EPS = 7e-4, 1e-8


# ---- the policy -----------------------------------------------------------------------------

class RunningMeanStd:
    """Running mean and variance merged batch by batch (unbiased batch variance)."""

    def __init__(self, dim):
        self.mean = torch.zeros(dim)
        self.var = torch.ones(dim)
        self.count = 1e-4

    def update(self, x):
        bm, bv, bn = x.mean(0), x.var(0), x.shape[0]
        delta = bm - self.mean
        n = self.count + bn
        self.mean = self.mean + delta * bn / n
        self.var = (self.var * self.count + bv * bn + delta.pow(2) * self.count * bn / n) / n
        self.count = n

    def normalise(self, x):
        scale = torch.where(self.var != 0, torch.sqrt(self.var + 1e-8), torch.ones_like(self.var))
        return (x - self.mean) / scale


def trunk():
    widths = (STATE_DIM + LATENT_DIM, *LAYERS)
    layers = []
    for a, b in zip(widths[:-1], widths[1:]):
        layers += [nn.Linear(a, b), nn.Tanh()]
    return nn.Sequential(*layers)


class Policy(nn.Module):
    def __init__(self):
        super().__init__()
        self.actor = trunk()
        self.critic = trunk()
        self.critic_linear = nn.Linear(LAYERS[-1], 1)
        self.fc_mean = nn.Linear(LAYERS[-1], ACTION_DIM)
        self.logstd = nn.Parameter(torch.zeros(ACTION_DIM))
        self.min_std = torch.tensor([1e-6])
        self.state_rms = RunningMeanStd(STATE_DIM)
        self.latent_rms = RunningMeanStd(LATENT_DIM)

    def forward(self, state, latent):
        x = torch.cat((self.state_rms.normalise(state), self.latent_rms.normalise(latent)), -1)
        value = self.critic_linear(self.critic(x))
        mean = self.fc_mean(self.actor(x))
        return value, torch.distributions.Normal(mean, torch.max(self.min_std, self.logstd.exp()))

    def evaluate(self, state, latent, action):
        value, dist = self(state, latent)
        return value, dist.log_prob(action).sum(-1, keepdim=True), dist.entropy().sum(-1).mean()

    def act(self, state, latent):
        value, dist = self(state, latent)
        action = dist.sample()
        return value, action, dist.log_prob(action).sum(-1, keepdim=True)


# ---- the benchmarks -------------------------------------------------------------------------

def uniform(*shape):
    return torch.rand(*shape) * 2 - 1


def rollout():
    """A full rollout of uniform(-1, 1) data, flattened to (2400, .) as the reference's
    feed_forward_generator sees it; the returns stand for computed GAE returns."""
    n = STEPS * ENVS
    return {"state": uniform(n, STATE_DIM), "latent": uniform(n, LATENT_DIM),
            "actions": uniform(n, ACTION_DIM), "values": uniform(n, 1),
            "returns": uniform(n, 1)}


def ppo_update_case():
    policy = Policy()
    opt = torch.optim.Adam(policy.parameters(), lr=LR, eps=EPS)
    d = rollout()
    n = STEPS * ENVS
    size = n // MINIBATCHES

    def snapshot():
        return ([t.detach().clone() for t in policy.parameters()],
                [(r.mean.clone(), r.var.clone(), r.count) for r in rms])

    def restore(saved):
        """The same policy, normalisers and optimiser state before every update: repeated
        updates on one random rollout would otherwise overfit it until the gradients
        overflow (after about 50 updates)."""
        with torch.no_grad():
            for t, s in zip(policy.parameters(), saved[0]):
                t.copy_(s)
        for r, (mean, var, count) in zip(rms, saved[1]):
            r.mean, r.var, r.count = mean, var, count
        for st in opt.state.values():  # as a fresh Adam, without reallocating its state
            for v in st.values():
                v.zero_()

    rms = (policy.state_rms, policy.latent_rms)
    saved = snapshot()

    def run():
        restore(saved)
        adv = d["returns"] - d["values"]
        adv = (adv - adv.mean()) / (adv.std() + 1e-5)
        policy.state_rms.update(d["state"])
        policy.latent_rms.update(d["latent"])
        with torch.no_grad():
            old_log_probs = policy.evaluate(d["state"], d["latent"], d["actions"])[1]
        for _ in range(EPOCHS):
            perm = torch.randperm(n)
            for b in range(MINIBATCHES):
                idx = perm[b * size:(b + 1) * size]
                values, log_probs, entropy = policy.evaluate(d["state"][idx], d["latent"][idx],
                                                             d["actions"][idx])
                ratio = torch.exp(log_probs - old_log_probs[idx])
                a = adv[idx]
                surr1, surr2 = ratio * a, torch.clamp(ratio, 1 - CLIP, 1 + CLIP) * a
                action_loss = -torch.min(surr1, surr2).mean()
                old_v, ret = d["values"][idx], d["returns"][idx]
                v_clipped = old_v + (values - old_v).clamp(-CLIP, CLIP)
                value_loss = 0.5 * torch.max(
                    F.smooth_l1_loss(values, ret, reduction="none"),
                    F.smooth_l1_loss(v_clipped, ret, reduction="none")).mean()
                loss = value_loss * VALUE_COEF + action_loss - entropy * ENTROPY_COEF
                opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(policy.parameters(), MAX_GRAD_NORM)
                opt.step()
    return run, n


def act_case():
    policy = Policy()
    state, latent = uniform(ENVS, STATE_DIM), uniform(ENVS, LATENT_DIM)
    policy.state_rms.update(state)
    policy.latent_rms.update(latent)

    def run():
        with torch.no_grad():
            return policy.act(state, latent)
    return run, ENVS


CASES = [("ppo_update/2400_samples", ppo_update_case), ("act/16_envs", act_case)]


def main():
    prepare(ARGS.threads)
    results = run_cases(CASES, ARGS, name_width=28)
    environment = {k: os.environ.get(k) for k in
                   ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
    emit({"context": context(ARGS, environment=environment, warmup_s=ARGS.warmup),
          "benchmarks": results}, ARGS.out)


if __name__ == "__main__":
    main()
