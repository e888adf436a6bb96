#!/usr/bin/python3
"""Write tests/data/rl2_rollout.json, the PyTorch reference for tests/rl2/test_rl2_fixture.cpp.

The fixture pins the RL2 core's rollout gradient (vae::RnnEncoder::encode_rollout and
backward_rollout, and rl2::Rl2 around them; include/hyperx/vae/encoder.hpp,
include/hyperx/rl2/rl2.hpp) to a PyTorch computation with the semantics of the authors' HyperX
code for RL2 (rlloss_through_encoder, disable_decoder, add_nonlinearity_to_latent): at a PPO
update the latents of the whole rollout are recomputed with the current core and the policy
loss is back-propagated through time into it.

  * the core embeds (a_t, s_{t+1}, r_{t+1}) with one-layer ReLU feature extractors,
    concatenates [e_a; e_s; e_r], runs one GRU cell (torch's gate order r, z, n) and two
    linear heads mu, logvar; no layers before or after the GRU;
  * a rollout of T steps of B environments starts mid-meta-episode from the hidden states h0
    (a constant: no gradient flows into it), and the state after a step whose done flag is set
    is reset to zero, so the next step starts from zero:
        h = h0;  for t: h = GRU(x_t, h) * (1 - done_t)
    the policy acted on b_0 = heads(h0) and b_{t+1} = heads(h after step t), t < T - 1: T B
    beliefs (b_T, after the last step, is not one of them);
  * the latent the policy reads is [relu(mu); relu(logvar)] (add_nonlinearity_to_latent);
  * loss = sum(W * latent) for a fixed random W over all T B columns, so the gradient runs
    through the latent ReLU, the heads, the GRU over time (across and not across the resets)
    and the embeddings' ReLUs.

Two cases share the parameters, the rollout (inputs, done flags) and W:
  encoder  h0 is random (uniform in (-0.9, 0.9)), for RnnEncoder<double> with a
           ParameterArena: encode_rollout, backward_rollout of the masked dL/dmean and
           dL/dlogvar (the ReLU's derivative [x > 0], as Rl2 applies it);
  rl2      h0 is the GRU's state after a running meta-episode of P steps from the zero state
           (no done flag in it), as Rl2::encode_running computes it at the start of a rollout;
           for Rl2<double>: encode_running, observe the prefix, encode_running, observe the
           rollout, encode_rollout, backward_rollout on every column with dL/dlatent = W. The
           core's gradient norm is stored too (the test disables clipping to read the raw
           gradient after the step).

The done pattern (T = 5, B = 3, flags after step t):
  env 0: t = 1 and t = 2 (a meta-episode of a single step in between);
  env 1: t = 3;
  env 2: t = 0 (right after the first step) and t = T - 1 (the last step: changes no belief).

Everything is computed in float64 (torch.float64 throughout) and written exactly: float64 values
with repr's shortest round-trip text (fixture_common.number). The script checks that its step
loop without resets is torch.nn.GRU's own sequence, that the gradients agree with central
finite differences (torch.autograd.gradcheck over every parameter) and that no ReLU
pre-activation (embeddings and latent heads, both cases) lies within 1e-4 of its kink; it also
requires that every embedding unit and every latent entry is active in some column, and that
the latent ReLU cuts some entries, so that every parameter gets a gradient and both sides of
the ReLU are exercised.

Stored: the configuration, T, B, the rollout (actions, states = s_{t+1}, rewards = r_{t+1},
prev_obs = s_t, done), W, every parameter under its hyperx arena name ("encoder.gru.weight_ih",
"encoder.action_embed.weight", ...), and per case h0, mu, logvar, latent, the loss and its
gradient with respect to every parameter (and, for rl2, the prefix and the gradient norm).
Tensors are in torch's layout: weights (out, in), biases (out), sequences (T, B, F), done (T, B),
h0 (B, H). Needs PyTorch (Debian's, for /usr/bin/python3):

  /usr/bin/python3 tools/make_rl2_fixture.py
"""

