#!/usr/bin/python3
"""Write tests/data/ppo_update.json, the PyTorch reference for tests/rl/test_ppo_fixture.cpp.

The fixture pins one PPO minibatch step of the belief-conditioned actor-critic
(include/hyperx/rl/) to a PyTorch computation with the semantics of the authors' policy and
PPO update:

  * inputs [state; latent; belief; task], each normalised where asked as
    (x - mean) / sqrt(var + 1e-8) on the entries whose running variance is not 0 (left
    unscaled where it is 0), then embedded by Linear + tanh where an embedding is given; here
    state (3, normalised, embedding 4), latent (4, normalised, no embedding, one entry with
    zero running variance), no belief, task (2, not normalised, no embedding);
  * separate actor and critic trunks of tanh layers [6, 5] over the concatenated features,
    critic_linear for the value;
  * a diagonal Gaussian head (fc_mean, tanh on the mean, std = max(1e-6, exp(log_std)),
    log-prob and entropy summed over action dimensions) or a categorical one over 4 actions;
  * the minibatch loss
        value_loss  = 0.5 * mean(max(smooth_l1(V, R), smooth_l1(V_clip, R))),
                      V_clip = V_old + clamp(V - V_old, -c, c)
        action_loss = -mean(min(rho A, clamp(rho, 1 - c, 1 + c) A)),  rho = exp(logp - logp_old)
        entropy     = mean(entropy)
        total       = value_loss_coef * value_loss + action_loss - entropy_coef * entropy;
  * total.backward(), clip_grad_norm_(parameters, 0.5), one torch.optim.Adam step
    (lr 7e-4, eps 1e-8) from a fresh optimiser.

Stored per case: the configuration, the normalisers' statistics, every parameter under its
hyperx arena name ("state_embed.weight", "actor.fc0.weight", "critic_linear.bias",
"dist_head.weight", "dist.log_std", ...), the minibatch (inputs, actions, old values, old
log-probs, returns, advantages), the per-sample values, log-probs and entropies, the loss
terms and clip fraction, every parameter gradient before clipping, the gradient norm, the
gradients after clipping, the parameters after the Adam step, and d total / d input for each
input (state, latent, task; the raw inputs, before normalisation).

The minibatch of 12 samples is built so that every branch of the loss is taken: ratios
inside the clip range, above it and below it with either sign of the advantage (so the
clipped branch is the minimum, with zero gradient, for some samples and not for others),
value predictions inside and outside the value clip range with either branch of the max
winning, and smooth-L1 differences on both sides of 1. The script asserts that coverage, that
no ratio, value difference or smooth-L1 argument lies within 1e-3 of a switch (so rounding in
another implementation cannot flip a branch), that the gradient norm exceeds 0.6 (clipping is
clearly active), and that float32 torch agrees with a float64 rerun to 1e-6 (scaled as the
test's tolerance).

Tensors are in torch's layout: weights (out, in), biases (out), a batch (B, F); the C++ test
transposes to hyperx's features x batch. Values are float32, written as exact float32 text
(fixture_common.number). Needs PyTorch (Debian's, for /usr/bin/python3):

  /usr/bin/python3 tools/make_ppo_fixture.py
"""

import math
import os
import sys

import torch
import torch.nn.functional as F
from torch import nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fixture_common import deterministic_torch, first_seed, scaled_error, write_fixture  # noqa: E402

FILE = "ppo_update.json"
LAYOUT = ("torch layout: weights are (out, in), biases (out), batches (B, F); "
          "written by tools/make_ppo_fixture.py")

FLOAT64_AGREEMENT = 1e-6  # |f32 - f64| <= this * max(1, |f64|) for every stored result
BRANCH_MARGIN = 1e-3      # every clip/max/min/smooth-L1 switch at least this far away
BATCH = 12

PPO = {"clip_param": 0.1, "value_loss_coef": 0.5, "entropy_coef": 0.01, "max_grad_norm": 0.5,
       "lr": 7e-4, "eps": 1e-8}

INPUTS = ("state", "latent", "belief", "task")


def policy_config(discrete):
    return {
        "state": {"dim": 3, "normalise": True, "embedding_dim": 4},
        "latent": {"dim": 4, "normalise": True, "embedding_dim": None},
        "belief": {"dim": 0, "normalise": False, "embedding_dim": None},
        "task": {"dim": 2, "normalise": False, "embedding_dim": None},
        "layers": [6, 5],
        "action_dim": 4 if discrete else 2,
        "discrete": discrete,
        "squash_mean": not discrete,
        "min_std": 1e-6,
    }


