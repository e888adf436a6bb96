#!/usr/bin/python3
"""Write tests/data/rnd.json, the PyTorch reference for tests/bonus/test_rnd_fixture.cpp.

The fixture pins bonus::RndEnsemble<float> (include/hyperx/bonus/rnd.hpp) to a PyTorch
computation with the semantics of the authors' random network distillation with a random
prior (HyperX appendix A.1), for an ensemble of one (prior, predictor) pair on inputs in two
parts, state (2) and belief (6 = mean and logvar of a latent of 3):

  * prior f: each part embedded by its own Linear(part, 12); ReLU over the concatenation;
    Linear + ReLU layers [16, 16]; a linear output of 8. Every prior parameter is torch's
    default initialisation multiplied by rpf_init_weight_scale = 10; the prior is never
    trained;
  * predictor g: Linear + ReLU layers [16, 16] on the concatenated parts, linear output 8;
  * e(x) = mean over the 8 outputs of (f(x) - g(x))^2, and with one pair (beta and the
    aleatoric noise 0) the bonus is max(0, e);
  * the loss of a batch, mean over inputs and outputs of (f - g)^2, its gradient with respect
    to the predictor by autograd, and one torch.optim.Adam step (lr 1e-4, eps 1e-8) from a
    fresh optimiser;
  * case "norm_inputs" (rpf_norm_inputs): the running statistics of each part start at mean 0,
    var 1, count 1e-4 and merge one given batch (its mean and torch's unbiased variance,
    Chan et al.'s parallel update); every input entry whose running variance is not 0 is then
    divided by sqrt(var + 1e-8), without centring, before both networks (bonus and update).
    The statistics are merged in float64 (as hyperx keeps them); the script checks that the
    reference's float32 statistics give the same divisors to 1e-6.

Stored per case: the configuration, every prior and predictor parameter under its hyperx arena
name ("prior0.embed0.weight", "prior0.mlp.fc0.weight", "predictor0.fc0.weight", ...), the
normalisation batch (norm case), the bonus batch (10 inputs) with the per-pair errors e_j and
the bonus, the update batch (12 inputs) with the loss, the predictor's gradients and its
parameters after the Adam step, and e_j of the bonus batch again after the step.

The script asserts that float32 torch agrees with a float64 rerun to 2e-6 (scaled as the
test's tolerance), that every nonzero predictor gradient agrees with float64 to 1e-3 relative
(so its sign, which fixes Adam's first step of about lr, is not a rounding accident), and that
no predictor pre-activation of the update batch lies within 1e-4 of its ReLU kink relative to
sum |w| |h| + |b| (so rounding elsewhere cannot flip a unit and its gradient; the prior is
only evaluated, and its forward is continuous across the kink). The gradients are the least
accurate results: entries up to order 1e2 summed from terms of both signs, whose float32
rounding reaches 1e-5 scaled for some seeds (24 for the norm case); the seeds used are ones
where float32 torch is well inside the test's tolerance.

Tensors are in torch's layout: weights (out, in), biases (out), batches (B, F), e_j as
(B, pairs); the C++ test transposes batches to hyperx's features x batch. Values are float32,
written as exact float32 text (fixture_common.number). Needs PyTorch (Debian's, for
/usr/bin/python3):

  /usr/bin/python3 tools/make_rnd_fixture.py
"""

import copy
import os
import sys

import torch
import torch.nn.functional as F
from torch import nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fixture_common import deterministic_torch, scaled_error, write_fixture  # noqa: E402

FILE = "rnd.json"
LAYOUT = ("torch layout: weights are (out, in), biases (out), batches (B, F), errors "
          "(B, pairs); written by tools/make_rnd_fixture.py")

