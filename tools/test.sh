#!/usr/bin/env bash
# Installs what is missing, configures and builds in Release, and runs the whole test suite
# through CTest. Extra arguments go to ctest (e.g. -R Gru, -L install).
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/ensure-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake --preset release
cmake --build --preset release -j "$jobs"
ctest --preset release -j "$jobs" "$@"