# Running statistics of the normalised inputs (float32-exact values; count is not used by
# the forward pass). The latent's second entry has zero variance: it is centred, not scaled.
NORMALISERS = {
    "state": {"mean": [0.5, -1.0, 2.0], "var": [0.25, 4.0, 1.5], "count": 2400.0001},
    "latent": {"mean": [0.125, -0.25, 0.375, 0.0], "var": [0.5, 0.0, 2.0, 1.0], "count": 960.0001},
}


# ---- the model (the reference's architecture) ---------------------------------------------

class Policy(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.c = c
        width = 0
        self.embed = nn.ModuleDict()
        for name in INPUTS:
            spec = c[name]
            if spec["dim"] and spec["embedding_dim"]:
                self.embed[name] = nn.Linear(spec["dim"], spec["embedding_dim"])
                width += spec["embedding_dim"]
            else:
                width += spec["dim"]
        widths = [width, *c["layers"]]
        self.actor = nn.ModuleList(nn.Linear(a, b) for a, b in zip(widths[:-1], widths[1:]))
        self.critic = nn.ModuleList(nn.Linear(a, b) for a, b in zip(widths[:-1], widths[1:]))
        self.critic_linear = nn.Linear(widths[-1], 1)
        self.dist_head = nn.Linear(widths[-1], c["action_dim"])
        if not c["discrete"]:
            self.log_std = nn.Parameter(torch.tensor([-0.4, 0.3]))
        else:
            with torch.no_grad():  # larger logits: the probabilities are far from uniform
                self.dist_head.weight.mul_(3.0)
        self.stats = {}  # input -> (mean, var) tensors

    def names(self):
        """[(hyperx arena name, torch parameter)] for every tensor of the model."""
        out = []

        def linear(name, layer):
            out.append((name + ".weight", layer.weight))
            out.append((name + ".bias", layer.bias))

        for name in INPUTS:
            if name in self.embed:
                linear(name + "_embed", self.embed[name])
        for trunk in ("actor", "critic"):
            for i, layer in enumerate(getattr(self, trunk)):
                linear(f"{trunk}.fc{i}", layer)
        linear("critic_linear", self.critic_linear)
        linear("dist_head", self.dist_head)
        if not self.c["discrete"]:
            out.append(("dist.log_std", self.log_std))
        assert len(out) == len(list(self.parameters())), "a parameter has no hyperx name"
        return out

    def features(self, inputs):
        parts = []
        for name in INPUTS:
            if not self.c[name]["dim"]:
                continue
            x = inputs[name]
            if self.c[name]["normalise"]:
                mean, var = self.stats[name]
                x = x - mean
                scale = torch.where(var != 0, torch.sqrt(var + 1e-8), torch.ones_like(var))
                x = x / scale
            if name in self.embed:
                x = torch.tanh(self.embed[name](x))
            parts.append(x)
        return torch.cat(parts, dim=-1)

    def evaluate(self, inputs, actions):
        """values, log-probs and entropies (B,) of the actions."""
        f = self.features(inputs)
        ha, hc = f, f
        for layer in self.actor:
            ha = torch.tanh(layer(ha))
        for layer in self.critic:
            hc = torch.tanh(layer(hc))
        value = self.critic_linear(hc).squeeze(-1)
        out = self.dist_head(ha)
        if self.c["discrete"]:
            dist = torch.distributions.Categorical(logits=out)
            return value, dist.log_prob(actions), dist.entropy()
        if self.c["squash_mean"]:
            out = torch.tanh(out)
        std = torch.max(torch.tensor([self.c["min_std"]], dtype=out.dtype), self.log_std.exp())
        dist = torch.distributions.Normal(out, std)
        entropy = dist.entropy().sum(-1)
        return value, dist.log_prob(actions).sum(-1), entropy

    def set_stats(self, dtype):
        self.stats = {k: (torch.tensor(v["mean"], dtype=dtype), torch.tensor(v["var"], dtype=dtype))
                      for k, v in NORMALISERS.items()}


def ppo_loss(values, log_probs, entropy, batch, p):
    c = p["clip_param"]
    ratio = torch.exp(log_probs - batch["old_log_probs"])
    adv = batch["advantages"]
    surr1 = ratio * adv
    surr2 = torch.clamp(ratio, 1.0 - c, 1.0 + c) * adv
    action_loss = -torch.min(surr1, surr2).mean()
    old_v, ret = batch["old_values"], batch["returns"]
    v_clipped = old_v + (values - old_v).clamp(-c, c)
    l1 = F.smooth_l1_loss(values, ret, reduction="none")
    l2 = F.smooth_l1_loss(v_clipped, ret, reduction="none")
    value_loss = 0.5 * torch.max(l1, l2).mean()
    ent = entropy.mean()
    total = value_loss * p["value_loss_coef"] + action_loss - ent * p["entropy_coef"]
    clip_fraction = ((ratio - 1.0).abs() > c).to(values.dtype).mean()
    return {"value_loss": value_loss, "action_loss": action_loss, "entropy": ent, "total": total,
            "clip_fraction": clip_fraction}


def run(model, inputs, actions, batch, p):
    """Forward, loss, backward, clip, one Adam step: every quantity the fixture stores."""
    model.zero_grad()
    inputs = {k: v.clone().requires_grad_() for k, v in inputs.items()}
    values, log_probs, entropy = model.evaluate(inputs, actions)
    losses = ppo_loss(values, log_probs, entropy, batch, p)
    losses["total"].backward()
    named = model.names()
    grads = {n: t.grad.detach().clone() for n, t in named}
    norm = nn.utils.clip_grad_norm_([t for _, t in named], p["max_grad_norm"])
    clipped = {n: t.grad.detach().clone() for n, t in named}
    opt = torch.optim.Adam([t for _, t in named], lr=p["lr"], eps=p["eps"])
    opt.step()
    after = {n: t.detach().clone() for n, t in named}
    return {"values": values.detach(), "log_probs": log_probs.detach(),
            "entropy": entropy.detach(), "losses": {k: v.detach() for k, v in losses.items()},
            "grads": grads, "grad_norm": norm.detach(), "grads_clipped": clipped,
            "params_after_adam": after,
            "input_grads": {k: v.grad.detach().clone() for k, v in inputs.items()}}


def flat(result):
    """(name, tensor) of every stored result."""
    out = [(k, result[k]) for k in ("values", "log_probs", "entropy", "grad_norm")]
    out += [("losses." + k, v) for k, v in result["losses"].items()]
    for group in ("grads", "grads_clipped", "params_after_adam", "input_grads"):
        out += [(f"{group}.{k}", v) for k, v in result[group].items()]
    return out


# Ratio targets and advantage signs of the first 8 samples (the rest random):
# inside the clip range; above it with A > 0 (clipped branch is the min: zero gradient) and
# A < 0 (unclipped is the min); below it with A > 0 (unclipped) and A < 0 (clipped).
DESIGNED_RATIOS = [(0.97, 1), (1.04, -1), (1.0, 1), (0.955, -1),
                   (1.3, 1), (1.25, -1), (0.7, 1), (0.8, -1)]


def make_batch(model, inputs, actions, p, gen):
    """Old values and log-probs around the current ones, returns and advantages."""
    c = p["clip_param"]
    with torch.no_grad():
        values, log_probs, _ = model.evaluate(inputs, actions)
    u = lambda *s: torch.rand(*s, generator=gen) * 2 - 1  # noqa: E731
    ratios, signs = [], []
    for j in range(BATCH):
        if j < len(DESIGNED_RATIOS):
            r, s = DESIGNED_RATIOS[j]
        else:
            r = math.exp(0.35 * u(1).item())
            s = 1 if u(1).item() > 0 else -1
        ratios.append(r)
        signs.append(s)
    old_log_probs = log_probs - torch.log(torch.tensor(ratios))
    adv = torch.tensor(signs, dtype=torch.float32) * (0.3 + 2.2 * torch.rand(BATCH, generator=gen))
    # value differences: inside the clip range for every third sample, else 2c..5c either way
    delta = u(BATCH) * 0.5 * c
    outside = torch.tensor([j % 3 != 0 for j in range(BATCH)])
    far = torch.sign(u(BATCH)) * c * (2 + 3 * torch.rand(BATCH, generator=gen))
    delta = torch.where(outside, far, delta)
    old_values = values - delta
    returns = values + 2.2 * u(BATCH)
    return {"old_values": old_values, "old_log_probs": old_log_probs, "returns": returns,
            "advantages": adv}


def check_branches(values, log_probs, batch, p):
    """Coverage of every branch and the distance of every sample from any switch (float64)."""
    c = p["clip_param"]
    v, lp = values.double(), log_probs.double()
    b = {k: t.double() for k, t in batch.items()}
    ratio = torch.exp(lp - b["old_log_probs"])
    a = b["advantages"]
    dv = v - b["old_values"]
    vclip = b["old_values"] + dv.clamp(-c, c)
    d1, d2 = v - b["returns"], vclip - b["returns"]
    sl1 = lambda d: torch.where(d.abs() < 1, 0.5 * d * d, d.abs() - 0.5)  # noqa: E731
    l1, l2 = sl1(d1), sl1(d2)
    margins = [(ratio - (1 - c)).abs().min(), (ratio - (1 + c)).abs().min(),
               (dv - c).abs().min(), (dv + c).abs().min(),
               (d1.abs() - 1).abs().min(), (d2.abs() - 1).abs().min(), a.abs().min()]
    outside_v = dv.abs() > c
    if outside_v.any():
        margins.append((l1 - l2)[outside_v].abs().min())
    margin = min(m.item() for m in margins)
    inside_r = (ratio - 1).abs() <= c
    s1, s2 = ratio * a, ratio.clamp(1 - c, 1 + c) * a
    coverage = {
        "ratio inside": inside_r.any(),
        "ratio clipped, zero gradient": (~inside_r & (s2 < s1)).any(),
        "ratio outside, unclipped min": (~inside_r & (s1 < s2)).any(),
        "ratio above": (ratio > 1 + c).any(), "ratio below": (ratio < 1 - c).any(),
        "value inside": (~outside_v).any(),
        "value outside, clipped max (zero gradient)": (outside_v & (l2 > l1)).any(),
        "value outside, unclipped max": (outside_v & (l1 > l2)).any(),
        "smooth-L1 quadratic": (d1.abs() < 1).any(), "smooth-L1 linear": (d1.abs() > 1).any(),
    }
    missing = [k for k, ok in coverage.items() if not bool(ok)]
    return margin, missing, int(inside_r.logical_not().sum())


def make_case(name, discrete, seed):
    c = policy_config(discrete)
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed + 1)
    model = Policy(c)
    model.set_stats(torch.float32)
    inputs = {}
    for k in ("state", "latent"):
        mean = torch.tensor(NORMALISERS[k]["mean"])
        sd = torch.tensor(NORMALISERS[k]["var"]).sqrt()
        sd = torch.where(sd > 0, sd, torch.full_like(sd, 0.3))
        inputs[k] = mean + sd * torch.randn(BATCH, c[k]["dim"], generator=gen)
    inputs["task"] = torch.randn(BATCH, c["task"]["dim"], generator=gen)
    with torch.no_grad():
        if discrete:
            f = model.features(inputs)
            h = f
            for layer in model.actor:
                h = torch.tanh(layer(h))
            probs = torch.softmax(model.dist_head(h), -1)
            actions = torch.multinomial(probs, 1, generator=gen).squeeze(-1)
        else:
            actions = 1.2 * (torch.rand(BATCH, c["action_dim"], generator=gen) * 2 - 1)
    batch = make_batch(model, inputs, actions, PPO, gen)
    with torch.no_grad():
        values, log_probs, _ = model.evaluate(inputs, actions)
    margin, missing, clipped = check_branches(values, log_probs, batch, PPO)
    if missing or margin < BRANCH_MARGIN:
        print(f"{name}: seed {seed} rejected (margin {margin:.1e}, missing {missing})")
        return None

    initial = {n: t.detach().clone() for n, t in model.names()}
    result = run(model, inputs, actions, batch, PPO)
    if result["grad_norm"].item() <= PPO["max_grad_norm"] * 1.2:  # clipping clearly active
        print(f"{name}: seed {seed} rejected (gradient norm {result['grad_norm'].item():.3f})")
        return None

    # float64: the float32 results must be far more accurate than the test's tolerance
    model64 = Policy(c).double()
    with torch.no_grad():
        for (n, t64), (_, t) in zip(model64.names(), model.names()):
            t64.copy_(initial[n].double())
    model64.set_stats(torch.float64)
    result64 = run(model64, {k: v.double() for k, v in inputs.items()},
                   actions if discrete else actions.double(),
                   {k: v.double() for k, v in batch.items()}, PPO)
    worst = max(scaled_error(a, b) for (_, a), (_, b) in zip(flat(result), flat(result64)))
    assert worst <= FLOAT64_AGREEMENT, f"{name}: float32 torch is {worst:.2e} from float64"

    case = {"name": name, "seed": seed, "policy": c, "ppo": PPO, "normalisers": NORMALISERS,
            "params": initial, "inputs": inputs, "actions": actions}
    case.update(batch)
    case.update(result)
    case["losses"] = {k: v.item() for k, v in result["losses"].items()}
    case["grad_norm"] = result["grad_norm"].item()
    print(f"{name}: seed {seed}, total {case['losses']['total']:.6f}, gradient norm "
          f"{case['grad_norm']:.4f}, {clipped}/{BATCH} ratios clipped, branch margin "
          f"{margin:.1e}, float32 vs float64 {worst:.1e}")
    return case


def main():
    deterministic_torch()
    cases = [first_seed(lambda seed: make_case(name, discrete, seed), i,
                        f"{name}: no seed covers every branch with the margin")
             for i, (name, discrete) in enumerate((("gaussian_squashed", False),
                                                   ("categorical", True)))]
    write_fixture(FILE, LAYOUT, {"cases": cases})


if __name__ == "__main__":
    main()
