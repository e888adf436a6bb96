#!/usr/bin/python3
"""Write tests/data/vae_elbo.json, the PyTorch reference for tests/vae/test_vae_fixture.cpp.

The fixture pins the ELBO of the VariBAD belief model (include/hyperx/vae/) to a PyTorch
computation with the semantics of the authors' `VaribadVAE.compute_loss` for whole
trajectories without subsampling:

  * the encoder embeds (a_t, s_{t+1}, r_{t+1}) with one-layer ReLU feature extractors, runs
    the ReLU layers before the GRU, the GRU from a zero hidden state and the ReLU layers after
    it; b_0 (the prior) is the heads on the zero state, so there are T + 1 beliefs;
  * one reparameterised sample per belief, m_t = mu_t + exp(logvar_t / 2) * eps_t, with the
    noise eps given explicitly (it is stored in the fixture);
  * every ELBO term t decodes every transition k: the reward decoder sees
    [m_t; e(s_{k+1}); e(a_k); e(s_k)] (ONE state feature extractor for both states), the state
    decoder [m_t; e(s_k); e(a_k)]; the loss of a pair is the mean over output dimensions of
    the squared error; reward targets are divided by max(1, max |r|) when
    normalise_rew_targets;
  * reconstruction terms: average (vae_avg_elbo_terms) or sum over ELBO terms, average
    (vae_avg_reconstruction_terms) or sum over decodes, mean over trajectories;
  * KL(q_t || q_{t-1}) with N(0, I) before b_0: average or sum over terms, SUM over
    trajectories; the task loss (cross-entropy on ids, or MSE on task vectors) likewise;
  * total = rew_loss_coeff * rew + state_loss_coeff * state + task_loss_coeff * task
            + kl_weight * kl.

The reference has no padding masks (it needs equal lengths without subsampling), so for
trajectories of unequal lengths this script masks the padded steps as hyperx does: for
trajectory b of length L_b the ELBO terms are t = 0..L_b, the decodes k = 0..L_b - 1, and the
averages run over those. For equal lengths the script asserts that the masked computation
equals the unmasked one (the reference's tensor shapes and reductions), so the masked version
is that reference extended, not a different loss.

Cases:
  equal_lengths_sums      lengths (5, 5, 5); reward, state and task-id decoders; sums over
                          ELBO terms and decodes; raw reward targets; layers after the GRU.
  treasure_mountain_avgs  lengths (5, 5, 5); reward and state decoders; average over ELBO
                          terms, sum over decodes; rewards up to 3 in magnitude normalised;
                          tanh on actions; no layers after the GRU.
  unequal_lengths_masked  lengths (5, 3, 1), zero padding; reward, state and task-vector (MSE)
                          decoders; averages over ELBO terms and decodes; normalised rewards.

Every parameter is stored under its hyperx arena name ("encoder.gru.weight_ih",
"reward_decoder.mlp.rest.fc0.weight", ...), with the gradient of `total` with respect to it.
Tensors are in torch's layout: weights (out, in), sequences (T, B, F), eps (T + 1, B, latent).
Values are computed in float32 and written as exact float32 values (fixture_common.number);
the script also recomputes everything in float64 and asserts that float32 torch is within
1e-6 (scaled as the test's tolerance) of it, and that no ReLU pre-activation lies within 1e-4
of its kink, so that the test's 1e-5 tolerance is not at the mercy of rounding.

Needs PyTorch (Debian's, for /usr/bin/python3):

  /usr/bin/python3 tools/make_vae_fixture.py
"""

import copy
import os
import sys

import torch
import torch.nn.functional as F
from torch import nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fixture_common import deterministic_torch, first_seed, scaled_error, write_fixture  # noqa: E402

FILE = "vae_elbo.json"
LAYOUT = ("torch layout: weights are (out, in), sequences (T, B, F), eps (T + 1, B, latent), "
          "tasks (B, task_dim); written by tools/make_vae_fixture.py")

FLOAT64_AGREEMENT = 1e-6  # |f32 - f64| <= this * max(1, |f64|) for every stored result
RELU_MARGIN = 1e-4        # every ReLU pre-activation at least this far from 0


# ---- the model (the reference's architecture) ---------------------------------------------

class Relu:
    """ReLU that records how close any pre-activation came to the kink."""

    def __init__(self):
        self.closest = float("inf")

    def __call__(self, x, valid=None):
        a = x.detach().abs()
        if valid is not None:
            a = a[valid.expand_as(a)]
        if a.numel():
            self.closest = min(self.closest, a.min().item())
        return F.relu(x)


