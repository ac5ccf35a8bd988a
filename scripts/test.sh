#!/usr/bin/env bash
# README command 2: install what is missing, build, and run the unit and integration tests.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
cd build
ctest -L 'unit|integration' -j"$(nproc)" --output-on-failure --timeout 600
