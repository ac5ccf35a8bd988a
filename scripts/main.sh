#!/usr/bin/env bash
# README command 1: install what is missing, build, and run the main job on its default settings.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
# --jobs: units at once (0 = one per core; the outputs do not depend on it). SKILLSPACE_JOBS=1 runs them in turn.
exec build/skillspace run didactic --out "${SKILLSPACE_OUT:-out/didactic}" --force --jobs "${SKILLSPACE_JOBS:-0}" "$@"