import os
import sys

import torch
import torch.nn.functional as F
from torch import nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fixture_common import deterministic_torch, first_seed, write_fixture  # noqa: E402

FILE = "rl2_rollout.json"
LAYOUT = ("torch layout: weights are (out, in), sequences (T, B, F), done (T, B), h0 (B, H); "
          "float64; written by tools/make_rl2_fixture.py")

RELU_MARGIN = 1e-4  # every ReLU pre-activation at least this far from 0

CONFIG = {
    "state_dim": 3, "action_dim": 2,
    "action_embedding_size": 4, "state_embedding_size": 5, "reward_embedding_size": 3,
    "encoder_layers_before_gru": [], "encoder_gru_hidden_size": 6,
    "encoder_layers_after_gru": [], "latent_dim": 4, "squash_actions": False,
    "add_nonlinearity_to_latent": True,
}
T, B, P = 5, 3, 2
DONES = [(1, 0), (2, 0), (3, 1), (0, 2), (4, 2)]  # (step t, environment b)


class Relu:
    """ReLU that records how close any pre-activation came to the kink."""

    def __init__(self):
        self.closest = float("inf")

    def __call__(self, x):
        self.closest = min(self.closest, x.detach().abs().min().item())
        return F.relu(x)


class Core(nn.Module):
    """The VariBAD encoder as the RL2 core; `names()` maps it to hyperx's arena."""

    def __init__(self, c):
        super().__init__()
        emb_a, emb_s, emb_r = (c["action_embedding_size"], c["state_embedding_size"],
                               c["reward_embedding_size"])
        H, L = c["encoder_gru_hidden_size"], c["latent_dim"]
        self.enc_action = nn.Linear(c["action_dim"], emb_a)
        self.enc_state = nn.Linear(c["state_dim"], emb_s)
        self.enc_reward = nn.Linear(1, emb_r)
        self.gru = nn.GRUCell(emb_a + emb_s + emb_r, H)  # U(-1/sqrt(H), 1/sqrt(H)), biases too
        self.mu = nn.Linear(H, L)
        self.logvar = nn.Linear(H, L)
        # torch's default initialisation leaves some ReLU units dead over a rollout this small
        # (the latent varies little between columns): small embedding and head biases and
        # larger head weights make every unit active somewhere and the latent ReLU cut some.
        with torch.no_grad():
            for layer in (self.enc_action, self.enc_state, self.enc_reward, self.mu, self.logvar):
                layer.bias.uniform_(-0.2, 0.2)
            for layer in (self.mu, self.logvar):
                layer.weight.mul_(2.5)

    def names(self):
        """[(hyperx arena name, torch parameter)] for every tensor of the core."""
        out = []
        for name, layer in (("action_embed", self.enc_action), ("state_embed", self.enc_state),
                            ("reward_embed", self.enc_reward)):
            out += [(f"encoder.{name}.weight", layer.weight), (f"encoder.{name}.bias", layer.bias)]
        for w in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):
            out.append((f"encoder.gru.{w}", getattr(self.gru, w)))
        for name, layer in (("mu", self.mu), ("logvar", self.logvar)):
            out += [(f"encoder.{name}.weight", layer.weight), (f"encoder.{name}.bias", layer.bias)]
        assert len(out) == len(list(self.parameters())), "a parameter has no hyperx name"
        return out

    def embed(self, d, relu):
        """[e_a; e_s; e_r] of (T, B, .) inputs, and the embeddings' ReLU activity (units)."""
        parts = [relu(self.enc_action(d["actions"])), relu(self.enc_state(d["states"])),
                 relu(self.enc_reward(d["rewards"]))]
        active = torch.cat([(p > 0).flatten(0, 1).any(0) for p in parts])
        return torch.cat(parts, dim=-1), active

    def run(self, x, h, keep=None):
        """h after each step from h (B, H): h <- GRU(x_t, h) * keep_t; (T, B, H)."""
        hs = []
        for t in range(x.shape[0]):
            h = self.gru(x[t], h)
            if keep is not None:
                h = h * keep[t].unsqueeze(1)
            hs.append(h)
        return torch.stack(hs)


