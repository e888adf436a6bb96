"""Treasure Mountain strategy of the authors' agent beside hyperx's, on one metric.

Reads strategy.py recordings of the authors' code (CSV, one per seed, gzipped or not) and
hyperx-train run folders (their metrics.csv, or metrics.csv.gz) and writes
  - a Markdown table: per window of frames, the mean over evaluations and seeds of
    climbed_first, climbed, found and the meta-episode return, for each program;
  - a Markdown table per run (in the order given): the mean of its last 3 evaluations, its
    best climbed_first and where, and how many of its evaluations climb first at all;
  - an SVG figure (--svg): climbed_first and the meta-episode return against frames, the mean
    over seeds and the min-max band of each program.
Usage: python3 compare_strategy.py --authors a_s1.csv ... --ours run_s1 ... [--windows 6]
       [--svg out.svg]
Only the Python standard library is needed."""
import argparse
import csv
import gzip
import math
import os
import statistics

METRICS = ("climbed_first", "climbed", "found", "meta_return")


def read_rows(path):
    """The rows of a CSV file (gzipped where the name ends in .gz), as numbers."""
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt", newline="") as f:
        return [{k: float(v) if v not in ("", None) else math.nan for k, v in row.items()}
                for row in csv.DictReader(f)]


def metrics_of(run):
    """A run folder's metrics.csv, or the metrics.csv.gz of docs/results/runs/."""
    plain = os.path.join(run, "metrics.csv")
    return plain if os.path.exists(plain) else plain + ".gz"


def by_frames(runs, metric):
    """frames -> values over the runs that evaluated there."""
    points = {}
    for rows in runs:
        for row in rows:
            points.setdefault(row["frames"], []).append(row[metric])
    return dict(sorted(points.items()))


def last_frames(programs):
    """The frames of the last evaluation of any run."""
    return max(row["frames"] for runs in programs.values() for rows in runs for row in rows)


def window_table(programs, windows):
    last = last_frames(programs)
    edges = [last * k / windows for k in range(windows + 1)]
    lines = ["| frames | program | seeds | evaluations | " + " | ".join(METRICS) + " |",
             "|---|---|--:|--:|" + "--:|" * len(METRICS)]
    for lo, hi in zip(edges, edges[1:]):
        for name, runs in programs.items():
            rows = [r for rows in runs for r in rows if lo < r["frames"] <= hi or
                    (lo == 0 and r["frames"] == 0)]
            if not rows:
                continue
            cells = ["%.2f" % statistics.fmean(r[m] for r in rows) if m != "meta_return"
                     else "%.0f" % statistics.fmean(r[m] for r in rows) for m in METRICS]
            lines.append("| %.2gM-%.2gM | %s | %d | %d | %s |" % (
                lo / 1e6, hi / 1e6, name, len(runs), len(rows), " | ".join(cells)))
    return "\n".join(lines)


def svg_figure(programs, path):
    colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"]
    width, height, margin = 900, 330, 60
    panels = [("climbed_first", 0.0, 1.0), ("meta_return", None, None)]
    parts = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" '
             'font-family="sans-serif" font-size="12">' % (width, height * len(panels)),
             '<rect width="100%" height="100%" fill="white"/>']
    xmax = last_frames(programs)
    for p, (metric, ylo, yhi) in enumerate(panels):
        top = p * height
        series = {name: by_frames(runs, metric) for name, runs in programs.items()}
        values = [v for s in series.values() for vs in s.values() for v in vs]
        lo = ylo if ylo is not None else min(values)
        hi = yhi if yhi is not None else max(values)
        if hi <= lo:
            hi = lo + 1

        def x_of(f):
            return margin + (width - 2 * margin) * f / xmax

        def y_of(v):
            return top + height - margin + (v - lo) / (hi - lo) * (2 * margin - height)

        parts.append('<rect x="%d" y="%d" width="%d" height="%d" fill="none" stroke="#888"/>' % (
            margin, top + margin, width - 2 * margin, height - 2 * margin))
        parts.append('<text x="%d" y="%d">%s (mean over seeds, band: min-max)</text>' % (
            margin, top + margin - 10, metric))
        for k in range(5):
            v = lo + (hi - lo) * k / 4
            parts.append('<text x="%d" y="%.1f" text-anchor="end">%.4g</text>' % (
                margin - 4, y_of(v) + 4, v))
            f = xmax * k / 4
            parts.append('<text x="%.1f" y="%d" text-anchor="middle">%.3gM</text>' % (
                x_of(f), top + height - margin + 16, f / 1e6))
        for c, (name, points) in enumerate(series.items()):
            colour = colours[c % len(colours)]
            xs = list(points)
            band = ["%.1f,%.1f" % (x_of(f), y_of(max(points[f]))) for f in xs] + \
                   ["%.1f,%.1f" % (x_of(f), y_of(min(points[f]))) for f in reversed(xs)]
            parts.append('<polygon points="%s" fill="%s" fill-opacity="0.15" stroke="none"/>' % (
                " ".join(band), colour))
            line = ["%.1f,%.1f" % (x_of(f), y_of(statistics.fmean(points[f]))) for f in xs]
            parts.append('<polyline points="%s" fill="none" stroke="%s" stroke-width="1.5"/>' % (
                " ".join(line), colour))
            parts.append('<text x="%d" y="%d" fill="%s">%s (%d seeds)</text>' % (
                width - margin - 250, top + margin + 16 + 16 * c, colour, name,
                len(programs[name])))
    parts.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(parts) + "\n")


def run_table(programs, names):
    lines = ["| program | run | evaluations | last 3: climbed_first | found | meta_return "
             "| peak climbed_first (frames) | evaluations climbing first |",
             "|---|---|--:|--:|--:|--:|--:|--:|"]
    for name, runs in programs.items():
        for label, rows in zip(names[name], runs):
            last = rows[-3:]
            mean = lambda m: statistics.fmean(r[m] for r in last)
            peak = max(rows, key=lambda r: r["climbed_first"])
            lines.append(
                f"| {name} | {label} | {len(rows)} | {mean('climbed_first'):.2f} "
                f"| {mean('found'):.2f} | {mean('meta_return'):.0f} "
                f"| {peak['climbed_first']:.2f}"
                + (f" ({peak['frames'] / 1e6:.2f}M) " if peak["climbed_first"] > 0 else " ") +
                f"| {sum(r['climbed_first'] > 0 for r in rows)} |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--authors", nargs="+", required=True, help="strategy.py CSV files")
    ap.add_argument("--ours", nargs="+", required=True, help="hyperx-train run folders")
    ap.add_argument("--windows", type=int, default=6, help="rows of frames in the table")
    ap.add_argument("--svg", help="where the figure goes")
    args = ap.parse_args()
    programs = {
        "authors' code": [read_rows(p) for p in args.authors],
        "hyperx": [read_rows(metrics_of(d)) for d in args.ours],
    }
    print(window_table(programs, args.windows))
    names = {"authors' code": [os.path.basename(p).split(".")[0] for p in args.authors],
             "hyperx": [os.path.basename(os.path.normpath(d)) for d in args.ours]}
    print()
    print(run_table(programs, names))
    if args.svg:
        svg_figure(programs, args.svg)


if __name__ == "__main__":
    main()
