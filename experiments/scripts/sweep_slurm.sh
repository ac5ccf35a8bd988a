#!/usr/bin/env bash
# The sweep of sweep.sh (every combination of the given --set values × seeds) submitted as one SLURM job
# array, one array task per seed × combination, each into OUT/<key=value,...>/seed-<s>/ as sweep.sh does.
# Resumable: runs whose manifest.json says "success" are left out of the array (and a task re-checks
# before it starts; one with checkpoints continues with `skillspace run --resume`), so submitting the same
# command again runs only what is missing or failed.
#   experiments/scripts/sweep_slurm.sh STUDY OUT SEEDS AXIS... [-- SBATCH_OPTION...]
#   e.g. sweep_slurm.sh pointmass-random out/sw 0-4 "episodes=100,200" "env.goal_radius=0.25,0.3" -- --wait
# AXIS is key=v1,v2,... (a dotted config key and comma-separated TOML values). OUT, the binary and a
# FILE.toml study must be on a file system the compute nodes share. Options after `--` go to sbatch
# (--partition, --time, --wait, ...). Env: SKILLSPACE_BIN (default build/skillspace), SKILLSPACE_ARRAY_LIMIT
# (max tasks running at once, sbatch's --array=...%N). Per submission it writes OUT/.slurm/tasks.<random>.tsv
# (array index -> run directory, seed, --set values) and task logs OUT/.slurm/logs/<job>_<index>.out.
# `skillspace report OUT/<key=value,...>/seed-<s>` regenerates a run's summary.md and figures;
# `skillspace report OUT` aggregates every combination over its seeds and writes OUT/sweep.md.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
usage() { sed -n '2,15p' "$0" >&2; exit 2; }
run_args=() sbatch_args=()
while [[ $# -gt 0 ]]; do
  if [[ $1 == -- ]]; then shift; sbatch_args=("$@"); break; fi
  run_args+=("$1"); shift
done
[[ ${#run_args[@]} -ge 4 ]] || usage
study=${run_args[0]} out=${run_args[1]} seeds=${run_args[2]}
axes=("${run_args[@]:3}")
bin=${SKILLSPACE_BIN:-$root/build/skillspace}
[[ -x $bin ]] || { echo "sweep_slurm: no skillspace binary at $bin (build it, or set SKILLSPACE_BIN)" >&2; exit 2; }
command -v sbatch >/dev/null || { echo "sweep_slurm: sbatch not found (SLURM client missing)" >&2; exit 2; }
bin=$(realpath "$bin")
[[ -f $study ]] && study=$(realpath "$study")   # a FILE.toml: the tasks may start in another directory
out=$(realpath -m "$out")

expand() {  # 0-2,5 -> 0 1 2 5
  local IFS=,
  for part in $1; do
    if [[ $part == *-* ]]; then seq "${part%-*}" "${part#*-}"; else echo "$part"; fi
  done
}
# shellcheck source=combinations.sh
source "$here/combinations.sh"
combinations "${axes[@]}"
mapfile -t seed_list < <(expand "$seeds")

mkdir -p "$out/.slurm/logs"
tasks=$(mktemp "$out/.slurm/tasks.XXXXXX.tsv")
n=0 done_count=0
for c in "${combos[@]}"; do
  for s in "${seed_list[@]}"; do
    dir="$out/${c//;/,}/seed-$s"
    if grep -q '"status": "success"' "$dir/manifest.json" 2>/dev/null; then
      done_count=$((done_count + 1)); continue
    fi
    printf '%s\t%s\t%s\n' "$dir" "$s" "$c" >> "$tasks"
    n=$((n + 1))
  done
done
echo "sweep_slurm: ${#combos[@]} combination(s) x ${#seed_list[@]} seed(s): $done_count done, $n to run" >&2
if [[ $n -eq 0 ]]; then rm -f "$tasks"; exit 0; fi
limit=${SKILLSPACE_ARRAY_LIMIT:+%$SKILLSPACE_ARRAY_LIMIT}
exec sbatch --array="0-$((n - 1))$limit" --output="$out/.slurm/logs/%A_%a.out" \
  "${sbatch_args[@]}" "$here/sweep.sbatch" "$tasks" "$bin" "$study"
