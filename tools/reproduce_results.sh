#!/usr/bin/env bash
# Reruns the table of docs/results.md: HyperX and VariBAD on the three navigation
# environments, the Treasure Mountain ablations and baselines (RL2, Humplik et al.), 3 seeds
# each, JOBS runs at a time.
# Each run lives in runs/results/<env>_<method>_s<seed>/. Interrupted runs resume from their
# checkpoint (bit-exactly); finished runs are skipped, so the script can be rerun at any time.
# Then `hyperx-results --runs runs/results --out docs/results --peak climbed_first` draws the
# curves and tables.
#
# Budgets (frames per run) can be set from the environment; with the defaults, 3 seeds take about
# 1.5 hours on 2 cores (seeds 4 and 5 of the two 1e7 Treasure Mountain lines: 20 minutes
# more). The paper's budgets: TM_FRAMES=8e7 GRID_FRAMES=1e8 PR_FRAMES=5e7 (and the MuJoCo
# tasks' CHEETAH_FRAMES=3e7 ANT_FRAMES=4e8).
# Lines may carry a fifth field, a `--set key=value` for a variant with one of the authors'
# code values where the seed's table differs (docs/training.md); its directory name ends in
# `_<key><value>`. ONLY restricts the table to a comma-separated list of <env>_<method> names, e.g.
# `SEEDS="4 5 6" ONLY=treasure_mountain_hyperx,treasure_mountain_varibad` adds seeds there.
set -euo pipefail
cd "$(dirname "$0")/.."
TRAIN=${TRAIN:-./build/release/examples/hyperx-train}
ROOT=${ROOT:-runs/results}
JOBS=${JOBS:-2}
SEEDS=${SEEDS:-"1 2 3"}
ONLY=${ONLY:-}
TM_FRAMES=${TM_FRAMES:-1e7}
TM_ABLATION_FRAMES=${TM_ABLATION_FRAMES:-3e6}
GRID_FRAMES=${GRID_FRAMES:-3e6}
PR_FRAMES=${PR_FRAMES:-3e6}
# The MuJoCo tasks (a build with MuJoCo): Sparse HalfCheetahDir at the seed's 3e7 (C.5) with
# HyperX, VariBAD and the belief oracle with and without its bonus; Sparse AntGoal at a reduced
# budget (the paper: 4e8). 0 leaves a task out.
CHEETAH_FRAMES=${CHEETAH_FRAMES:-3e7}
ANT_FRAMES=${ANT_FRAMES:-0}

if [ ! -x "$TRAIN" ]; then
  source tools/ensure-deps.sh
  cmake --preset release
  cmake --build --preset release -j "$(nproc)" --target hyperx-train hyperx-results
fi

# One line per run: env method frames seed. Seed by seed, so that an interrupted script has
# covered every environment and method before it adds seeds; longest first within a seed, so
# JOBS parallel runs pack well.
runs() {
  for s in $SEEDS; do
    echo "treasure_mountain hyperx $TM_FRAMES $s"
    echo "treasure_mountain varibad $TM_FRAMES $s"
    echo "treasure_mountain hyperx_hyper_only $TM_ABLATION_FRAMES $s"
    echo "treasure_mountain hyperx_error_only $TM_ABLATION_FRAMES $s"
    echo "treasure_mountain varibad_state_novelty $TM_ABLATION_FRAMES $s"
    # The baselines (the paper: both walk the circle).
    echo "treasure_mountain rl2 $TM_FRAMES $s"
    echo "treasure_mountain humplik $TM_FRAMES $s"
    # The authors' Treasure Mountain HyperX file weights the reward loss 0.01 (the seed: 1.0).
    echo "treasure_mountain hyperx $TM_FRAMES $s rew_loss_coeff=0.01"
    echo "treasure_mountain hyperx_error_only $TM_ABLATION_FRAMES $s rew_loss_coeff=0.01"
    echo "gridworld hyperx $GRID_FRAMES $s"
    echo "gridworld varibad $GRID_FRAMES $s"
    echo "point_robot hyperx $PR_FRAMES $s"
    echo "point_robot varibad $PR_FRAMES $s"
    if [ "$CHEETAH_FRAMES" != 0 ]; then
      echo "sparse_cheetah_dir hyperx $CHEETAH_FRAMES $s"
      echo "sparse_cheetah_dir varibad $CHEETAH_FRAMES $s"
      echo "sparse_cheetah_dir belief_oracle $CHEETAH_FRAMES $s"
      echo "sparse_cheetah_dir belief_oracle_no_bonus $CHEETAH_FRAMES $s"
    fi
    if [ "$ANT_FRAMES" != 0 ]; then
      echo "sparse_ant_goal hyperx $ANT_FRAMES $s"
      echo "sparse_ant_goal varibad $ANT_FRAMES $s"
    fi
  done
}

# Keeps the lines whose <env>_<method> is in ONLY (all lines when ONLY is empty).
selected() {
  if [ -z "$ONLY" ]; then cat; return; fi
  local env method frames seed set name
  while read -r env method frames seed set; do
    name="${env}_${method}${set:+_${set//=/}}"
    # No trailing blank: xargs -L would join the next line to it.
    case ",$ONLY," in *",$name,"*) echo "$env $method $frames $seed${set:+ $set}" ;; esac
  done
}

# tools/sweep.sh runs the table: JOBS at a time, finished runs skipped, stopped ones resumed (and,
# with ARRAY_INDEX/ARRAY_SIZE or a SLURM job array, this machine's share of it).
runs | selected | TRAIN=$TRAIN ROOT=$ROOT JOBS=$JOBS tools/sweep.sh
