#!/usr/bin/env bash
# README command 1: install what is missing, build, and run the main job on its default settings.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
exec build/skillspace run didactic --out "${SKILLSPACE_OUT:-out/didactic}" --force "$@"