class Model(nn.Module):
    """Encoder and decoders with the reference's layers; `names()` maps them to hyperx."""

    def __init__(self, c):
        super().__init__()
        self.c = c
        emb_a, emb_s, emb_r = (c["action_embedding_size"], c["state_embedding_size"],
                               c["reward_embedding_size"])
        S, A, L, H = c["state_dim"], c["action_dim"], c["latent_dim"], c["encoder_gru_hidden_size"]
        # encoder
        self.enc_action = nn.Linear(A, emb_a)
        self.enc_state = nn.Linear(S, emb_s)
        self.enc_reward = nn.Linear(1, emb_r)
        self.before = nn.ModuleList(self._stack(emb_a + emb_s + emb_r,
                                                c["encoder_layers_before_gru"]))
        gru_in = c["encoder_layers_before_gru"][-1] if c["encoder_layers_before_gru"] else \
            emb_a + emb_s + emb_r
        self.gru = nn.GRU(gru_in, H)
        for name, p in self.gru.named_parameters():
            if "weight" in name:
                nn.init.orthogonal_(p)   # as the reference
            else:
                nn.init.uniform_(p, -0.3, 0.3)  # the reference zeroes them; nonzero tests more
        self.after = nn.ModuleList(self._stack(H, c["encoder_layers_after_gru"]))
        head = c["encoder_layers_after_gru"][-1] if c["encoder_layers_after_gru"] else H
        self.mu = nn.Linear(head, L)
        self.logvar = nn.Linear(head, L)
        # decoders
        if c["decode_reward"]:
            self.rew_state = nn.Linear(S, emb_s)
            self.rew_action = nn.Linear(A, emb_a)
            widths = self._stack(L + 2 * emb_s + emb_a, c["reward_decoder_layers"])
            self.rew_layers = nn.ModuleList(widths)
            self.rew_out = nn.Linear(self._last(L + 2 * emb_s + emb_a, c["reward_decoder_layers"]), 1)
        if c["decode_state"]:
            self.st_state = nn.Linear(S, emb_s)
            self.st_action = nn.Linear(A, emb_a)
            self.st_layers = nn.ModuleList(self._stack(L + emb_s + emb_a, c["state_decoder_layers"]))
            self.st_out = nn.Linear(self._last(L + emb_s + emb_a, c["state_decoder_layers"]), S)
        if c["decode_task"]:
            out = c["num_tasks"] if c["task_pred_type"] == "task_id" else c["task_dim"]
            self.task_layers = nn.ModuleList(self._stack(L, c["task_decoder_layers"]))
            self.task_out = nn.Linear(self._last(L, c["task_decoder_layers"]), out)

    @staticmethod
    def _stack(inp, widths):
        layers = []
        for w in widths:
            layers.append(nn.Linear(inp, w))
            inp = w
        return layers

    @staticmethod
    def _last(inp, widths):
        return widths[-1] if widths else inp

    def names(self):
        """[(hyperx arena name, torch parameter)] for every tensor of the model."""
        out = []

        def linear(name, layer):
            out.append((name + ".weight", layer.weight))
            out.append((name + ".bias", layer.bias))

        def split_mlp(prefix, layers, last):
            """hyperx's SplitInputMlp: fc0 is the first layer, rest.fc<i> the others."""
            all_layers = list(layers) + [last]
            linear(prefix + ".fc0", all_layers[0])
            for i, layer in enumerate(all_layers[1:]):
                linear(f"{prefix}.rest.fc{i}", layer)

        linear("encoder.action_embed", self.enc_action)
        linear("encoder.state_embed", self.enc_state)
        linear("encoder.reward_embed", self.enc_reward)
        for i, layer in enumerate(self.before):
            linear(f"encoder.before_gru.fc{i}", layer)
        for w in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):
            out.append((f"encoder.gru.{w}", getattr(self.gru, w + "_l0")))
        for i, layer in enumerate(self.after):
            linear(f"encoder.after_gru.fc{i}", layer)
        linear("encoder.mu", self.mu)
        linear("encoder.logvar", self.logvar)
        if self.c["decode_reward"]:
            linear("reward_decoder.state_embed", self.rew_state)
            linear("reward_decoder.action_embed", self.rew_action)
            split_mlp("reward_decoder.mlp", self.rew_layers, self.rew_out)
        if self.c["decode_state"]:
            linear("state_decoder.state_embed", self.st_state)
            linear("state_decoder.action_embed", self.st_action)
            split_mlp("state_decoder.mlp", self.st_layers, self.st_out)
        if self.c["decode_task"]:
            for i, layer in enumerate(list(self.task_layers) + [self.task_out]):
                linear(f"task_decoder.fc{i}", layer)
        assert len(out) == len(list(self.parameters())), "a parameter has no hyperx name"
        return out


