#!/usr/bin/env bash
# Treasure Mountain HyperX: which settings of the knobs the paper calls sensitive make the agent
# climb first? One knob at a time from the authors' configuration (their
# args_treasure_hyperx.py: the preset with rew_loss_coeff 0.01), at 3e6 frames, over which the
# bonuses anneal to zero as in the paper's runs over theirs:
#
#   rpf_init_weight_scale (the RND prior's scale w_s,i)       1 and 100 (default 10)
#   weight_exploration_bonus_hyperstate (the novelty weight)  0.1 and 10 (default 1)
#   weight_exploration_bonus_vae_error (the error weight)     0.1 and 10 (default 1)
#   anneal_exploration_bonus_weights                          false (default true)
#
# SEEDS seeds each (default 1 2 3). The unchanged configuration has its 10 seeds at this budget
# in docs/results/authors_comparison/hyperx (tools/sweep.sh lines
# `treasure_mountain hyperx 3000000 <seed> rew_loss_coeff=0.01`). The runs live in
# $ROOT/treasure_mountain_hyperx_rew_loss_coeff0.01_<key><value>_s<seed>/ (tools/sweep.sh: a
# finished run is skipped, a stopped one resumed). About 2.5 minutes per run on a free core.
# Then: python3 tools/authors_code/compare_strategy.py --ours RUN... (one variant at a time)
set -euo pipefail
cd "$(dirname "$0")/.."
FRAMES=${FRAMES:-3000000}
SEEDS=${SEEDS:-1 2 3}

runs() {
  local s kv
  for s in $SEEDS; do
    for kv in rpf_init_weight_scale=1 rpf_init_weight_scale=100 \
      weight_exploration_bonus_hyperstate=0.1 weight_exploration_bonus_hyperstate=10 \
      weight_exploration_bonus_vae_error=0.1 weight_exploration_bonus_vae_error=10 \
      anneal_exploration_bonus_weights=false; do
      echo "treasure_mountain hyperx $FRAMES $s rew_loss_coeff=0.01 $kv"
    done
  done
}

# TRAIN and JOBS as tools/sweep.sh takes them (its defaults: the release build, every core).
runs | ROOT=${ROOT:-runs/sensitivity} tools/sweep.sh