FLOAT64_AGREEMENT = 2e-6  # |f32 - f64| <= this * max(1, |f64|) for every stored result
GRAD_AGREEMENT = 1e-3     # |g32 - g64| <= this * |g64| for every nonzero gradient entry
KINK_MARGIN = 1e-4        # |pre| >= this * (|W| |h| + |b|) for every predictor unit
BONUS_BATCH, UPDATE_BATCH, NORM_BATCH = 10, 12, 40
RMS_EPSILON = 1e-8        # added to the running variance before the square root
RMS_INITIAL_COUNT = 1e-4

BASE_CONFIG = {
    "part_dims": [2, 6],
    "layers_rpf_prior": [16, 16],
    "layers_rpf_predictor": [16, 16],
    "rpf_output_dim": 8,
    "rpf_embedding_dim": 12,
    "rpf_init_weight_scale": 10.0,
    "rpf_ensemble_size": 1,
    "rpf_beta": 0.0,
    "rpf_aleatoric_noise": 0.0,
    "lr_rpf": 1e-4,
    "adam_eps": 1e-8,
}


# ---- the two networks -----------------------------------------------------------------------

def linears(widths):
    return nn.ModuleList(nn.Linear(a, b) for a, b in zip(widths[:-1], widths[1:]))


def linears_for_parts(part_dims, width):
    return nn.ModuleList(nn.Linear(d, width) for d in part_dims)


def relu_stack(layers, h, record=None):
    """ReLU after every layer but the last; optionally records (pre-activation, input, layer)."""
    for i, layer in enumerate(layers):
        pre = layer(h)
        if record is not None:
            record.append((pre, h, layer))
        h = F.relu(pre) if i + 1 < len(layers) else pre
    return h


class RandomPrior(nn.Module):
    """Per-part embeddings, ReLU over their concatenation, a ReLU MLP; scaled and frozen."""

    def __init__(self, c):
        super().__init__()
        self.embed = linears_for_parts(c["part_dims"], c["rpf_embedding_dim"])
        self.mlp = linears([c["rpf_embedding_dim"] * len(c["part_dims"])] +
                           c["layers_rpf_prior"] + [c["rpf_output_dim"]])
        with torch.no_grad():
            for p in self.parameters():
                p.mul_(c["rpf_init_weight_scale"])
        self.requires_grad_(False)

    def forward(self, parts):
        h = torch.cat([e(x) for e, x in zip(self.embed, parts)], dim=-1)
        return relu_stack(self.mlp, F.relu(h))

    def arena(self, prefix):
        out = {}
        for p, layer in enumerate(self.embed):
            out[f"{prefix}.embed{p}.weight"] = layer.weight
            out[f"{prefix}.embed{p}.bias"] = layer.bias
        for i, layer in enumerate(self.mlp):
            out[f"{prefix}.mlp.fc{i}.weight"] = layer.weight
            out[f"{prefix}.mlp.fc{i}.bias"] = layer.bias
        return out


class Predictor(nn.Module):
    """A ReLU MLP on the concatenated parts."""

    def __init__(self, c):
        super().__init__()
        self.fc = linears([sum(c["part_dims"])] + c["layers_rpf_predictor"] + [c["rpf_output_dim"]])

    def forward(self, parts, record=None):
        return relu_stack(self.fc, torch.cat(parts, dim=-1), record)

    def arena(self, prefix):
        out = {}
        for i, layer in enumerate(self.fc):
            out[f"{prefix}.fc{i}.weight"] = layer.weight
            out[f"{prefix}.fc{i}.bias"] = layer.bias
        return out


# ---- the computation ------------------------------------------------------------------------

def running_var(batch64):
    """Statistics from (0, 1, 1e-4) merged with one batch: its mean and unbiased variance."""
    mean, var, count = torch.zeros(batch64.shape[1], dtype=torch.float64), \
        torch.ones(batch64.shape[1], dtype=torch.float64), RMS_INITIAL_COUNT
    b_mean, b_var, b_count = batch64.mean(dim=0), batch64.var(dim=0), batch64.shape[0]
    delta = b_mean - mean
    total = count + b_count
    m2 = var * count + b_var * b_count + delta ** 2 * count * b_count / total
    return m2 / total


