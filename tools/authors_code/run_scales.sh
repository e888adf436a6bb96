#!/usr/bin/env bash
# Records the first ITERATIONS iterations of the authors' code (scales.py) and of hyperx-train
# with the same environment, method, budget and seed, and prints the table of
# docs/results.md ("Scales against the authors' code").
# usage: HX_DIR=<checkout of lmzintgraf/hyperx> tools/authors_code/run_scales.sh \
#          [ITERATIONS=145] [SEED=1] [FRAMES=8e7] [OUT=/tmp/hyperx_scales] [SET=key=value]
# SET is passed to hyperx-train's --set, e.g. SET=rew_loss_coeff=0.01 (the authors' value for
# this experiment; our preset follows the seed's 1.0). Needs Debian's python3-torch
# (/usr/bin/python3). Treasure Mountain, HyperX.
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${HX_DIR:?set HX_DIR to a checkout of github.com/lmzintgraf/hyperx}"
ITERATIONS=${ITERATIONS:-145}
SEED=${SEED:-1}
FRAMES=${FRAMES:-8e7}
OUT=${OUT:-/tmp/hyperx_scales}
TRAIN=${TRAIN:-./build/release/examples/hyperx-train}
SET=${SET:-}
set_args=()
if [ -n "$SET" ]; then set_args=(--set "$SET"); fi
mkdir -p "$OUT"
here=tools/authors_code
export HX_DIR OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
lines() { if [ -f "$1" ]; then wc -l < "$1"; else echo 0; fi; }
# A finished recording of the authors' code is reused (it takes minutes; ours takes seconds).
if [ "$(lines "$OUT/authors_s$SEED.jsonl")" -lt "$ITERATIONS" ]; then
  PYTHONPATH="$PWD/$here:$PWD/$here/stubs" STATS_OUT="$OUT/authors_s$SEED.jsonl" STOP_AFTER=$ITERATIONS \
    /usr/bin/python3 "$here/scales.py" --env-type treasure_hunt_hyperx --seed "$SEED" \
    --num_frames "$(python3 -c "print(int(float('$FRAMES')))")" --log_interval 1 \
    --save_interval 1000000000 --eval_interval 1000000000 --vis_interval 1000000000 \
    --results_log_dir "$OUT/authors_logs" > "$OUT/authors_s$SEED.log" 2>&1
fi
# hyperx-train: the same budget (it sets the annealing), stopped after the same iterations.
rm -rf "$OUT/ours_s$SEED"
"$TRAIN" --env treasure_mountain --method hyperx --frames "$FRAMES" --seed "$SEED" \
  --out "$OUT/ours_s$SEED" --overwrite --set "eval_interval=1000000" "${set_args[@]}" > "$OUT/ours_s$SEED.log" 2>&1 &
pid=$!
while [ "$(lines "$OUT/ours_s$SEED/iterations.jsonl")" -lt "$ITERATIONS" ]; do
  sleep 1
done
kill -TERM "$pid"; wait "$pid" || true
python3 "$here/compare_scales.py" "$OUT/authors_s$SEED.jsonl" "$OUT/ours_s$SEED/iterations.jsonl"