def rollout(core, d, h0, W):
    """The beliefs the policy acted on, their latent and loss = sum(W * latent)."""
    relu = Relu()
    x, active = core.embed(d, relu)
    hs = core.run(x, h0.detach(), keep=1.0 - d["done"])
    g = torch.cat((h0.detach().unsqueeze(0), hs[:-1]))          # b_0 = heads(h0), b_{t+1}
    mu, logvar = core.mu(g), core.logvar(g)
    latent = torch.cat((relu(mu), relu(logvar)), dim=-1)       # (T, B, 2 L)
    loss = (W * latent).sum()
    return {"mu": mu, "logvar": logvar, "latent": latent, "loss": loss,
            "closest": relu.closest, "embed_active": active}


def evaluate(core, d, h0, W):
    """rollout(...) detached, with d loss / d parameter under hyperx names."""
    core.zero_grad()
    out = rollout(core, d, h0, W)
    out["loss"].backward()
    grads = {name: p.grad.detach().clone() for name, p in core.names()}
    result = {k: (v.detach() if isinstance(v, torch.Tensor) else v) for k, v in out.items()}
    result["grads"] = grads
    return result


def make_data(c, gen):
    S, A = c["state_dim"], c["action_dim"]
    steps = P + T  # the running prefix of the rl2 case, then the rollout
    states = torch.empty(steps + 1, B, S).uniform_(-1, 1, generator=gen)  # s_0 .. s_{P+T}
    d = {
        "actions": torch.randn(steps, B, A, generator=gen),
        "prev_obs": states[:-1],
        "states": states[1:],
        "rewards": torch.empty(steps, B, 1).uniform_(-1, 1, generator=gen),
    }
    done = torch.zeros(T, B)
    for t, b in DONES:
        done[t, b] = 1.0
    prefix = {k: v[:P] for k, v in d.items()}
    prefix["done"] = torch.zeros(P, B)
    roll = {k: v[P:] for k, v in d.items()}
    roll["done"] = done
    return prefix, roll


def check_case(core, d, h0, W, name):
    """The checks of one case; None if the case is unusable (a ReLU near its kink, a unit never
    active, or the latent ReLU cutting nothing)."""
    r = evaluate(core, d, h0, W)
    if r["closest"] < RELU_MARGIN or not bool(r["embed_active"].all()):
        return None
    on = r["latent"] > 0
    if not bool(on.flatten(0, 1).any(0).all()) or bool(on.all()):
        return None

    # d loss / d parameter against central finite differences (every parameter).
    assert gradcheck_parameters(core, d, h0, W), f"{name}: autograd disagrees with differences"
    return r


def gradcheck_parameters(core, d, h0, W):
    """torch.autograd.gradcheck of the loss as a function of every parameter tensor, written
    out functionally with the GRU's equations (so it also checks nn.GRUCell's)."""
    names = [n for n, _ in core.names()]
    base = {n: p.detach().clone() for n, p in core.names()}

    def loss(*values):
        mods = dict(zip(names, values))
        x = torch.cat([F.relu(F.linear(d[k], mods[f"encoder.{e}.weight"],
                                       mods[f"encoder.{e}.bias"]))
                       for k, e in (("actions", "action_embed"), ("states", "state_embed"),
                                    ("rewards", "reward_embed"))], dim=-1)
        h, hs = h0.detach(), []
        keep = 1.0 - d["done"]
        for t in range(T):  # torch's GRU equations, gate order (r, z, n)
            gi = F.linear(x[t], mods["encoder.gru.weight_ih"], mods["encoder.gru.bias_ih"])
            gh = F.linear(h, mods["encoder.gru.weight_hh"], mods["encoder.gru.bias_hh"])
            (ir, iz, i_n), (hr, hz, hn) = gi.chunk(3, dim=-1), gh.chunk(3, dim=-1)
            r, z = torch.sigmoid(ir + hr), torch.sigmoid(iz + hz)
            n = torch.tanh(i_n + r * hn)
            h = ((1 - z) * n + z * h) * keep[t].unsqueeze(1)
            hs.append(h)
        g = torch.cat((h0.detach().unsqueeze(0), torch.stack(hs)[:-1]))
        mu = F.linear(g, mods["encoder.mu.weight"], mods["encoder.mu.bias"])
        lv = F.linear(g, mods["encoder.logvar.weight"], mods["encoder.logvar.bias"])
        return (W * torch.cat((F.relu(mu), F.relu(lv)), dim=-1)).sum()

    inputs = tuple(base[n].clone().requires_grad_() for n in names)
    # The functional loss is the module's loss.
    with torch.no_grad():
        module_loss = rollout(core, d, h0, W)["loss"]
    assert torch.allclose(loss(*inputs).detach(), module_loss, rtol=1e-14, atol=1e-14)
    return torch.autograd.gradcheck(loss, inputs, eps=1e-6, atol=1e-7, rtol=1e-5)


