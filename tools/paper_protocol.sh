#!/usr/bin/env bash
# Treasure Mountain at the paper's protocol (HyperX, Zintgraf et al. 2021, Fig. 3 and 4):
# 8e7 frames per run; HyperX and VariBAD 10 seeds each (the paper's count), HyperX also with the
# authors' file's rew_loss_coeff 0.01 (the seed's table: 1.0), and the three ablations (hyper-state
# bonus only, error bonus only, VariBAD + state novelty) 5 seeds each: 45 runs; then the
# baselines of Fig. 8B, RL2 and Humplik et al., 3 seeds each: 6 more. A run takes about an hour on
# one core of a 2-core machine with AVX-512, two at a time (19,500-23,000 frames/s each), and
# about 2.6-3.3 hours on one with AVX2 only. tools/strategy_count.py counts the seeds that climb
# first.
#
# The runs live in $ROOT/<env>_<method>[_<key><value>]_s<seed>/ and are resumable: a stopped
# run continues bit-exactly from its last checkpoint (the preset's save_interval, at least every
# 10 minutes, and on SIGINT/SIGTERM), a finished one is skipped, so the script is rerun, session
# after session, until all are done.
# Seed by seed, so that a partial table compares the methods on the same seeds.
# Then: hyperx-results --runs $ROOT --out docs/results/paper --peak climbed_first
set -euo pipefail
cd "$(dirname "$0")/.."
TRAIN=${TRAIN:-./build/release/examples/hyperx-train}
ROOT=${ROOT:-runs/paper}
JOBS=${JOBS:-2}
FRAMES=${FRAMES:-8e7}

runs() {
  for s in 1 2 3 4 5 6 7 8 9 10; do
    echo "treasure_mountain hyperx $FRAMES $s"
    echo "treasure_mountain varibad $FRAMES $s"
    echo "treasure_mountain hyperx $FRAMES $s rew_loss_coeff=0.01"
    if [ "$s" -le 5 ]; then
      echo "treasure_mountain hyperx_hyper_only $FRAMES $s"
      echo "treasure_mountain hyperx_error_only $FRAMES $s"
      echo "treasure_mountain varibad_state_novelty $FRAMES $s"
    fi
  done
  for s in 1 2 3; do
    echo "treasure_mountain rl2 $FRAMES $s"
    echo "treasure_mountain humplik $FRAMES $s"
  done
}

runs | TRAIN=$TRAIN ROOT=$ROOT JOBS=$JOBS tools/sweep.sh