# ---- the ELBO ------------------------------------------------------------------------------

def kl_to_previous(mean, logvar):
    """KL(q_t || q_{t-1}) for t = 0..T with q_{-1} = N(0, I), as the reference's formula."""
    K = mean.shape[-1]
    all_means = torch.cat((torch.zeros_like(mean[:1]), mean))
    all_logvars = torch.cat((torch.zeros_like(logvar[:1]), logvar))
    mu, m = all_means[1:], all_means[:-1]
    logE, logS = all_logvars[1:], all_logvars[:-1]
    return 0.5 * (logS.sum(-1) - logE.sum(-1) - K + (torch.exp(logE) / torch.exp(logS)).sum(-1)
                  + ((m - mu) / torch.exp(logS) * (m - mu)).sum(-1))


def elbo(model, d, masked, relu):
    """The loss terms of batch d. masked=False is the reference's compute_loss (equal lengths
    only); masked=True restricts every trajectory to its own terms and decodes."""
    c = model.c
    T, B = d["rewards"].shape[:2]
    lengths = d["lengths"]
    if not masked:
        assert all(L == T for L in lengths), "the unmasked ELBO needs equal full lengths"
    steps = torch.arange(T + 1).unsqueeze(1)                  # (T+1, 1)
    lens = torch.tensor(lengths).unsqueeze(0)                 # (1, B)
    term_ok = steps <= lens                                   # (T+1, B): ELBO terms t <= L_b
    decode_ok = steps[:T] < lens                              # (T, B): transitions k < L_b
    pair_ok = term_ok.unsqueeze(1) & decode_ok.unsqueeze(0)   # (T+1, T, B)
    n_terms = (lens + 1).squeeze(0).to(d["rewards"].dtype)
    n_decodes = lens.clamp(min=1).squeeze(0).to(d["rewards"].dtype)

    def act(x):
        return torch.tanh(x) if c["squash_actions"] else x

    # encoder: inputs (a_t, s_{t+1}, r_{t+1}), prior from the zero hidden state
    seq_ok = decode_ok.unsqueeze(-1)  # padded steps' activations do not matter
    h = torch.cat((relu(model.enc_action(act(d["actions"])), seq_ok),
                   relu(model.enc_state(d["next_obs"]), seq_ok),
                   relu(model.enc_reward(d["rewards"]), seq_ok)), dim=-1)
    for layer in model.before:
        h = relu(layer(h), seq_ok)
    h0 = torch.zeros(1, B, c["encoder_gru_hidden_size"], dtype=h.dtype)
    out, _ = model.gru(h, h0)
    g = torch.cat((h0, out))                                  # (T+1, B, H)
    for layer in model.after:
        g = relu(layer(g), term_ok.unsqueeze(-1))
    mean, logvar = model.mu(g), model.logvar(g)
    z = d["eps"] * torch.exp(0.5 * logvar) + mean             # one sample per belief

    E, D = T + 1, T
    dec_z = z.unsqueeze(1).expand(E, D, B, z.shape[-1])       # (elbo term, decode, traj, dim)

    def expand(x):
        return x.unsqueeze(0).expand(E, *x.shape)

    prev_obs, next_obs, actions, rewards = (expand(d[k]) for k in
                                            ("prev_obs", "next_obs", "actions", "rewards"))
    pair_valid = pair_ok.unsqueeze(-1)

    def mlp(layers, last, x):
        for layer in layers:
            x = relu(layer(x), pair_valid)
        return last(x)

    def reduce_reconstruction(loss):  # (E, D, B) -> scalar
        if not masked:
            loss = loss.mean(0) if c["vae_avg_elbo_terms"] else loss.sum(0)
            loss = loss.mean(0) if c["vae_avg_reconstruction_terms"] else loss.sum(0)
            return loss.mean()
        per_traj = (loss * pair_ok).sum((0, 1))
        if c["vae_avg_elbo_terms"]:
            per_traj = per_traj / n_terms
        if c["vae_avg_reconstruction_terms"]:
            per_traj = per_traj / n_decodes
        return per_traj.mean()

    def reduce_terms(loss):  # (E, B) -> scalar, summed over trajectories
        if not masked:
            loss = loss.mean(0) if c["vae_avg_elbo_terms"] else loss.sum(0)
            return loss.sum(0)
        per_traj = (loss * term_ok).sum(0)
        if c["vae_avg_elbo_terms"]:
            per_traj = per_traj / n_terms
        return per_traj.sum()

    zero = torch.zeros((), dtype=z.dtype)
    rew_loss = state_loss = task_loss = zero
    if c["decode_reward"]:
        # one state feature extractor for both states: [m; e(s'); e(a); e(s)]
        x = torch.cat((dec_z, relu(model.rew_state(next_obs), pair_valid),
                       relu(model.rew_action(act(actions)), pair_valid),
                       relu(model.rew_state(prev_obs), pair_valid)), dim=-1)
        pred = mlp(model.rew_layers, model.rew_out, x)
        max_rew = torch.clamp(d["rewards"].abs().max(), min=1.0)
        target = rewards / max_rew if c["normalise_rew_targets"] else rewards
        rew_loss = reduce_reconstruction((pred - target).pow(2).mean(dim=-1))
    if c["decode_state"]:
        x = torch.cat((dec_z, relu(model.st_state(prev_obs), pair_valid),
                       relu(model.st_action(act(actions)), pair_valid)), dim=-1)
        pred = mlp(model.st_layers, model.st_out, x)
        state_loss = reduce_reconstruction((pred - next_obs).pow(2).mean(dim=-1))
    if c["decode_task"]:
        x = z
        for layer in model.task_layers:
            x = relu(layer(x), term_ok.unsqueeze(-1))
        pred = model.task_out(x)                              # (E, B, out)
        if c["task_pred_type"] == "task_id":
            ids = torch.tensor(d["task_ids"]).expand(E, B).reshape(-1)
            loss = F.cross_entropy(pred.reshape(-1, pred.shape[-1]), ids,
                                   reduction="none").view(E, B)
        else:
            loss = (pred - d["tasks"].unsqueeze(0)).pow(2).mean(dim=-1)
        task_loss = reduce_terms(loss)
    kl_loss = reduce_terms(kl_to_previous(mean, logvar))
    total = (c["rew_loss_coeff"] * rew_loss + c["state_loss_coeff"] * state_loss
             + c["task_loss_coeff"] * task_loss + c["kl_weight"] * kl_loss)
    return {"reward": rew_loss, "state": state_loss, "task": task_loss, "kl": kl_loss,
            "total": total}


