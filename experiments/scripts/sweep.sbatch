#!/usr/bin/env bash
#SBATCH --job-name=skillspace-sweep
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
# One array task of a SLURM sweep: line SLURM_ARRAY_TASK_ID (from 0) of TASKS names a run directory, a
# seed and the --set values (`key=value;key=value`, tab-separated), and the task runs
#   SKILLSPACE_BIN run STUDY --out DIR --seeds SEED --force --quiet --set ...
# exactly as sweep.sh / run_seeds.sh would, skipping a directory whose manifest.json says "success" and
# continuing one with checkpoints (units/) with `skillspace run --resume DIR` (from the start if refused).
# Normally submitted by sweep_slurm.sh, which writes TASKS and picks --array and --output; by hand:
#   sbatch --array=0-<lines-1> sweep.sbatch TASKS /abs/path/skillspace STUDY
# The #SBATCH lines above are defaults; options on the sbatch command line override them.
set -euo pipefail
[[ $# -eq 3 ]] || { echo "usage: sbatch --array=0-N sweep.sbatch TASKS SKILLSPACE_BIN STUDY" >&2; exit 2; }
tasks=$1 bin=$2 study=$3
id=${SLURM_ARRAY_TASK_ID:?sweep.sbatch: not running as a SLURM array task}
line=$(sed -n "$((id + 1))p" "$tasks")
[[ -n $line ]] || { echo "sweep.sbatch: no line $((id + 1)) in $tasks" >&2; exit 2; }
IFS=$'\t' read -r dir seed combo <<< "$line"
echo "task $id on ${SLURMD_NODENAME:-$(uname -n)} at $(date -u +%FT%TZ): $dir" >&2
if grep -q '"status": "success"' "$dir/manifest.json" 2>/dev/null; then
  echo "task $id: done, skipped" >&2
  exit 0
fi
if [[ -d $dir/units && -f $dir/config.toml && -f $dir/manifest.json ]]; then
  "$bin" run --resume "$dir" --quiet && { echo "task $id: resumed, ok" >&2; exit 0; }
  rc=$?; [[ $rc -eq 2 ]] || exit $rc
  echo "task $id: --resume refused (see above), running it again from the start" >&2
fi
args=()
IFS=';' read -ra sets <<< "$combo"
for s in "${sets[@]}"; do if [[ -n $s ]]; then args+=(--set "$s"); fi; done
mkdir -p "$(dirname "$dir")"
"$bin" run "$study" --out "$dir" --seeds "$seed" --force --quiet "${args[@]}"
echo "task $id: ok" >&2