def reference_f32_running_var(batch32):
    """The same in float32 tensors, as the reference's RunningMeanStd computes it."""
    mean, var, count = torch.zeros(batch32.shape[1]), torch.ones(batch32.shape[1]), 1e-4
    b_mean, b_var, b_count = batch32.mean(dim=0), batch32.var(dim=0), batch32.shape[0]
    delta = b_mean - mean
    total = count + b_count
    return (var * count + b_var * b_count + torch.pow(delta, 2) * count * b_count / total) / total


def normalise(parts, divisors):
    if divisors is None:
        return [x.clone() for x in parts]
    out = []
    for x, d in zip(parts, divisors):
        x = x.clone()
        mask = d[1]
        x[..., mask] = x[..., mask] / d[0][mask]
        out.append(x)
    return out


def divisors_of(var64, dtype):
    """sqrt(var + 1e-8) (in float64, then rounded to dtype) and the mask var != 0."""
    return (torch.sqrt(var64 + RMS_EPSILON).to(dtype), var64 != 0)


def run(prior, predictor, c, data, var64):
    """Everything the fixture stores, in the dtype of the networks."""
    dtype = next(predictor.parameters()).dtype
    div = None if var64 is None else [divisors_of(v, dtype) for v in var64]
    cast = {k: [x.to(dtype) for x in v] for k, v in data.items()}

    def errors(parts):
        x = normalise(parts, div)
        with torch.no_grad():
            return (prior(x) - predictor(x)).pow(2).mean(dim=-1).unsqueeze(-1)  # (B, pairs)

    e = errors(cast["bonus_x"])
    bonus = (e.mean(dim=-1) - c["rpf_aleatoric_noise"]).clamp(min=0.0)

    opt = torch.optim.Adam(predictor.parameters(), lr=c["lr_rpf"], eps=c["adam_eps"])
    x = normalise(cast["update_x"], div)
    record = []
    g = predictor(x, record)
    with torch.no_grad():
        f = prior(x)
    loss = (f - g).pow(2).mean(dim=1).mean(dim=0)
    opt.zero_grad()
    loss.backward()
    grads = {k: p.grad.detach().clone() for k, p in predictor.arena("predictor0").items()}
    opt.step()
    after = {k: p.detach().clone() for k, p in predictor.arena("predictor0").items()}
    margin = min(((pre.abs() / (h.abs() @ layer.weight.abs().t() + layer.bias.abs()))
                  .min().item() for pre, h, layer in record[:-1]))
    return {"errors": e, "bonus": bonus, "loss": loss.detach(), "grads": grads,
            "after": after, "errors_after": errors(cast["bonus_x"])}, margin


def flat(result):
    out = [("errors", result["errors"]), ("bonus", result["bonus"]), ("loss", result["loss"]),
           ("errors_after", result["errors_after"])]
    out += [("grad." + k, v) for k, v in result["grads"].items()]
    out += [("after." + k, v) for k, v in result["after"].items()]
    return out


def draw_parts(gen, n, state_scale, state_shift, mean_scale, logvar_shift, logvar_scale):
    state = state_shift + state_scale * torch.rand(n, 2, generator=gen)
    mean = mean_scale * torch.randn(n, 3, generator=gen)
    logvar = logvar_shift + logvar_scale * torch.randn(n, 3, generator=gen)
    return [state, torch.cat([mean, logvar], dim=-1)]


