"""Counts the Treasure Mountain seeds whose final agent climbs first, beside the paper's counts.

A run's final agent climbs first when its `climbed_first` (the share of evaluation
meta-episodes that stand on the mountain top before first finding the treasure), averaged over
its last N evaluations (default 3, as the tables of docs/results.md), is at least 0.5: at least
half of the 16 tasks of those evaluations go up first. It has learned the superior strategy
when it also finds the treasure (`found`, the same average) in at least half of them: it climbs,
then walks to the treasure the top reveals. `climbed_first` alone also counts agents that
climb and then never find the treasure.

The paper (HyperX, Zintgraf et al. 2021, Sec. 5.1 and appendix B.1) reports the superior
strategy for HyperX in 10/10 seeds and for the error bonus alone in 7/10, and the circle (the
inferior strategy) for VariBAD and RL2 in all 10 seeds and for the hyper-state bonus alone,
VariBAD + state novelty and Humplik et al.

    python3 tools/strategy_count.py docs/results/paper/runs/*/ [--last 3] [--threshold 0.5]

Each argument is a hyperx-train run folder named <env>_<method>[_<key><value>...]_s<seed> with a
metrics.csv (or metrics.csv.gz). Prints a Markdown table: one row per method and setting, the
two counts out of its seeds, each seed's values, and the paper's count of the superior
strategy. Only the standard library is needed.
"""
import argparse
import csv
import gzip
import math
import os
import re
import sys

# The paper's count of seeds that learn the superior strategy, by the run folder's name
# without its seed.
PAPER = {
    "treasure_mountain_hyperx": "10/10",
    "treasure_mountain_hyperx_rew_loss_coeff0.01": "10/10",
    "treasure_mountain_varibad": "0/10 (circle in all 10)",
    "treasure_mountain_hyperx_error_only": "7/10",
    "treasure_mountain_hyperx_error_only_rew_loss_coeff0.01": "7/10",
    "treasure_mountain_hyperx_hyper_only": "0 (circle; seeds not given)",
    "treasure_mountain_varibad_state_novelty": "0 (circle; seeds not given)",
    "treasure_mountain_rl2": "0/10 (circle in all 10)",
    "treasure_mountain_humplik": "0 (circle; seeds not given)",
}


def read_metrics(folder, program="strategy_count.py", needed=("climbed_first", "found"),
                 kind="Treasure Mountain"):
    """The rows of the run's metrics.csv (or metrics.csv.gz), which must have the columns
    `needed` (those of a `kind` run); errors name `program`."""
    for name, opener in (("metrics.csv", open), ("metrics.csv.gz", gzip.open)):
        path = os.path.join(folder, name)
        if os.path.exists(path):
            with opener(path, "rt", newline="") as f:
                reader = csv.DictReader(f)
                rows = list(reader)
                columns = reader.fieldnames or []
            if not rows:
                sys.exit(f"{program}: {path} has no evaluations yet")
            for column in needed:
                if column not in columns:
                    sys.exit(f"{program}: {path} has no column '{column}' "
                             f"(not a {kind} run?)")
            return rows
    sys.exit(f"{program}: {folder} has no metrics.csv or metrics.csv.gz")


def final_mean(rows, column, last):
    """The mean of `column` over the last `last` rows (empty and NaN cells left out)."""
    values = [float(r[column]) for r in rows[-last:] if r[column] not in ("", None)]
    values = [v for v in values if not math.isnan(v)]
    return sum(values) / len(values) if values else math.nan


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", help="hyperx-train run folders")
    parser.add_argument("--last", type=int, default=3, help="evaluations averaged (default 3)")
    parser.add_argument("--threshold", type=float, default=0.5,
                        help="final climbed_first at or above which a seed counts (default 0.5)")
    args = parser.parse_args()
    if args.last < 1:
        sys.exit(f"strategy_count.py: --last must be at least 1, got {args.last}")
    if not 0.0 < args.threshold <= 1.0:
        sys.exit(f"strategy_count.py: --threshold must be in (0, 1], got {args.threshold}")

    groups = {}
    for folder in args.runs:
        name = os.path.basename(os.path.normpath(folder))
        match = re.fullmatch(r"(.+)_s(\d+)", name)
        if not match:
            sys.exit(f"strategy_count.py: '{name}' is not named <env>_<method>..._s<seed>")
        rows = read_metrics(folder)
        groups.setdefault(match.group(1), []).append(
            (int(match.group(2)), final_mean(rows, "climbed_first", args.last),
             final_mean(rows, "found", args.last)))

    t = f"{args.threshold:g}"
    print(f"| runs | seeds | climbs first (climbed_first >= {t}) | superior strategy (and found "
          f">= {t}) | climbed_first per seed | found per seed | paper (superior strategy) |")
    print("|---|--:|--:|--:|---|---|---|")
    for group in sorted(groups):
        seeds = sorted(groups[group])
        climbs = sum(1 for _, c, _ in seeds if c >= args.threshold)
        superior = sum(1 for _, c, f in seeds if c >= args.threshold and f >= args.threshold)
        climbed = ", ".join(f"s{s}: {c:.2f}" for s, c, _ in seeds)
        found = ", ".join(f"s{s}: {f:.2f}" for s, _, f in seeds)
        print(f"| {group} | {len(seeds)} | {climbs}/{len(seeds)} | {superior}/{len(seeds)} | "
              f"{climbed} | {found} | {PAPER.get(group, '-')} |")
    print()
    print(f"Final values: the mean of each run's last {args.last} evaluations (16 tasks each).")


if __name__ == "__main__":
    main()
