#!/usr/bin/env bash
# The main job: install what is missing, build the trainer, and train HyperX on Treasure
# Mountain with a budget of about ten minutes on 2 cores. Progress is printed as it trains;
# metrics.csv, learning_curve.png, rollouts/ and a checkpoint land in
# runs/treasure_mountain_hyperx/ (see README.md). Arguments go to hyperx-train and override
# the defaults, e.g. `tools/run.sh --frames 2e6 --seed 2 --out runs/tm_s2`.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/ensure-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake --preset release
cmake --build --preset release -j "$jobs" --target hyperx-train hyperx-eval

args=("$@")
has() { local o; for o in "${args[@]}"; do [[ "$o" == "$1" || "$o" == "$1="* ]] && return 0; done; return 1; }
defaults=()
if ! has --resume; then
  has --env || defaults+=(--env treasure_mountain)
  has --method || defaults+=(--method hyperx)
  has --frames || defaults+=(--frames 1e7)
  has --out || defaults+=(--out runs/treasure_mountain_hyperx)
fi
exec ./build/release/examples/hyperx-train "${defaults[@]}" "${args[@]}"
