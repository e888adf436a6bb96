"""The course of the Treasure Mountain strategy over each run's training, from its metrics.

Where tools/strategy_count.py counts the seeds whose *final* agent climbs first, this tool says
how each run got there: how often its evaluations climbed first at all, how those evaluations
scored, from when on every evaluation did, and the mean return, `found` and the number of
evaluations climbing first per window of frames. These are the figures the run paragraphs of
docs/results.md quote.

    python3 tools/strategy_course.py docs/results/paper/runs/*/ [--window 1e7] [--threshold 0.5]

(`--window 0` prints the first table only.)

Each argument is a hyperx-train run folder with a metrics.csv (or metrics.csv.gz). Prints two
Markdown tables, one row per run:

- the whole run: its evaluations; those with `climbed_first` above 0; of them, those at or
  above the threshold (at least half of the 16 tasks climb first), with the range of their
  `found` and return; the first frames from which every evaluation climbs first;
- per window of the run's budget (`num_frames` of its config.json): "return / found /
  evaluations climbing first of the window's evaluations", the return and `found` being the
  mean over the window's evaluations; the last window also holds the evaluation at the end of
  training.

Only the standard library is needed.
"""
import argparse
import json
import math
import os
import sys

from strategy_count import read_metrics


def number(row, column):
    return float(row[column])


def mean(rows, column):
    """The mean of `column` over `rows`."""
    return sum(number(r, column) for r in rows) / len(rows)


def span(values, digits, between):
    """`values` at `digits` decimals as "min{between}max", or one value if all are equal."""
    low, high = min(values), max(values)
    if low == high:
        return f"{low:.{digits}f}"
    return f"{low:.{digits}f}{between}{high:.{digits}f}"


def frames_label(frames):
    """1e7-style label of a frame count: 0, 1e7, 2.5e7, 120k."""
    if frames == 0:
        return "0"
    if frames < 1e6:
        return f"{frames / 1e3:g}k"
    exponent = len(str(int(frames))) - 1
    return f"{frames / 10**exponent:.3g}e{exponent}"


def whole_run(name, rows, threshold):
    """A row of the whole-run table."""
    climbing = [r for r in rows if number(r, "climbed_first") > 0]
    most = [r for r in rows if number(r, "climbed_first") >= threshold]
    found = return_ = "-"
    if most:
        found = span([number(r, "found") for r in most], 2, "-")
        return_ = span([number(r, "return_ep1") for r in most], 0, " to ")
    # The first evaluation after which none fails to climb first.
    since = "-"
    for i in range(len(rows) - 1, -1, -1):
        if number(rows[i], "climbed_first") <= 0:
            break
        since = frames_label(number(rows[i], "frames"))
    return f"| {name} | {len(rows)} | {len(climbing)} | {len(most)} | {found} | {return_} | {since} |"


def budget(folder, rows):
    """The run's num_frames from its config.json, else the frames of its last evaluation."""
    path = os.path.join(folder, "config.json")
    if os.path.exists(path):
        with open(path) as f:
            return float(json.load(f)["config"]["num_frames"])
    return number(rows[-1], "frames")


WINDOW_HELP = ("frames per window of the second table (default 1e7; 0: the first table only, "
               "for runs shorter than a window)")


def window_frames(text):
    """The --window option: frames per window, 0 or positive."""
    frames = float(text)
    if not frames >= 0:
        raise argparse.ArgumentTypeError(f"must be 0 or positive, got {text}")
    return frames


def read_runs(folders, program, *needed):
    """(name, evaluations, budget) of each run folder, sorted by name; `needed` as read_metrics'."""
    runs = []
    for folder in folders:
        rows = read_metrics(folder, program, *needed)
        runs.append((os.path.basename(os.path.normpath(folder)), rows, budget(folder, rows)))
    return sorted(runs)


def windows_of(rows, window, frames):
    """The evaluations of each window [k window, (k+1) window) of a budget of `frames`; the last
    window also takes the evaluation at the end, which falls a few frames past the budget."""
    count = max(1, math.ceil(frames / window - 1e-9))
    windows = [[] for _ in range(count)]
    for r in rows:
        windows[min(int(number(r, "frames") // window), count - 1)].append(r)
    return windows


def window_cells(rows, window, frames, cell):
    """A row of a per-window table: cell(the window's evaluations) per window, '-' if none."""
    return [cell(inside) if inside else "-" for inside in windows_of(rows, window, frames)]


def strategy_cell(inside):
    """Mean return, mean found and the evaluations climbing first of a window's evaluations."""
    climbing = sum(1 for r in inside if number(r, "climbed_first") > 0)
    return (f"{mean(inside, 'return_ep1'):.0f} / {mean(inside, 'found'):.2f} / "
            f"{climbing} of {len(inside)}")


def print_window_table(runs, window, cell, legend):
    """Prints the per-window table of `runs` (as read_runs gives them), one cell(evaluations)
    per window of each run's budget, and its legend; nothing when `window` is 0."""
    if window == 0:
        return
    cells = {name: window_cells(rows, window, frames, cell) for name, rows, frames in runs}
    width = max(len(row) for row in cells.values())
    heads = [f"{frames_label(i * window)}-{frames_label((i + 1) * window)}" for i in range(width)]
    print("| run | " + " | ".join(heads) + " |")
    print("|---|" + "---|" * width)
    for name, row in cells.items():
        print(f"| {name} | " + " | ".join(row + [""] * (width - len(row))) + " |")
    print()
    print(legend)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", help="hyperx-train run folders")
    parser.add_argument("--window", type=window_frames, default=1e7, help=WINDOW_HELP)
    parser.add_argument("--threshold", type=float, default=0.5,
                        help="climbed_first at or above which an evaluation counts as mostly "
                             "climbing first (default 0.5)")
    args = parser.parse_args()
    if not 0.0 < args.threshold <= 1.0:
        sys.exit(f"strategy_course.py: --threshold must be in (0, 1], got {args.threshold}")

    runs = read_runs(args.runs, "strategy_course.py")
    t = f"{args.threshold:g}"
    print(f"| run | evaluations | climbing first (> 0) | of them >= {t} | their found | "
          "their return | every evaluation climbs first from (frames) |")
    print("|---|--:|--:|--:|---|---|---|")
    for name, rows, _ in runs:
        print(whole_run(name, rows, args.threshold))
    print()
    print_window_table(runs, args.window, strategy_cell,
                       "Per window: mean return_ep1 / mean found / evaluations with climbed_first "
                       "above 0, of the window's evaluations (16 tasks each).")


if __name__ == "__main__":
    main()
