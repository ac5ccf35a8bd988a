#!/usr/bin/env bash
# Do two skillspace binaries write the same bytes? Runs every learning study (and the suite) at a tiny
# budget with each binary and compares every CSV and summary.md of the run directories (training.csv
# without its wall_time_s column). For a refactoring that must not change results: build the parent
# commit and the change, then
#   experiments/scripts/same_output.sh OLD/skillspace NEW/skillspace [WORK_DIR]
# Exit 0 when every file is identical, 1 (with the differing files listed) otherwise, 2 on bad arguments.
set -euo pipefail
if [[ $# -lt 2 || ! -x $1 || ! -x $2 ]]; then
  echo "usage: $0 OLD_SKILLSPACE NEW_SKILLSPACE [WORK_DIR]  (both must be executables)" >&2
  exit 2
fi
old=$1 new=$2 work=${3:-$(mktemp -d)}
mkdir -p "$work"
tiny_learner=(--set learner.trainer.warmup_steps=100 --set learner.trainer.metrics_period=20)
runs=(
  "multigoal --seeds 0-1 --set env_steps=400 --set eval_period=200 --set eval_rollouts=3 ${tiny_learner[*]}"
  "duplicate-tasks --seeds 0 --set env_steps=400 --set eval_period=200 --set eval_rollouts=2 ${tiny_learner[*]}"
  "two-goal --seeds 0-1 --set env_steps=400 --set eval_period=200 --set eval_rollouts=2 ${tiny_learner[*]}"
  "pointmass-transfer --seeds 0 --set pretrain_steps=400 --set checkpoint_period=200 --set transfer.env_steps=400 --set transfer.eval_episodes=1 --set transfer.eval_period=200 --set transfer.nlopt_search.budget_episodes=10 --set transfer.nlopt_search.fresh_episodes=2 --set pretrain.trainer.warmup_steps=100 --set transfer.learner.trainer.warmup_steps=50"
  "pointmass-random --seeds 0"
)
status=0
for i in "${!runs[@]}"; do
  for side in old new; do
    bin=${!side}
    # shellcheck disable=SC2086
    "$bin" run ${runs[$i]} --quiet --jobs 2 --out "$work/$side-$i" >/dev/null
  done
  while IFS= read -r -d '' f; do
    rel=${f#"$work/old-$i/"}
    other="$work/new-$i/$rel"
    if [[ ! -f $other ]]; then echo "missing in new: run $i $rel"; status=1; continue; fi
    if [[ $(basename "$f") == training.csv ]]; then
      col=$(head -1 "$f" | tr ',' '\n' | grep -n '^wall_time_s$' | cut -d: -f1)
      if ! cmp -s <(cut -d, -f"$col" --complement "$f") <(cut -d, -f"$col" --complement "$other"); then
        echo "differs: run $i $rel"; status=1
      fi
    elif ! cmp -s "$f" "$other"; then
      echo "differs: run $i $rel"; status=1
    fi
  done < <(find "$work/old-$i" \( -name '*.csv' -o -name summary.md \) -print0)
done
[[ $status == 0 ]] && echo "same output: every CSV and summary.md identical (${#runs[@]} runs, in $work)"
exit $status
