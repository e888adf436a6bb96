#!/usr/bin/env bash
# Redraws the figures and tables of docs/results.md from the run files committed under
# docs/results/ (each run's config.json and metrics.csv, gzipped or not), without rerunning
# anything:
#
#   tools/redraw_results.sh            # the pictures go where docs/results.md shows them
#   OUT=/tmp/redrawn tools/redraw_results.sh   # or somewhere else, to compare
#
# The learning-curve pictures are written to $OUT/<group>/ (deflated by tools/compress_png.py)
# and every table is printed, one section per group, in the Markdown docs/results.md quotes.
# Same files, same pictures: run it and `git status docs/results` shows no change.
#
# Environment:
#   RESULTS  hyperx-results (default ./build/release/examples/hyperx-results; built when missing)
#   OUT      where the pictures go (default docs/results)
set -euo pipefail
# RESULTS and OUT relative to where the script is called from, as a user would expect.
[ -n "${RESULTS:-}" ] && RESULTS=$(realpath -m "$RESULTS")
[ -n "${OUT:-}" ] && OUT=$(realpath -m "$OUT")
cd "$(dirname "$0")/.."
RESULTS=${RESULTS:-./build/release/examples/hyperx-results}
OUT=${OUT:-docs/results}
if [ ! -x "$RESULTS" ]; then
  source tools/ensure-deps.sh
  cmake --preset release
  cmake --build --preset release -j "$(nproc)" --target hyperx-results
fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# gather GROUP RUN_DIR...: copies the runs' files into $work/GROUP, each metrics.csv unzipped.
gather() {
  local group=$1 run
  shift
  for run in "$@"; do
    local dst="$work/$group/$(basename "$run")"
    mkdir -p "$dst"
    cp "$run/config.json" "$dst/"
    if [ -f "$run/metrics.csv.gz" ]; then
      gunzip -c "$run/metrics.csv.gz" >"$dst/metrics.csv"
    else
      cp "$run/metrics.csv" "$dst/"
    fi
  done
}

# draw GROUP OUT_DIR PEAK...: the learning curves of the group into OUT_DIR, its tables printed.
draw() {
  local group=$1 out=$2
  shift 2
  mkdir -p "$out"
  echo "## $group -> $out"
  echo
  "$RESULTS" --runs "$work/$group" --out "$out" --peak "$@"
  echo
  # hyperx-results stores its pixels uncompressed; the committed pictures are deflated.
  python3 tools/compress_png.py "$out"/*.png >/dev/null
}

# treasure GROUP OUT_DIR WINDOW RUN...: a Treasure Mountain group drawn, its seeds counted
# (strategy_count.py) and its course over training printed (strategy_course.py --window WINDOW).
treasure() {
  local group=$1 out=$2 window=$3
  shift 3
  gather "$group" "$@"
  draw "$group" "$out" climbed_first
  python3 tools/strategy_count.py "$@"
  echo
  python3 tools/strategy_course.py --window "$window" "$@"
  echo
}

R=docs/results
# Treasure Mountain at the paper's 8e7 frames (tools/paper_protocol.sh).
treasure paper "$OUT/paper" 1e7 "$R"/paper/runs/*/
# Treasure Mountain at 1e7 frames: HyperX and VariBAD beside the baselines RL2 and Humplik et al.
treasure baselines "$OUT/baselines" 1e7 "$R"/runs/treasure_mountain_*/
# Treasure Mountain, one knob at a time from the authors' configuration (tools/sensitivity.sh).
gather sensitivity "$R"/sensitivity/runs/*/
draw sensitivity "$OUT/sensitivity" climbed_first
# The GridWorld at the paper's 1e8 frames.
gather gridworld_1e8 "$R"/gridworld_1e8/runs/*/
draw gridworld_1e8 "$OUT/gridworld_1e8" reached_g2 reached_g3
python3 tools/stage_course.py "$R"/gridworld_1e8/runs/*/
echo
# The GridWorld and the point robot at a reduced budget, 3e6 frames.
gather reduced_gridworld "$R"/reduced/runs/gridworld_*/
draw reduced_gridworld "$OUT/reduced" reached_g2 reached_g3
python3 tools/stage_course.py --window 1e6 "$R"/reduced/runs/gridworld_*/
echo
gather reduced_point_robot "$R"/reduced/runs/point_robot_*/
draw reduced_point_robot "$OUT/reduced" found_ep1
# Treasure Mountain HyperX and VariBAD at 1e7 frames (seeds 1-3 are the baselines' runs above)
# and the ablations at 3e6.
treasure reduced_treasure_mountain "$OUT/reduced" 0 \
  "$R"/runs/treasure_mountain_{hyperx,varibad}_s*/ "$R"/reduced/runs/treasure_mountain_*/
# The point robot at the paper's 5e7 frames.
gather point_robot_5e7 "$R"/point_robot_5e7/runs/*/
draw point_robot_5e7 "$OUT/point_robot_5e7" found_ep1
# The MuJoCo tasks, one environment at a time (each has its own strategy columns).
gather cheetah "$R"/runs/sparse_cheetah_dir_*/
draw cheetah "$OUT/mujoco" reached_goal_side
gather ant "$R"/runs/sparse_ant_goal_*/
draw ant "$OUT/mujoco" success_ep1 success_ep6
# The authors' code beside hyperx on the strategy metric (tools/authors_code/).
echo "## authors_comparison -> $OUT/authors_comparison"
echo
mkdir -p "$OUT/authors_comparison"
python3 tools/authors_code/compare_strategy.py --authors "$R"/authors_comparison/authors/*.csv.gz \
  --ours "$R"/authors_comparison/hyperx/* --windows 6 --svg "$OUT/authors_comparison/strategy.svg"
