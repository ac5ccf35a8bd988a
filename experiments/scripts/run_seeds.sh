#!/usr/bin/env bash
# Runs a study once per seed as independent processes, in parallel up to the core count, each into
# OUT/seed-<s>/. Resumable: a seed whose manifest.json says "success" is skipped; a failed or
# interrupted one with checkpoints (units/) is continued with `skillspace run --resume`, one without (or
# whose checkpoints --resume refuses) is run again from the start (--force replaces its files).
# `skillspace report OUT` then aggregates the seeds into OUT (CSVs, config.toml, summary.md over all seeds).
#   experiments/scripts/run_seeds.sh STUDY|FILE.toml OUT [SEEDS (default 0-4)] [extra skillspace run args...]
set -euo pipefail
here=$(cd "$(dirname "$0")/../.." && pwd)
bin=${SKILLSPACE_BIN:-$here/build/skillspace}
[[ $# -ge 2 ]] || { sed -n '2,7p' "$0" >&2; exit 2; }
study=$1 out=$2 seeds=${3:-0-4}
shift $(( $# >= 3 ? 3 : 2 ))
jobs=${SKILLSPACE_JOBS:-$(nproc)}
expand() {  # 0-2,5 -> 0 1 2 5
  local IFS=,
  for part in $1; do
    if [[ $part == *-* ]]; then seq "${part%-*}" "${part#*-}"; else echo "$part"; fi
  done
}
mkdir -p "$out"
expand "$seeds" | xargs -P "$jobs" -I{} bash -c '
  dir="$0/seed-{}"
  if grep -q "\"status\": \"success\"" "$dir/manifest.json" 2>/dev/null; then echo "seed {}: done, skipped" >&2; exit 0; fi
  if [[ -d $dir/units && -f $dir/config.toml && -f $dir/manifest.json ]]; then
    "$1" run --resume "$dir" --quiet >/dev/null && { echo "seed {}: resumed, ok" >&2; exit 0; }
    rc=$?; [[ $rc -eq 2 ]] || exit $rc
    echo "seed {}: --resume refused (see above), running it again from the start" >&2
  fi
  "$1" run "$2" --out "$dir" --seeds {} --force --quiet "${@:3}" >/dev/null && echo "seed {}: ok" >&2
' "$out" "$bin" "$study" "$@"