def make_case(name, norm_inputs, seed):
    c = dict(BASE_CONFIG, rpf_norm_inputs=norm_inputs)
    torch.manual_seed(seed)
    prior, predictor = RandomPrior(c), Predictor(c)
    gen = torch.Generator().manual_seed(seed + 1000)
    if norm_inputs:  # inputs far from unit scale, so the division matters
        shape = dict(state_scale=4.0, state_shift=1.0, mean_scale=3.0, logvar_shift=-2.0,
                     logvar_scale=1.5)
    else:
        shape = dict(state_scale=2.0, state_shift=-1.0, mean_scale=1.0, logvar_shift=-1.0,
                     logvar_scale=0.5)
    data = {"bonus_x": draw_parts(gen, BONUS_BATCH, **shape),
            "update_x": draw_parts(gen, UPDATE_BATCH, **shape)}
    var64 = None
    if norm_inputs:
        data["norm_x"] = draw_parts(gen, NORM_BATCH, **shape)
        var64 = [running_var(x.double()) for x in data["norm_x"]]
        for v, x in zip(var64, data["norm_x"]):
            ref = torch.sqrt(reference_f32_running_var(x).double() + RMS_EPSILON)
            gap = ((ref - torch.sqrt(v + RMS_EPSILON)).abs() / torch.sqrt(v + RMS_EPSILON)).max()
            assert gap <= 1e-6, f"{name}: float32 statistics differ from float64 by {gap:.1e}"
            assert ((v - 1).abs() > 0.2).any(), f"{name}: the normalisation is nearly the identity"

    initial = {**{k: v.detach().clone() for k, v in prior.arena("prior0").items()},
               **{k: v.detach().clone() for k, v in predictor.arena("predictor0").items()}}
    result, margin = run(prior, predictor, c, data, var64)
    assert margin >= KINK_MARGIN, f"{name}: a predictor unit is {margin:.1e} from its kink"

    prior64, predictor64 = copy.deepcopy(prior).double(), copy.deepcopy(predictor).double()
    with torch.no_grad():
        for k, p in {**prior64.arena("prior0"), **predictor64.arena("predictor0")}.items():
            p.copy_(initial[k].double())
    result64, _ = run(prior64, predictor64, c, data, var64)
    gaps = {k: scaled_error(a, b) for (k, a), (_, b) in zip(flat(result), flat(result64))}
    worst_key = max(gaps, key=gaps.get)
    worst = gaps[worst_key]
    assert worst <= FLOAT64_AGREEMENT, \
        f"{name}: float32 torch is {worst:.2e} from float64 ({worst_key})"
    grad_gap = 0.0
    for k, g in result["grads"].items():
        g64 = result64["grads"][k]
        nz = g64 != 0
        assert ((g == 0) == ~nz).all(), f"{name}: {k} has a different set of zero gradients"
        if nz.any():
            grad_gap = max(grad_gap, ((g.double() - g64).abs()[nz] / g64.abs()[nz]).max().item())
    assert grad_gap <= GRAD_AGREEMENT, f"{name}: a gradient differs from float64 by {grad_gap:.1e}"

    case = {"name": name, "config": c, "params": initial}
    if norm_inputs:
        case["norm_x"] = {"state": data["norm_x"][0], "belief": data["norm_x"][1]}
        case["running_var"] = {"state": var64[0].float(), "belief": var64[1].float()}
    case.update({
        "bonus_x": {"state": data["bonus_x"][0], "belief": data["bonus_x"][1]},
        "errors": result["errors"], "bonus": result["bonus"],
        "update_x": {"state": data["update_x"][0], "belief": data["update_x"][1]},
        "loss": result["loss"], "predictor_grads": result["grads"],
        "predictor_after": result["after"], "errors_after": result["errors_after"],
    })
    print(f"{name}: e in [{result['errors'].min():.4g}, {result['errors'].max():.4g}], loss "
          f"{result['loss'].item():.6g}, kink margin {margin:.1e}, float32 vs float64 "
          f"{worst:.1e} ({worst_key}), gradients vs float64 {grad_gap:.1e}")
    return case


def main():
    deterministic_torch()
    cases = [make_case("plain", False, 21), make_case("norm_inputs", True, 23)]
    write_fixture(FILE, LAYOUT, {"cases": cases})


if __name__ == "__main__":
    main()
