#!/usr/bin/env bash
# The manipulation pipeline of section 6.2 as SLURM job arrays (one array task per run, sweep.sbatch):
#   1. manipulation-pretrain, one task per pair x seed         -> OUT/pretrain/<pair>/seed-<s>/
#   2. manipulation-transfer, one task per task x seed         -> OUT/transfer/<task>/seed-<s>/
#      (pretrain_dir = OUT/pretrain/<task>/seed-<s>), submitted with --dependency=afterok on array 1
#   3. versatility, one task per seed                          -> OUT/versatility/seed-<s>/
#      (pretrain_dir = OUT/pretrain/l-wall/seed-<s>), submitted with --dependency=afterok on array 1
# Arrays 2 and 3 are killed (--kill-on-invalid-dep=yes) when array 1 fails. Resumable as sweep_slurm.sh: a run
# whose manifest.json says "success" is left out (an array with nothing to run is not submitted; a finished
# array 1 leaves no dependency), and a task whose directory holds checkpoints continues it with
# `skillspace run --resume` (sweep.sbatch). Rerun the same command after failures or a time-out.
#   experiments/scripts/manipulation_slurm.sh OUT [SEEDS] [-- SBATCH_OPTION...]
#   e.g. manipulation_slurm.sh out/manip 0-4 -- --partition=cpu --time=04:00:00
# SEEDS defaults to 0. With --wait among the options the script submits everything, then blocks until arrays 2
# and 3 have ended and exits 1 unless every run says success. Options after `--` go to every sbatch.
# Env: SKILLSPACE_BIN (default build/skillspace); SKILLSPACE_ARRAY_LIMIT (max tasks running at once per array);
# SKILLSPACE_MANIP_PAIRS (default spring-wall,l-wall,rail-push); SKILLSPACE_MANIP_PRETRAIN, _TRANSFER,
# _VERSATILITY: the study or FILE.toml of each stage (default the study names, i.e. their default configs; the
# smoke test passes experiments/configs/*-smoke.toml). The files must agree on [env] (transfer and versatility
# refuse learners pre-trained under another one). Logs: OUT/.slurm/logs/<job>_<index>.out.
# `skillspace report OUT/transfer/<task>` aggregates a task's seeds (seed-*/).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
usage() { sed -n '2,22p' "$0" >&2; exit 2; }
args=() sbatch_args=() wait_flag=0
while [[ $# -gt 0 ]]; do
  if [[ $1 == -- ]]; then
    shift
    for o in "$@"; do if [[ $o == --wait ]]; then wait_flag=1; else sbatch_args+=("$o"); fi; done
    break
  fi
  args+=("$1"); shift
done
[[ ${#args[@]} -ge 1 && ${#args[@]} -le 2 ]] || usage
out=${args[0]} seeds=${args[1]:-0}
bin=${SKILLSPACE_BIN:-$root/build/skillspace}
[[ -x $bin ]] || { echo "manipulation_slurm: no skillspace binary at $bin (build it, or set SKILLSPACE_BIN)" >&2; exit 2; }
command -v sbatch >/dev/null || { echo "manipulation_slurm: sbatch not found (SLURM client missing)" >&2; exit 2; }
bin=$(realpath "$bin")
out=$(realpath -m "$out")
stage() {  # a study name, or a FILE.toml made absolute (the tasks may start in another directory)
  if [[ -f $1 ]]; then realpath "$1"; elif [[ $1 == *.toml ]]; then
    echo "manipulation_slurm: no config file $1" >&2; exit 2
  else echo "$1"; fi
}
pretrain=$(stage "${SKILLSPACE_MANIP_PRETRAIN:-manipulation-pretrain}")
transfer=$(stage "${SKILLSPACE_MANIP_TRANSFER:-manipulation-transfer}")
versatility=$(stage "${SKILLSPACE_MANIP_VERSATILITY:-versatility}")
IFS=, read -ra pairs <<< "${SKILLSPACE_MANIP_PAIRS:-spring-wall,l-wall,rail-push}"
for p in "${pairs[@]}"; do
  case $p in spring-wall|l-wall|rail-push) ;; *) echo "manipulation_slurm: unknown pair '$p' (spring-wall, l-wall, rail-push)" >&2; exit 2;; esac
done
expand() {  # 0-2,5 -> 0 1 2 5
  local IFS=,
  for part in $1; do
    if [[ $part =~ ^[0-9]+-[0-9]+$ ]]; then seq "${part%-*}" "${part#*-}"
    elif [[ $part =~ ^[0-9]+$ ]]; then echo "$part"
    else echo "manipulation_slurm: SEEDS '$1' is not like 0-4 or 0,3,7" >&2; exit 2; fi
  done
}
mapfile -t seed_list < <(expand "$seeds")
[[ ${#seed_list[@]} -gt 0 ]] || { echo "manipulation_slurm: no seeds in '$seeds'" >&2; exit 2; }

mkdir -p "$out/.slurm/logs"
done_run() { grep -q '"status": "success"' "$1/manifest.json" 2>/dev/null; }
# tasks FILE DIR SEED SETS: one line of sweep.sbatch's task list unless DIR is done.
n_todo=0
add_task() {
  if done_run "$2"; then return; fi
  printf '%s\t%s\t%s\n' "$2" "$3" "$4" >> "$1"
  n_todo=$((n_todo + 1))
}
limit=${SKILLSPACE_ARRAY_LIMIT:+%$SKILLSPACE_ARRAY_LIMIT}
# submit TASKS STUDY [SBATCH_OPTION...]: the array of TASKS (nothing when empty); prints the job id.
submit() {
  local tasks=$1 study=$2 n
  shift 2
  n=$(grep -c . "$tasks" || true)
  if [[ $n -eq 0 ]]; then rm -f "$tasks"; return; fi
  sbatch --parsable --array="0-$((n - 1))$limit" --output="$out/.slurm/logs/%A_%a.out" \
    "$@" "${sbatch_args[@]}" "$here/sweep.sbatch" "$tasks" "$bin" "$study" | cut -d';' -f1
}

t1=$(mktemp "$out/.slurm/pretrain.XXXXXX.tsv")
for p in "${pairs[@]}"; do
  for s in "${seed_list[@]}"; do add_task "$t1" "$out/pretrain/$p/seed-$s" "$s" "pairs=[\"$p\"]"; done
done
n1=$n_todo n_todo=0
t2=$(mktemp "$out/.slurm/transfer.XXXXXX.tsv")
for p in "${pairs[@]}"; do
  for s in "${seed_list[@]}"; do
    add_task "$t2" "$out/transfer/$p/seed-$s" "$s" "tasks=[\"$p\"];pretrain_dir=\"$out/pretrain/$p/seed-$s\""
  done
done
n2=$n_todo n_todo=0
t3=$(mktemp "$out/.slurm/versatility.XXXXXX.tsv")
has_l_wall=0
for p in "${pairs[@]}"; do if [[ $p == l-wall ]]; then has_l_wall=1; fi; done
if [[ $has_l_wall -eq 1 ]]; then
  for s in "${seed_list[@]}"; do
    add_task "$t3" "$out/versatility/seed-$s" "$s" "pretrain_dir=\"$out/pretrain/l-wall/seed-$s\""
  done
fi
n3=$n_todo
echo "manipulation_slurm: ${#pairs[@]} pair(s) x ${#seed_list[@]} seed(s): to run $n1 pre-training, $n2 transfer, $n3 versatility run(s)" >&2

j1=$(submit "$t1" "$pretrain")
dep=()
if [[ -n $j1 ]]; then dep=(--dependency="afterok:$j1" --kill-on-invalid-dep=yes); fi
j2=$(submit "$t2" "$transfer" "${dep[@]}")
j3=$(submit "$t3" "$versatility" "${dep[@]}")
for j in "$j1" "$j2" "$j3"; do if [[ -n $j ]]; then echo "Submitted batch job $j"; fi; done
[[ $wait_flag -eq 1 ]] || exit 0

# --wait: block until the last arrays have ended (a job that depends on them with afterany), then check.
last=()
for j in "$j2" "$j3"; do if [[ -n $j ]]; then last+=("$j"); fi; done
if [[ ${#last[@]} -eq 0 && -n $j1 ]]; then last=("$j1"); fi
if [[ ${#last[@]} -gt 0 ]]; then
  deps=$(IFS=:; echo "${last[*]}")
  sbatch --wait --dependency="afterany:$deps" --output="$out/.slurm/logs/wait_%j.out" "${sbatch_args[@]}" \
    --job-name=skillspace-wait --wrap=true >/dev/null
fi
failed=0
for p in "${pairs[@]}"; do
  for s in "${seed_list[@]}"; do
    for d in "$out/pretrain/$p/seed-$s" "$out/transfer/$p/seed-$s"; do
      done_run "$d" || { echo "manipulation_slurm: $d did not finish (see OUT/.slurm/logs)" >&2; failed=1; }
    done
  done
done
if [[ $has_l_wall -eq 1 ]]; then
  for s in "${seed_list[@]}"; do
    done_run "$out/versatility/seed-$s" || { echo "manipulation_slurm: $out/versatility/seed-$s did not finish" >&2; failed=1; }
  done
fi
exit "$failed"