def make_fixture(seed):
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed + 1)
    c = CONFIG
    core = Core(c)
    prefix, roll = make_data(c, gen)
    H, L = c["encoder_gru_hidden_size"], c["latent_dim"]
    W = torch.randn(T, B, 2 * L, generator=gen)

    # The step loop without resets is torch's own sequence GRU.
    with torch.no_grad():
        x, _ = core.embed(roll, Relu())
        h_rand = torch.empty(B, H).uniform_(-0.9, 0.9, generator=gen)
        seq = nn.GRU(x.shape[-1], H)
        for w in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):
            getattr(seq, w + "_l0").copy_(getattr(core.gru, w))
        full = seq(x, h_rand.unsqueeze(0))[0]
        assert torch.allclose(full, core.run(x, h_rand), rtol=0, atol=1e-14)

        # rl2: h0 is the state after the running prefix (from zero, no reset, no gradient)
        xp, _ = core.embed(prefix, Relu())
        h_prefix = core.run(xp, torch.zeros(B, H))[-1]

    cases = {}
    for name, h0 in (("encoder", h_rand), ("rl2", h_prefix)):
        r = check_case(core, roll, h0, W, name)
        if r is None:
            return None
        case = {"h0": h0, "mu": r["mu"], "logvar": r["logvar"], "latent": r["latent"],
                "loss": r["loss"].item(), "grads": r["grads"]}
        if name == "rl2":
            case["prefix"] = {k: prefix[k] for k in ("prev_obs", "actions", "states", "rewards")}
            case["grad_norm"] = torch.cat([g.flatten() for g in r["grads"].values()]).norm().item()
        cases[name] = case
        print(f"{name}: seed {seed}, loss {case['loss']:.6f}, closest ReLU kink "
              f"{r['closest']:.1e}, latent entries cut by the ReLU "
              f"{(r['latent'] <= 0).sum().item()} of {r['latent'].numel()}")

    return {
        "seed": seed, "steps": T, "batch": B, "prefix_steps": P, "config": c,
        "actions": roll["actions"], "states": roll["states"], "rewards": roll["rewards"],
        "prev_obs": roll["prev_obs"], "done": roll["done"].long(), "W": W,
        "params": {n: p.detach() for n, p in core.names()},
        "cases": cases,
    }


def lists(value):
    """float64 tensors to nested lists of Python floats (written exactly by fixture_common)."""
    if isinstance(value, torch.Tensor):
        assert value.dtype in (torch.float64, torch.int64), value.dtype
        return value.detach().tolist()
    if isinstance(value, dict):
        return {k: lists(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [lists(v) for v in value]
    return value


def main():
    deterministic_torch()
    torch.set_default_dtype(torch.float64)
    fixture = first_seed(make_fixture, 0, "no seed keeps the ReLUs off their kinks and active")
    write_fixture(FILE, LAYOUT, lists(fixture))


if __name__ == "__main__":
    main()
