#!/usr/bin/env bash
# The manipulation studies of section 6.2 locally, one after another, in one process each with --jobs
# (SKILLSPACE_JOBS, default 0: one unit per hardware thread):
#   OUT/pretrain     manipulation-pretrain (every pair x variant x seed, the learners in checkpoints/)
#   OUT/transfer     manipulation-transfer with pretrain_dir = OUT/pretrain
#   OUT/versatility  versatility with pretrain_dir = OUT/pretrain
# Resumable: a directory whose manifest.json says "success" is kept; one with checkpoints (units/) is continued
# with `skillspace run --resume`. Extra arguments go to every `skillspace run` (e.g. --set keys all three
# configs have, such as env.horizon). The default budget of one seed takes about an hour on the 2-core
# development machine (experiments/README.md, "The manipulation studies").
#   experiments/scripts/manipulation.sh OUT [SEEDS (default 0)] [extra skillspace run args...]
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=${SKILLSPACE_BIN:-$root/build/skillspace}
[[ $# -ge 1 ]] || { sed -n '2,11p' "$0" >&2; exit 2; }
[[ -x $bin ]] || { echo "manipulation: no skillspace binary at $bin (build it, or set SKILLSPACE_BIN)" >&2; exit 2; }
out=$(realpath -m "$1") seeds=${2:-0}
shift $(( $# >= 2 ? 2 : 1 ))
jobs=${SKILLSPACE_JOBS:-0}
# stage STUDY DIR [run args...]: runs STUDY into DIR unless done; resumes a run with checkpoints.
stage() {
  local study=$1 dir=$2
  shift 2
  if grep -q '"status": "success"' "$dir/manifest.json" 2>/dev/null; then echo "manipulation: $dir done, kept" >&2; return; fi
  if [[ -d $dir/units && -f $dir/config.toml && -f $dir/manifest.json ]]; then
    "$bin" run --resume "$dir" --jobs "$jobs" && return
    local rc=$?; [[ $rc -eq 2 ]] || exit $rc
    echo "manipulation: --resume $dir refused (see above), running it again from the start" >&2
  fi
  "$bin" run "$study" --out "$dir" --seeds "$seeds" --jobs "$jobs" --force "$@"
}
mkdir -p "$out"
stage manipulation-pretrain "$out/pretrain" "$@"
stage manipulation-transfer "$out/transfer" --set "pretrain_dir=\"$out/pretrain\"" "$@"
stage versatility "$out/versatility" --set "pretrain_dir=\"$out/pretrain\"" "$@"
echo "manipulation: done; summaries: $out/{pretrain,transfer,versatility}/summary.md" >&2
