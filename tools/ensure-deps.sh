#!/usr/bin/env bash
# Installs the Debian packages hyperx needs to build, test and benchmark, if any are missing.
# Sourced by tools/run.sh and tools/test.sh; needs root (or sudo) only when it installs.
set -euo pipefail

HYPERX_DEPS=(
  g++ make cmake            # toolchain
  libeigen3-dev             # the core headers' one dependency
  libgtest-dev              # tests
  nlohmann-json3-dev        # tests: PyTorch fixtures are JSON
  libbenchmark-dev          # kernel benchmarks
  libcli11-dev              # the trainer CLI (examples/)
  libmujoco-dev             # the MuJoCo tasks (optional for the core headers)
  libopenmpi-dev openmpi-bin  # data-parallel training with mpirun (optional)
  pybind11-dev python3-dev python3-numpy  # the Python module (optional)
)

missing=()
for pkg in "${HYPERX_DEPS[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if ((${#missing[@]})); then
  echo "hyperx: installing missing Debian packages: ${missing[*]}"
  as_root=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "hyperx: need root or sudo to install ${missing[*]}" >&2; exit 1; }
    as_root=(sudo)
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${as_root[@]}" apt-get update -qq
  "${as_root[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
