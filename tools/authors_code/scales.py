"""The scales that decide the exploration incentive in the authors' code, per iteration:
raw and normalised bonuses, the annealing weight, raw and normalised environment rewards,
VAE losses and belief statistics. One JSON object per line in $STATS_OUT, with the names of
hyperx-train's iterations.jsonl where a quantity has one (compare_scales.py reads both).
Usage: HX_DIR=... STATS_OUT=out.jsonl [STOP_AFTER=iterations] python3 scales.py <main.py arguments>
(run_scales.sh sets the arguments)."""
import json
import os
import sys
import time

import harness
import torch
import utils.tb_logger as tb_logger
import vae as vae_module
from algorithms.online_storage import OnlineStorage
from exploration.exploration_bonus import ExplorationBonus
from exploration.rnd.rnd_bonus import RNDRewardBonus

out = open(os.environ["STATS_OUT"], "w")
row = {}
scoring = [False]  # inside the rollout's bonus computation


def mean(x):
    return float(x.float().mean()) if isinstance(x, torch.Tensor) else float(x)


# The logger's per-iteration values (with --log_interval 1): VAE losses, belief, policy.
LOGGED = {"encoder/latent_mean": "belief_mean", "encoder/latent_logvar": "belief_logvar",
          "policy_losses/dist_entropy": "ppo_entropy", "vae_losses/kl": "vae_kl",
          "vae_losses/reward_reconstr_err": "vae_reward", "vae_losses/state_reconstr_err": "vae_state"}
_add = tb_logger.TBLogger.add


def add(self, name, value, step):
    if name in LOGGED:
        row[LOGGED[name]] = mean(value)
    return _add(self, name, value, step)


tb_logger.TBLogger.add = add

_rnd_reward = RNDRewardBonus.reward


def rnd_reward(self, inputs, update_normalisation=False):
    r = _rnd_reward(self, inputs, update_normalisation)
    if scoring[0]:
        row["bonus_hyperstate_raw"] = mean(r)
    return r


RNDRewardBonus.reward = rnd_reward


def record_raw(method, coefficient):
    """The raw VAE-error bonus: the coefficient-weighted reconstruction errors it sums."""
    original = getattr(vae_module.VaribadVAE, method)

    def wrapped(self, *a, **k):
        r = original(self, *a, **k)
        if scoring[0]:
            weighted = getattr(self.args, coefficient) * mean(r)
            row["bonus_vae_error_raw"] = row.get("bonus_vae_error_raw", 0.0) + weighted
        return r

    setattr(vae_module.VaribadVAE, method, wrapped)


record_raw("compute_rew_reconstruction_loss", "rew_loss_coeff")
record_raw("compute_state_reconstruction_loss", "state_loss_coeff")

_reward = ExplorationBonus.reward


def reward(self, *a, **k):
    if not k.get("update_normalisation"):
        return _reward(self, *a, **k)
    scoring[0] = True
    k["return_individual"] = True
    total, _state, _belief, hyperstate, vae_error = _reward(self, *a, **k)
    scoring[0] = False
    row["bonus_annealed_total"] = mean(total)
    row["bonus_hyperstate"] = mean(hyperstate)
    row["bonus_vae_error"] = mean(vae_error)
    row["anneal_weight"] = float(getattr(self, "curr_weight", 1.0))
    return total


ExplorationBonus.reward = reward

_compute_returns = OnlineStorage.compute_returns


def compute_returns(self, *a, **k):
    row["train_reward"] = mean(self.rewards_raw)
    row["train_reward_normalised"] = mean(self.rewards_normalised)
    return _compute_returns(self, *a, **k)


OnlineStorage.compute_returns = compute_returns

_after_update = OnlineStorage.after_update
iteration = [0]
t0 = time.time()


def after_update(self):
    _after_update(self)
    iteration[0] += 1
    row["iteration"] = iteration[0]
    row["seconds"] = time.time() - t0
    out.write(json.dumps(row) + "\n")
    out.flush()
    row.clear()
    if iteration[0] >= int(os.environ.get("STOP_AFTER", "0") or 0) > 0:
        out.close()
        os._exit(0)  # the vectorised environments' worker processes end with this one


OnlineStorage.after_update = after_update
harness.run_main(sys.argv[1:])
