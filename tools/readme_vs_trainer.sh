#!/usr/bin/env bash
# The README's "Using the library" program beside hyperx-train, frames per second on the same
# run (Treasure Mountain HyperX, seed 73): the program is cut out of README.md and built from
# the installed package as tests/consumer does (header-only with hyperx::native, and with
# hyperx::agents), then each program trains FRAMES frames on one thread, ROUNDS times in turn.
# Run it on an otherwise idle machine, after `cmake --build --preset release`.
#
#   tools/readme_vs_trainer.sh [build dir (build/release)] [FRAMES (240000)] [ROUNDS (3)]
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=$(cd "${1:-$ROOT/build/release}" && pwd)
FRAMES=${2:-240000}
ROUNDS=${3:-3}
WORK=$BUILD/readme_vs_trainer
cmake -DSOURCE_DIR="$ROOT" -DBUILD_DIR="$BUILD" -DWORK_DIR="$WORK" -DCXX_COMPILER="${CXX:-c++}" \
  -DREADME_FRAMES="$FRAMES" -DREADME_HEADER_ONLY=ON -P "$ROOT/tests/consumer/check_install.cmake" >"$WORK.build.log" 2>&1 ||
  { cat "$WORK.build.log"; exit 1; }
# The training frames/s of a program's last progress line.
fps() { tr '\r' '\n' <"$1" | grep -a "frames .*/.* fps" | tail -n1 | grep -o '[0-9.]*k* fps'; }
for round in $(seq "$ROUNDS"); do
  line="round $round:"
  for program in readme readme_prebuilt; do
    [[ -x $WORK/build/$program ]] || continue
    rm -rf "$WORK/readme_run"
    "$WORK/build/$program" >"$WORK/$program.log" 2>&1
    line="$line  $program $(fps "$WORK/$program.log")"
  done
  rm -rf "$WORK/trainer_run"
  "$BUILD/examples/hyperx-train" --frames "$FRAMES" --seed 73 --out "$WORK/trainer_run" \
    >"$WORK/trainer.log" 2>&1
  echo "$line  hyperx-train $(fps "$WORK/trainer.log")"
done
