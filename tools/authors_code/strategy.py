"""The strategy metrics of the authors' Treasure Mountain agent at each of its own evaluations,
defined as hyperx's train/strategy.hpp defines them, so that the two programs are compared on
one metric. For every evaluation meta-episode (one per evaluation process, deterministic
actions, the authors' own evaluation code unchanged):

  climbed_first  stands on the top (position within 0.1 of the origin, where the observation
                 reveals the treasure) before first finding the treasure, or without finding it
  climbed        reaches the top at all
  found          finds the treasure (a step paying the treasure reward, 10)

One CSV row per evaluation in $STRATEGY_OUT: iteration, frames, the three shares, the mean
return per MDP episode (return_ep<k>) and the mean meta-episode return.
Usage: HX_DIR=... STRATEGY_OUT=out.csv python3 strategy.py <main.py arguments>
(PYTHONPATH=tools/authors_code:tools/authors_code/stubs, /usr/bin/python3)."""
import csv
import os
import sys

import harness
import torch
import utils.evaluation as evaluation
import utils.helpers as helpers

HINT_RADIUS = 0.1       # TreasureHunt._get_obs: the goal is shown within 0.1 of the top
TREASURE_REWARD = 10.0  # the TreasureHunt-v0 registration's treasure_reward

out_path = os.environ["STRATEGY_OUT"]
writer = None
steps = None  # while an evaluation runs: per step, (positions, raw rewards)

_env_step = helpers.env_step


def env_step(env, action, args):
    result = _env_step(env, action, args)
    if steps is not None:
        [state, _, _], (rew_raw, _), _, _ = result
        steps.append((state[:, :2].detach().clone(), rew_raw.detach().view(-1).clone()))
    return result


helpers.env_step = env_step
_evaluate = evaluation.evaluate


def evaluate(args, policy, ret_rms, iter_idx, *rest, **kw):
    global steps, writer
    steps = []
    try:
        result = _evaluate(args, policy, ret_rms, iter_idx, *rest, **kw)
    finally:
        recorded, steps = steps, None
    positions = torch.stack([p for p, _ in recorded])  # steps x processes x 2
    rewards = torch.stack([r for _, r in recorded])    # steps x processes
    on_top = positions.norm(dim=2) < HINT_RADIUS
    found = rewards >= TREASURE_REWARD
    n = positions.shape[1]
    never = len(recorded)
    first = lambda m: torch.where(m.any(0), m.float().argmax(0), torch.full((n,), never))
    top_at, treasure_at = first(on_top), first(found)
    returns = result[0]  # processes x episodes
    row = {"iteration": iter_idx + 1,
           "frames": (iter_idx + 1) * args.policy_num_steps * args.num_processes,
           "climbed_first": float(((top_at < never) & (top_at < treasure_at)).float().mean()),
           "climbed": float((top_at < never).float().mean()),
           "found": float((treasure_at < never).float().mean())}
    for k in range(returns.shape[1]):
        row[f"return_ep{k + 1}"] = float(returns[:, k].mean())
    row["meta_return"] = float(returns.sum(1).mean())
    if writer is None:
        f = open(out_path, "w", newline="")
        writer = (f, csv.DictWriter(f, fieldnames=list(row)))
        writer[1].writeheader()
    writer[1].writerow(row)
    writer[0].flush()
    return result


evaluation.evaluate = evaluate

if __name__ == "__main__":
    harness.run_main(sys.argv[1:])
