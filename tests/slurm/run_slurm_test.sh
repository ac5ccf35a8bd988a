#!/usr/bin/env bash
# Integration test of experiments/scripts/sweep_slurm.sh on a real one-node SLURM on localhost (ctest:
# slurm_sweep, label integration). Needs root and Debian's slurmctld, slurmd, slurm-client and munge
# (scripts/install-deps.sh). No systemd: it creates /etc/munge/munge.key if missing, starts munged as the
# munge user on its own socket, then slurmctld and slurmd (-N localhost) with a minimal slurm.conf in a
# temp dir (linuxproc proctrack, no cgroups, free ports picked at start, state/spool/logs in the temp dir),
# waits for the node to be idle, submits a 2 seeds x 2 values sweep of pointmass-random with
# `sbatch --wait`, checks every task's output, resubmits after marking one run failed (only that one
# runs again) and once more (nothing is submitted), and stops the daemons by PID on exit (scancel first if
# the test failed). Bounds: 30 s for the node to come up, 60 s per submission. Any failure, including
# SLURM not starting, fails the test with the daemons' logs; it never skips. A system munged or SLURM
# already running is left alone: this one uses its own munge socket, ports, state and SLURM_CONF (the cluster:
# tests/slurm/slurm_cluster.sh, shared with run_manipulation_slurm_test.sh).
#   tests/slurm/run_slurm_test.sh [SKILLSPACE_BIN]   (env SKILLSPACE_SLURM_TEST_KEEP=1 keeps the temp dir)
set -euo pipefail
test_name=slurm_sweep task_logs="sweep/.slurm/logs/*.out"
# shellcheck source=slurm_cluster.sh
source "$(dirname "$0")/slurm_cluster.sh"   # sets here, root, bin (from $1), start, tmp; the cluster is up

# --- the sweep: 2 values x 2 seeds = 4 array tasks; episodes differs per combination, so each run's
# row count shows its --set value arrived.
out=$tmp/sweep
cd "$tmp"
sweep() {
  SKILLSPACE_BIN=$bin timeout 60 bash "$root/experiments/scripts/sweep_slurm.sh" \
    pointmass-random "$out" 0-1 "episodes=2,3" -- --wait
}
sub=$(sweep 2>&1) || { echo "$sub" >&2; fail "sbatch --wait did not succeed"; }
echo "$sub" >&2
jobid=$(sed -n 's/^Submitted batch job \([0-9]*\).*/\1/p' <<< "$sub")
[[ -n $jobid ]] || fail "no job id in the sbatch output"

variants=$(grep -c . <<< "$("$bin" run pointmass-random --out "$tmp/probe" --seeds 0 --set episodes=1 --quiet >/dev/null &&
  tail -n +2 "$tmp/probe/episodes.csv")")
checked=0
for e in 2 3; do
  for s in 0 1; do
    d=$out/episodes=$e/seed-$s
    grep -q '"status": "success"' "$d/manifest.json" 2>/dev/null || fail "$d/manifest.json does not say success"
    [[ -f $d/summary.md ]] || fail "$d/summary.md missing"
    rows=$(tail -n +2 "$d/episodes.csv" | grep -c .) || fail "$d/episodes.csv empty"
    [[ $rows -eq $((variants * e)) ]] || fail "$d/episodes.csv: $rows rows, expected $variants variants x $e episodes"
    bad=$(tail -n +2 "$d/episodes.csv" | awk -F, -v s="$s" -v e="$e" '$3 != s || $4 >= e' | wc -l)
    [[ $bad -eq 0 ]] || fail "$d/episodes.csv: $bad rows with the wrong seed or episode index"
    "$bin" report "$d" >/dev/null || fail "skillspace report $d failed"
    checked=$((checked + 1))
  done
done
[[ $(ls "$out"/.slurm/logs/"${jobid}"_*.out | wc -l) -eq 4 ]] || fail "expected 4 task logs for job $jobid"

# Resumable: a run whose manifest does not say success is run again, and only that one.
redo=$out/episodes=3/seed-1
sed -i 's/"status": "success"/"status": "failed"/' "$redo/manifest.json"
again=$(sweep 2>&1) || { echo "$again" >&2; fail "resubmission failed"; }
grep -q '2 seed(s): 3 done, 1 to run' <<< "$again" || { echo "$again" >&2; fail "resubmission did not run exactly the failed run"; }
grep -q '"status": "success"' "$redo/manifest.json" || fail "$redo was not run again"
[[ $(tail -n +2 "$redo/episodes.csv" | grep -c .) -eq $((variants * 3)) ]] || fail "$redo/episodes.csv: wrong row count after the rerun"

# Resubmitting the same sweep again submits nothing: every run is done.
again=$(sweep 2>&1) || { echo "$again" >&2; fail "resubmission failed"; }
grep -q '2 seed(s): 4 done, 0 to run' <<< "$again" || { echo "$again" >&2; fail "resubmission did not skip the finished runs"; }
! grep -q 'Submitted batch job' <<< "$again" || fail "resubmission submitted a job"

echo "slurm_sweep: PASS: $checked array tasks checked (job $jobid) in $((SECONDS - start)) s" >&2
