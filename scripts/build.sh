#!/usr/bin/env bash
# Configures and builds skillspace into build/ (Release, -march=native unless SKILLSPACE_ARCH says otherwise).
# Extra CMake arguments pass through: scripts/build.sh -DSKILLSPACE_ARCH=x86-64-v3 (one rounding on every
# AVX2 CPU; x86-64-v4 on every AVX-512 CPU: docs/DESIGN.md, "One rounding on every CPU")
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${SKILLSPACE_BUILD_DIR:-build}
jobs=${SKILLSPACE_JOBS:-$(nproc)}
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$build_dir" -j"$jobs"
echo "build: $build_dir/skillspace" >&2
