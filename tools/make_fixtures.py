#!/usr/bin/python3
"""Write the PyTorch reference fixtures tests/data/*.json for tests/nn/test_torch_fixtures.cpp.

Each file holds the inputs, parameters, outputs and autograd gradients of one family of
modules, computed by PyTorch in float32 from fixed seeds:

  linear.json         nn.Linear(5, 4), batch 3
  mlp.json            6 -> 8 -> 8 -> 3 MLPs with tanh, ReLU and ELU hidden activations
  gru.json            nn.GRU(5, 7) over T = 6, B = 3 with reset masks and truncated BPTT,
                      and one single step with B = 4
  adam.json           torch.optim.Adam(lr=0.01) for 5 steps on 20 parameters
  losses.json         F.mse_loss, F.smooth_l1_loss and the KL of two diagonal Gaussians
  distributions.json  Normal (log_prob, entropy) and Categorical (log_prob, entropy)

Gradients come from loss = sum(output * G) for a fixed random upstream gradient G (or the
scalar loss itself for the mean-reduced losses). Tensors are stored in torch's layout as
nested lists: a batch is (B, F) and a sequence (T, B, F); the C++ test transposes them to
hyperx's features x batch, time-major columns. Every number is a float32 value written with
the fewest digits that parse back (as a double, then rounded to float) to exactly that value.

The fixtures are committed; this script is only needed to regenerate them and is not needed
to build or run the tests. It needs PyTorch (Debian's, for /usr/bin/python3):

  /usr/bin/python3 tools/make_fixtures.py
"""

import os
import sys

import torch
import torch.nn.functional as F
from torch import nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fixture_common import deterministic_torch, write_fixture  # noqa: E402

LAYOUT = ("torch layout: a batch is (B, F), a sequence (T, B, F); "
          "weights are (out, in); written by tools/make_fixtures.py")


# ---- fixtures ----------------------------------------------------------------------------

def linear():
    torch.manual_seed(1)
    layer = nn.Linear(5, 4)
    x = torch.randn(3, 5, requires_grad=True)
    G = torch.randn(3, 4)
    y = layer(x)
    (y * G).sum().backward()
    return {
        "in_features": 5, "out_features": 4,
        "weight": layer.weight, "bias": layer.bias,
        "x": x, "G": G, "y": y,
        "dweight": layer.weight.grad, "dbias": layer.bias.grad, "dx": x.grad,
    }


def mlp():
    widths = [6, 8, 8, 3]
    cases = []
    for seed, (name, act) in enumerate(
            [("tanh", nn.Tanh), ("relu", nn.ReLU), ("elu", nn.ELU)], start=10):
        torch.manual_seed(seed)
        linears = [nn.Linear(widths[i], widths[i + 1]) for i in range(len(widths) - 1)]
        x = torch.randn(4, widths[0], requires_grad=True)
        G = torch.randn(4, widths[-1])
        h = x
        for i, layer in enumerate(linears):
            pre = layer(h)
            # A ReLU kink within rounding of a pre-activation would make the fixture fragile.
            assert name != "relu" or pre.abs().min() > 1e-3, "pre-activation too close to 0"
            h = act()(pre) if i + 1 < len(linears) else pre
        (h * G).sum().backward()
        params, grads = {}, {}
        for i, layer in enumerate(linears):
            for pname in ("weight", "bias"):
                params[f"fc{i}.{pname}"] = getattr(layer, pname)
                grads[f"fc{i}.{pname}"] = getattr(layer, pname).grad
        cases.append({"activation": name, "widths": widths, "params": params,
                      "x": x, "G": G, "y": h, "grads": grads, "dx": x.grad})
    return {"output_activation": "identity", "cases": cases}


def gru():
    torch.manual_seed(3)
    I, H, T, B = 5, 7, 6, 3
    cell = nn.GRU(I, H)
    x = torch.randn(T, B, I)
    h0 = 0.5 * torch.randn(B, H)
    G = torch.randn(T, B, H)
    ones = torch.ones(T, B)
    resets = ones.clone()
    for t, b in [(0, 1), (2, 0), (3, 1), (4, 2)]:  # one reset of h0, three mid-sequence
        resets[t, b] = 0.0
    weights = ["weight_ih", "weight_hh", "bias_ih", "bias_hh"]

    def run(masks, truncate):
        """torch step by step: mask the state before each step, detach it every k steps."""
        cell.zero_grad()
        xr = x.clone().requires_grad_()
        h0r = h0.clone().requires_grad_()
        h, hs = h0r, []
        for t in range(T):
            if truncate and t > 0 and t % truncate == 0:
                h = h.detach()
            h = h * masks[t].unsqueeze(1)
            h = cell(xr[t:t + 1], h.unsqueeze(0))[1][0]
            hs.append(h)
        hs = torch.stack(hs)
        (hs * G).sum().backward()
        return hs, xr.grad, h0r.grad, {w: getattr(cell, w + "_l0").grad.clone() for w in weights}

    cases = []
    for name, masks, truncate in [("resets", resets, 0), ("no_resets", ones, 0),
                                  ("truncated_k2_resets", resets, 2),
                                  ("truncated_k3", ones, 3)]:
        hs, dx, dh0, grads = run(masks, truncate)
        cases.append({"name": name, "masks": masks, "truncate": truncate, "hs": hs, "dx": dx,
                      "dh0": dh0, "grads": grads})
    # The step-by-step loop without resets is torch's own sequence GRU.
    with torch.no_grad():
        full = cell(x, h0.unsqueeze(0))[0]
    assert torch.allclose(full, cases[1]["hs"], atol=1e-6)

    x1 = torch.randn(4, I)
    h1 = torch.randn(4, H)
    with torch.no_grad():
        h1_next = cell(x1.unsqueeze(0), h1.unsqueeze(0))[1][0]
    return {
        "input_size": I, "hidden_size": H, "steps": T, "batch": B,
        "params": {w: getattr(cell, w + "_l0") for w in weights},
        "x": x, "h0": h0, "G": G, "cases": cases,
        "step": {"x": x1, "h": h1, "h_next": h1_next},
    }


