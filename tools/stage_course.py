"""The course of the Multi-Stage GridWorld stages over each run's training, from its metrics.

The paper's GridWorld (HyperX, Zintgraf et al. 2021, Sec. 5.2) has three goals found in order:
G1 in the middle room, G2 in the side room G1's position points to, then G3 back in the middle
room. Its claim is that HyperX learns all three stages, searching systematically, and VariBAD
stops early. This tool prints, per run, when its evaluations first reach each stage and how the
share of tasks reaching each develops: the figures the GridWorld paragraphs of
docs/results.md quote.

    python3 tools/stage_course.py docs/results/gridworld_1e8/runs/*/ [--window 1e7]

Each argument is a hyperx-train GridWorld run folder with a metrics.csv (or metrics.csv.gz).
Prints two Markdown tables, one row per run:

- the whole run: per stage, the frames of the first evaluation in which some task reaches it
  and of the first in which at least half of them do, and the number of evaluations in which
  every task reaches G3;
- per window of the run's budget (`num_frames` of its config.json; the last window also holds
  the evaluation at the end of training): "G1 / G2 / G3 / return", the mean share of the tasks
  reaching each goal and the mean return_ep1 over the window's evaluations.

Only the standard library is needed.
"""
import argparse

from strategy_course import (WINDOW_HELP, frames_label, mean, number, print_window_table,
                             read_runs, window_frames)

STAGES = ("reached_g1", "reached_g2", "reached_g3")


def first_frames(rows, column, at_least):
    """Frames label of the first evaluation whose `column` reaches `at_least`, or '-'."""
    for r in rows:
        if number(r, column) >= at_least:
            return frames_label(number(r, "frames"))
    return "-"


def stage_cell(inside):
    """Mean share of the tasks reaching each goal and mean return of a window's evaluations."""
    shares = " / ".join(f"{mean(inside, c):.2f}" for c in STAGES)
    return f"{shares} / {mean(inside, 'return_ep1'):.0f}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", help="hyperx-train GridWorld run folders")
    parser.add_argument("--window", type=window_frames, default=1e7, help=WINDOW_HELP)
    args = parser.parse_args()

    runs = read_runs(args.runs, "stage_course.py", STAGES, "Multi-Stage GridWorld")

    print("| run | evaluations | G1 first (some task / half) | G2 first (some / half) | "
          "G3 first (some / half) | evaluations with G3 in every task |")
    print("|---|--:|---|---|---|--:|")
    for name, rows, _ in runs:
        firsts = [f"{first_frames(rows, c, 1e-9)} / {first_frames(rows, c, 0.5)}" for c in STAGES]
        every = sum(1 for r in rows if number(r, "reached_g3") >= 1.0)
        print(f"| {name} | {len(rows)} | " + " | ".join(firsts) + f" | {every} |")
    print()
    print_window_table(runs, args.window, stage_cell,
                       "Per window: mean share of the tasks reaching G1 / G2 / G3 / mean "
                       "return_ep1, over the window's evaluations (16 tasks each).")


if __name__ == "__main__":
    main()
