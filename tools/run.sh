#!/usr/bin/env bash
# The main job: installs what is missing, configures and builds in Release, then runs the
# kernel benchmarks (compiled with -march=native). Extra arguments go to the benchmark binary
# (e.g. --benchmark_filter=Gru).
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/ensure-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake --preset release
cmake --build --preset release -j "$jobs" --target hyperx_kernel_benchmarks
./build/release/benchmarks/hyperx_kernel_benchmarks "$@"
