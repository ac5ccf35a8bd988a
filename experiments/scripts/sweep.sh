#!/usr/bin/env bash
# A hyperparameter sweep: every combination of the given --set values × seeds, each an independent,
# resumable `skillspace run` (see run_seeds.sh), in parallel up to the core count, into
# OUT/<key=value,...>/seed-<s>/.
# `skillspace report OUT` then aggregates each combination over its seeds and writes OUT/sweep.md.
#   experiments/scripts/sweep.sh STUDY OUT SEEDS "learner.learning_rate=1e-4,3e-4" "learner.replay_ratio=1,4"
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
[[ $# -ge 4 ]] || { sed -n '2,6p' "$0" >&2; exit 2; }
study=$1 out=$2 seeds=$3
shift 3
# shellcheck source=combinations.sh
source "$here/combinations.sh"
combinations "$@"
for c in "${combos[@]}"; do
  name=${c//;/,}
  args=()
  IFS=';' read -ra sets <<< "$c"
  for s in "${sets[@]}"; do args+=(--set "$s"); done
  echo "sweep: $name" >&2
  "$here/run_seeds.sh" "$study" "$out/$name" "$seeds" "${args[@]}"
done