def adam():
    torch.manual_seed(4)
    n, steps = 20, 5
    lr, betas, eps = 0.01, (0.9, 0.999), 1e-8
    p = nn.Parameter(torch.randn(n))
    initial = p.detach().clone()
    # Gradients of 0.5 sum a (p - c)^2 with curvatures over four decades, one parameter with
    # a zero gradient and two with gradients near eps (where eps's placement matters).
    a = 10.0 ** torch.empty(n).uniform_(-3.0, 1.0)
    a[0], a[1], a[2] = 0.0, 1e-7, 3e-8
    c = torch.randn(n)
    opt = torch.optim.Adam([p], lr=lr, betas=betas, eps=eps)
    grads, params = [], []
    for _ in range(steps):
        opt.zero_grad()
        (0.5 * (a * (p - c) ** 2).sum()).backward()
        grads.append(p.grad.detach().clone())
        opt.step()
        params.append(p.detach().clone())
    return {
        "lr": lr, "beta1": betas[0], "beta2": betas[1], "eps": eps,
        "note": "grads[k] is the gradient given to step k + 1, params[k] the values after it",
        "initial": initial, "grads": grads, "params": params,
    }


def losses():
    torch.manual_seed(5)
    pred = torch.randn(4, 3, requires_grad=True)
    target = torch.randn(4, 3)
    value = F.mse_loss(pred, target)
    value.backward()
    mse = {"pred": pred, "target": target, "value": value, "grad": pred.grad}

    # Differences on both sides of |d| = 1, none close to the switch.
    d = torch.tensor([[0.3, -0.7, 1.5], [-2.2, 0.05, -0.95], [1.2, -1.8, 2.7],
                      [-0.4, 0.8, -3.1]])
    pred = torch.randn(4, 3).requires_grad_()
    target = (pred - d).detach()
    actual = (pred - target).detach().abs()
    assert ((actual < 0.97) | (actual > 1.03)).all() and (actual < 1).any() and (actual > 1).any()
    value = F.smooth_l1_loss(pred, target, beta=1.0)
    value.backward()
    smooth_l1 = {"beta": 1.0, "pred": pred, "target": target, "value": value, "grad": pred.grad}

    latent, batch = 5, 4
    mu_q, mu_p = (torch.randn(batch, latent).requires_grad_() for _ in range(2))
    logvar_q, logvar_p = ((0.8 * torch.randn(batch, latent)).requires_grad_() for _ in range(2))
    w = torch.randn(batch)
    q = torch.distributions.Normal(mu_q, torch.exp(0.5 * logvar_q))
    p = torch.distributions.Normal(mu_p, torch.exp(0.5 * logvar_p))
    kl = torch.distributions.kl_divergence(q, p).sum(-1)
    formula = 0.5 * (logvar_p - logvar_q + (logvar_q.exp() + (mu_q - mu_p) ** 2)
                     / logvar_p.exp() - 1).sum(-1)
    assert torch.allclose(kl, formula, atol=1e-5)
    (kl * w).sum().backward()
    gaussian_kl = {"mu_q": mu_q, "logvar_q": logvar_q, "mu_p": mu_p, "logvar_p": logvar_p,
                   "w": w, "kl": kl, "dmu_q": mu_q.grad, "dlogvar_q": logvar_q.grad,
                   "dmu_p": mu_p.grad, "dlogvar_p": logvar_p.grad}
    return {"mse": mse, "smooth_l1": smooth_l1, "gaussian_kl": gaussian_kl}


def distributions():
    torch.manual_seed(6)
    batch, action_dim = 5, 3
    mean = torch.randn(batch, action_dim, requires_grad=True)
    log_std = (0.5 * torch.randn(action_dim)).requires_grad_()
    actions = (mean + 1.5 * log_std.exp() * torch.randn(batch, action_dim)).detach()
    dlogp = torch.randn(batch)
    dentropy = torch.tensor(-0.01)  # one upstream gradient for every sample's entropy
    pi = torch.distributions.Normal(mean, log_std.exp())
    logp = pi.log_prob(actions).sum(-1)
    entropy = pi.entropy().sum(-1)
    ((dlogp * logp).sum() + dentropy * entropy.sum()).backward()
    normal = {"mean": mean, "log_std": log_std, "actions": actions, "log_prob": logp,
              "entropy": entropy, "dlogp": dlogp, "dentropy": dentropy, "dmean": mean.grad,
              "dlog_std": log_std.grad}

    logits = (2.0 * torch.randn(batch, 4)).requires_grad_()
    dist = torch.distributions.Categorical(logits=logits)
    cat_actions = dist.sample()
    dlogp = torch.randn(batch)
    dentropy = torch.randn(batch)
    logp = dist.log_prob(cat_actions)
    entropy = dist.entropy()
    ((dlogp * logp).sum() + (dentropy * entropy).sum()).backward()
    categorical = {"logits": logits, "actions": cat_actions, "log_prob": logp,
                   "entropy": entropy, "dlogp": dlogp, "dentropy": dentropy,
                   "dlogits": logits.grad}
    return {"normal": normal, "categorical": categorical}


def main():
    deterministic_torch()
    for name, make in (("linear.json", linear), ("mlp.json", mlp), ("gru.json", gru),
                       ("adam.json", adam), ("losses.json", losses),
                       ("distributions.json", distributions)):
        write_fixture(name, LAYOUT, make())


if __name__ == "__main__":
    main()
