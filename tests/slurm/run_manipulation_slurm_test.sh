#!/usr/bin/env bash
# Integration test of experiments/scripts/manipulation_slurm.sh on a real one-node SLURM on localhost (ctest:
# slurm_manipulation, label integration; the cluster: tests/slurm/slurm_cluster.sh, needs root). At the smoke
# budgets (experiments/configs/*-smoke.toml), seed 0, every pair: submits the pipeline with --wait and checks
#   - every pre-training, transfer and versatility run says success, with its outputs;
#   - every transfer and versatility run started after every pre-training ended (--dependency=afterok) and
#     read its pair's pre-training directory (pretrain_dir in its config.toml);
#   - a transfer run left with a mid-run checkpoint (stopped by SKILLSPACE_STOP_AFTER_CHECKPOINTS) is the only
#     run of a resubmission, continues from its checkpoint (`--resume`, the task log says so) and writes the
#     bytes of the uninterrupted run;
#   - a further resubmission submits nothing.
# Bounds: 30 s for the node, 240 s per submission. Any failure fails the test with the logs; it never skips.
#   tests/slurm/run_manipulation_slurm_test.sh [SKILLSPACE_BIN]   (SKILLSPACE_SLURM_TEST_KEEP=1 keeps the temp dir)
set -euo pipefail
test_name=slurm_manipulation task_logs="manip/.slurm/logs/*.out"
# shellcheck source=slurm_cluster.sh
source "$(dirname "$0")/slurm_cluster.sh"   # sets here, root, bin (from $1), start, tmp; the cluster is up

out=$tmp/manip
configs=$root/experiments/configs
cd "$tmp"
pipeline() {
  SKILLSPACE_BIN=$bin SKILLSPACE_MANIP_PRETRAIN=$configs/manipulation-pretrain-smoke.toml \
    SKILLSPACE_MANIP_TRANSFER=$configs/manipulation-transfer-smoke.toml \
    SKILLSPACE_MANIP_VERSATILITY=$configs/versatility-smoke.toml \
    timeout 240 bash "$root/experiments/scripts/manipulation_slurm.sh" "$out" 0 -- --wait
}
sub=$(pipeline 2>&1) || { echo "$sub" >&2; fail "the pipeline did not succeed"; }
echo "$sub" >&2
grep -q 'to run 3 pre-training, 3 transfer, 1 versatility' <<< "$sub" || fail "expected 3 + 3 + 1 runs"
jobid=$(sed -n 's/^Submitted batch job \([0-9]*\).*/\1/p' <<< "$sub" | head -n 1)
[[ $(grep -c '^Submitted batch job' <<< "$sub") -eq 3 ]] || fail "expected three arrays submitted"

field() { sed -n "s/.*\"$2\": \"\\([^\"]*\\)\".*/\\1/p" "$1/manifest.json" | head -n 1; }
last_pretrain_end=""
for p in spring-wall l-wall rail-push; do
  d=$out/pretrain/$p/seed-0
  [[ $(field "$d" status) == success ]] || fail "$d did not succeed"
  for f in returns.csv success.csv kl.csv inference_error.csv summary.md checkpoints/$p-embedding-seed0.ckpt; do
    [[ -s $d/$f ]] || fail "$d/$f missing"
  done
  e=$(field "$d" end_time)
  if [[ $e > $last_pretrain_end ]]; then last_pretrain_end=$e; fi
done
for d in "$out"/transfer/{spring-wall,l-wall,rail-push}/seed-0 "$out/versatility/seed-0"; do
  [[ $(field "$d" status) == success ]] || fail "$d did not succeed"
  [[ -s $d/summary.md ]] || fail "$d/summary.md missing"
  s=$(field "$d" start_time)
  [[ ! $s < $last_pretrain_end ]] || fail "$d started at $s, before the last pre-training ended ($last_pretrain_end)"
done
for p in spring-wall l-wall rail-push; do
  d=$out/transfer/$p/seed-0
  grep -q "pretrain_dir = \"$out/pretrain/$p/seed-0\"" "$d/config.toml" || fail "$d did not read its pair's pre-training"
  methods=$(tail -n +2 "$d/transfer.csv" | cut -d, -f3 | sort -u | tr '\n' ' ')
  [[ $methods == "embedding flat nlopt-search no-kl task-id " ]] || fail "$d/transfer.csv methods: $methods"
  [[ ! -e $d/returns.csv ]] || fail "$d pre-trained again"
done
grep -q "pretrain_dir = \"$out/pretrain/l-wall/seed-0\"" "$out/versatility/seed-0/config.toml" || fail "versatility's pretrain_dir"

# A transfer run with a mid-run checkpoint: the resubmission runs only it, and it resumes.
redo=$out/transfer/l-wall/seed-0
cp "$redo/transfer.csv" "$tmp/transfer.straight.csv"
rc=0
SKILLSPACE_STOP_AFTER_CHECKPOINTS=3 "$bin" run "$configs/manipulation-transfer-smoke.toml" --out "$redo" --force --quiet \
  --seeds 0 --set 'tasks=["l-wall"]' --set "pretrain_dir=\"$out/pretrain/l-wall/seed-0\"" || rc=$?
[[ $rc -eq 3 ]] || fail "the stopped run exited $rc, expected 3"
[[ -d $redo/units ]] || fail "no checkpoints in $redo/units"
again=$(pipeline 2>&1) || { echo "$again" >&2; fail "resubmission failed"; }
grep -q 'to run 0 pre-training, 1 transfer, 0 versatility' <<< "$again" || { echo "$again" >&2; fail "resubmission did not run exactly the unfinished run"; }
[[ $(field "$redo" status) == success ]] || fail "$redo did not finish on resubmission"
grep -qh 'resumed, ok' "$out"/.slurm/logs/*.out || fail "the unfinished run was not resumed from its checkpoint"
cmp -s "$redo/transfer.csv" "$tmp/transfer.straight.csv" || fail "the resumed run's transfer.csv differs from the straight run's"

again=$(pipeline 2>&1) || { echo "$again" >&2; fail "resubmission failed"; }
grep -q 'to run 0 pre-training, 0 transfer, 0 versatility' <<< "$again" || { echo "$again" >&2; fail "resubmission did not skip the finished runs"; }
! grep -q 'Submitted batch job' <<< "$again" || fail "resubmission submitted a job"
echo "slurm_manipulation: PASS (job $jobid and its dependents) in $((SECONDS - start)) s" >&2