def evaluate(model, d, masked):
    """Loss terms and d total / d parameter (hyperx names), and the closest ReLU kink."""
    model.zero_grad()
    relu = Relu()
    losses = elbo(model, d, masked, relu)
    losses["total"].backward()
    grads = {name: p.grad.detach().clone() if p.grad is not None else torch.zeros_like(p)
             for name, p in model.names()}
    return {k: v.detach() for k, v in losses.items()}, grads, relu.closest


# ---- the cases -----------------------------------------------------------------------------

BASE = {
    "state_dim": 3, "action_dim": 2, "task_dim": 0, "num_tasks": 0,
    "action_embedding_size": 4, "state_embedding_size": 5, "reward_embedding_size": 3,
    "encoder_layers_before_gru": [6], "encoder_gru_hidden_size": 8,
    "encoder_layers_after_gru": [5], "latent_dim": 4, "squash_actions": False,
    "decode_reward": True, "decode_state": True, "decode_task": False,
    "reward_decoder_layers": [7, 5], "state_decoder_layers": [6], "task_decoder_layers": [4],
    "input_prev_state": True, "input_action": True, "task_pred_type": "task_id",
    "rew_loss_coeff": 1.0, "state_loss_coeff": 0.5, "task_loss_coeff": 0.25, "kl_weight": 0.125,
    "normalise_rew_targets": False, "vae_avg_elbo_terms": False,
    "vae_avg_reconstruction_terms": False,
    "kl_over_trajectories": "sum", "task_loss_over_trajectories": "sum",
}

CASES = [
    ("equal_lengths_sums", [5, 5, 5], 1.0,
     {"decode_task": True, "num_tasks": 3, "task_pred_type": "task_id"}),
    ("treasure_mountain_avgs", [5, 5, 5], 3.0,
     {"vae_avg_elbo_terms": True, "vae_avg_reconstruction_terms": False,
      "normalise_rew_targets": True, "squash_actions": True, "encoder_layers_after_gru": [],
      "rew_loss_coeff": 1.0, "state_loss_coeff": 1.0, "kl_weight": 0.5}),
    ("unequal_lengths_masked", [5, 3, 1], 3.0,
     {"decode_task": True, "task_dim": 2, "task_pred_type": "task_description",
      "vae_avg_elbo_terms": True, "vae_avg_reconstruction_terms": True,
      "normalise_rew_targets": True}),
]
T = 5


