"""Prints a markdown table of per-iteration scales averaged over windows of PPO updates:
the authors' code (scales.py output) beside hyperx-train's iterations.jsonl. Updates are
counted from each program's first real update (the authors' code collects one iteration
longer before it, see docs/results.md).
Usage: compare_scales.py AUTHORS.jsonl OURS.jsonl"""
import json
import math
import statistics
import sys

QUANTITIES = [
    ("environment reward, raw", "train_reward"),
    ("environment reward, normalised", "train_reward_normalised"),
    ("hyper-state bonus, raw", "bonus_hyperstate_raw"),
    ("hyper-state bonus, normalised", "bonus_hyperstate"),
    ("VAE-error bonus, raw", "bonus_vae_error_raw"),
    ("VAE-error bonus, normalised", "bonus_vae_error"),
    ("total bonus, annealed", "bonus_annealed_total"),
    ("belief mean", "belief_mean"),
    ("belief log-variance", "belief_logvar"),
    ("policy entropy", "ppo_entropy"),
    ("VAE reward loss (unweighted)", "vae_reward"),
    ("VAE state loss", "vae_state"),
    ("VAE KL", "vae_kl"),
]


def load(path, is_update):
    """Rows numbered by "update": 1 at the first real PPO update."""
    with open(path) as f:
        rows = [json.loads(line) for line in f if line.strip()]
    first = next(r["iteration"] for r in rows if is_update(r))
    for r in rows:
        r["update"] = r["iteration"] - first + 1
    return rows


def window_mean(rows, key, lo, hi):
    values = [r[key] for r in rows if lo <= r["update"] < hi and r.get(key) is not None]
    return statistics.mean(values) if values else math.nan


def main():
    authors = load(sys.argv[1], lambda r: "ppo_entropy" in r)  # logged after each update
    ours = load(sys.argv[2], lambda r: r.get("updated"))
    last = min(max(r["update"] for r in authors), max(r["update"] for r in ours)) + 1
    edges = [e for e in (1, 10, 50, 100) if e < last] + [last]
    windows = list(zip(edges[:-1], edges[1:]))
    print("| quantity (mean per step) | " +
          " | ".join(f"updates {lo}-{hi - 1}: authors / ours" for lo, hi in windows) + " |")
    print("|---|" + "---|" * len(windows))
    for label, key in QUANTITIES:
        cells = [f"{window_mean(authors, key, lo, hi):.3g} / {window_mean(ours, key, lo, hi):.3g}"
                 for lo, hi in windows]
        print(f"| {label} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
