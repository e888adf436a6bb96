"""Which of the Multi-Stage GridWorld's tasks a trained agent solves, by G1's corner.

The paper's GridWorld (HyperX, Zintgraf et al. 2021, Sec. 5.2): G1 is one of the middle room's
four corners, G2 a corner of the room on G1's side, G3 another middle corner; each goal pays
only once the one before it was reached (1, 10 and 100 per step, -0.1 otherwise). An agent that
ends reaching G3 in about half of the tasks may search only some of the middle corners for G1.
This tool evaluates a run's final agent on fresh tasks (deterministic actions, the belief
updated online, as hyperx-eval) and prints, per corner of G1, how many tasks reach each goal
and their mean return.

    PYTHONPATH=build/release/python /usr/bin/python3 tools/gridworld_g1_corners.py RUN... \\
        [--tasks 200] [--seed 1]

Each RUN is a hyperx-train GridWorld run folder with its checkpoint (the checkpoints, about 120
MB each with the VAE's buffer, are not committed; docs/results/gridworld_1e8/g1_corners.md holds
this tool's output for the runs docs/results.md quotes). Needs the `hyperx` Python module and
numpy (docs/python.md).
"""
import argparse
from collections import defaultdict

import numpy as np

try:
    import hyperx
except ImportError as error:
    raise SystemExit(f"gridworld_g1_corners.py: cannot import the hyperx Python module ({error}); "
                     "put its folder on PYTHONPATH, e.g. PYTHONPATH=build/release/python "
                     "(docs/python.md)")

# The task vector is (g1x, g1y, g2x, g2y, g3x, g3y); a middle corner is (+-1, +-1).
SIDE = {-1.0: "left", 1.0: "right"}
STAGE_REWARD = {"G1": 1.0, "G2": 10.0, "G3": 100.0}


def corners(run, tasks, seed):
    try:
        agent = hyperx.load_run(run)
    except hyperx.Error as error:
        raise SystemExit(f"gridworld_g1_corners.py: {error}")
    if agent.config.get("env_name") != "gridworld":
        raise SystemExit(f"gridworld_g1_corners.py: {run} is not a GridWorld run "
                         f"(env_name {agent.config.get('env_name')!r})")
    report = agent.evaluate(tasks=tasks, seed=seed, record=tasks)
    by_corner = defaultdict(list)
    for record in report.records:
        task = np.asarray(record["task"], dtype=float).ravel()
        rewards = np.asarray(record["rewards"], dtype=float).ravel()
        reached = {g: bool(np.any(rewards == r)) for g, r in STAGE_REWARD.items()}
        by_corner[(task[0], task[1])].append((reached, float(rewards.sum())))
    return by_corner


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="GridWorld run folders with a checkpoint")
    parser.add_argument("--tasks", type=int, default=200, help="fresh tasks (default 200)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the tasks (default 1)")
    args = parser.parse_args()
    rows = []  # every run evaluated before anything is printed
    for run in args.runs:
        name = run.rstrip("/").split("/")[-1]
        for corner, results in sorted(corners(run, args.tasks, args.seed).items()):
            counts = [sum(r[g] for r, _ in results) for g in STAGE_REWARD]
            mean_return = np.mean([ret for _, ret in results])
            rows.append(f"| {name} | ({corner[0]:+.0f}, {corner[1]:+.0f}), {SIDE[corner[0]]} "
                        f"| {len(results)} | {counts[0]} | {counts[1]} | {counts[2]} | "
                        f"{mean_return:.1f} |")
    print(f"{args.tasks} fresh tasks (seed {args.seed}) per run, deterministic actions.\n")
    print("| run | G1's corner (x, y) | tasks | reach G1 | reach G2 | reach G3 | mean return |")
    print("|---|---|--:|--:|--:|--:|--:|")
    print("\n".join(rows))

if __name__ == "__main__":
    main()