def make_data(c, lengths, reward_scale, dtype=torch.float32):
    B = len(lengths)
    S, A = c["state_dim"], c["action_dim"]
    d = {
        "prev_obs": torch.empty(T, B, S).uniform_(-1, 1),
        "next_obs": torch.empty(T, B, S).uniform_(-1, 1),
        "actions": torch.randn(T, B, A) * (1.5 if c["squash_actions"] else 1.0),
        "rewards": torch.empty(T, B, 1).uniform_(-reward_scale, reward_scale),
        "eps": torch.randn(T + 1, B, c["latent_dim"]),
    }
    if reward_scale > 1:  # targets are normalised by a reward above 1 in magnitude
        d["rewards"][0, 0, 0] = reward_scale
    for b, L in enumerate(lengths):  # zero padding, as hyperx's buffer
        for k in ("prev_obs", "next_obs", "actions", "rewards"):
            d[k][L:, b] = 0.0
    if c["decode_task"] and c["task_pred_type"] == "task_id":
        d["task_ids"] = [(2 * b) % c["num_tasks"] for b in range(B)]
    if c["decode_task"] and c["task_pred_type"] == "task_description":
        d["tasks"] = torch.empty(B, c["task_dim"]).uniform_(-1, 1)
    d = {k: v.to(dtype) if isinstance(v, torch.Tensor) else v for k, v in d.items()}
    d["lengths"] = list(lengths)
    return d


def make_case(name, lengths, reward_scale, overrides, seed):
    c = {**BASE, **overrides}
    torch.manual_seed(seed)
    model = Model(c)
    d = make_data(c, lengths, reward_scale)
    equal = len(set(lengths)) == 1 and lengths[0] == T

    losses, grads, closest = evaluate(model, d, masked=True)
    if closest < RELU_MARGIN:
        return None  # too close to a kink: the caller tries the next seed

    # float64: the float32 results must be far more accurate than the test's tolerance
    model64 = copy.deepcopy(model).double()
    d64 = {k: v.double() if isinstance(v, torch.Tensor) else v for k, v in d.items()}
    losses64, grads64, _ = evaluate(model64, d64, masked=True)
    worst = max([scaled_error(losses[k], losses64[k]) for k in losses]
                + [scaled_error(grads[k], grads64[k]) for k in grads])
    assert worst <= FLOAT64_AGREEMENT, f"{name}: float32 torch is {worst:.2e} from float64"

    if equal:  # the masked ELBO is the reference's compute_loss when nothing is padded
        ref64, ref_grads64, _ = evaluate(model64, d64, masked=False)
        gap = max([scaled_error(ref64[k], losses64[k]) for k in losses]
                  + [scaled_error(ref_grads64[k], grads64[k]) for k in grads])
        assert gap <= 1e-12, f"{name}: masked and unmasked ELBO differ by {gap:.2e}"
    else:  # padding must not matter: garbage in the padded steps changes nothing
        junk = {k: (v.clone() if isinstance(v, torch.Tensor) else v) for k, v in d64.items()}
        for b, L in enumerate(lengths):
            junk["prev_obs"][L:, b] = 0.7
            junk["next_obs"][L:, b] = -0.4
            junk["actions"][L:, b] = 0.9
            junk["rewards"][L:, b] = 0.5  # below max |r|: the normalisation is unchanged
        junk64, junk_grads64, _ = evaluate(model64, junk, masked=True)
        gap = max([scaled_error(junk64[k], losses64[k]) for k in losses]
                  + [scaled_error(junk_grads64[k], grads64[k]) for k in grads])
        assert gap <= 1e-12, f"{name}: padded steps change the masked ELBO by {gap:.2e}"

    params = {n: p.detach() for n, p in model.names()}
    case = {"name": name, "seed": seed, "steps": T, "batch": len(lengths), "lengths": lengths,
            "config": c}
    case.update({k: d[k] for k in ("prev_obs", "next_obs", "actions", "rewards", "eps")})
    for k in ("task_ids", "tasks"):
        if k in d:
            case[k] = d[k]
    case.update({"params": params, "losses": {k: v.item() for k, v in losses.items()},
                 "grads": grads})
    print(f"{name}: seed {seed}, total {losses['total'].item():.6f}, closest ReLU kink "
          f"{closest:.1e}, float32 vs float64 {worst:.1e}")
    return case


def main():
    deterministic_torch()
    cases = [first_seed(lambda seed: make_case(name, lengths, scale, overrides, seed), i,
                        f"{name}: no seed keeps the ReLU pre-activations off the kink")
             for i, (name, lengths, scale, overrides) in enumerate(CASES)]
    write_fixture(FILE, LAYOUT, {"cases": cases})


if __name__ == "__main__":
    main()
