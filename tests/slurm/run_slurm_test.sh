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
# already running is left alone: this one uses its own munge socket, ports, state and SLURM_CONF.
#   tests/slurm/run_slurm_test.sh [SKILLSPACE_BIN]   (env SKILLSPACE_SLURM_TEST_KEEP=1 keeps the temp dir)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
bin=$(realpath "${1:-$root/build/skillspace}")
start=$SECONDS

tmp=$(mktemp -d /tmp/skillspace-slurm.XXXXXX)
chmod 755 "$tmp"
pids=()
jobid=""
logs() {
  local f
  for f in "$tmp"/munge/munged.log "$tmp"/log/slurmctld.log "$tmp"/log/slurmd.log "$tmp"/log/*.out "$tmp"/sweep/.slurm/logs/*.out; do
    [[ -f $f ]] || continue
    echo "----- $f (last 60 lines)" >&2
    tail -n 60 "$f" >&2
  done
}
fail() {
  echo "slurm_sweep: FAIL: $*" >&2
  logs
  exit 1
}
cleanup() {
  local rc=$? p
  set +e
  if [[ -n $jobid ]] && [[ $rc -ne 0 ]]; then scancel "$jobid" 2>/dev/null; sleep 1; fi
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill "${pids[i]}" 2>/dev/null; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null
  done
  if [[ ${SKILLSPACE_SLURM_TEST_KEEP:-0} == 1 ]]; then
    echo "slurm_sweep: kept $tmp" >&2
  else
    rm -rf "$tmp"
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 1' INT TERM

[[ $(id -u) -eq 0 ]] || fail "needs root (runs munged, slurmctld and slurmd)"
for c in munged mungekey slurmctld slurmd sbatch sinfo scancel setpriv timeout; do
  command -v "$c" >/dev/null || fail "$c not found: install slurmctld slurmd slurm-client munge (scripts/install-deps.sh)"
done
[[ -x $bin ]] || fail "no skillspace binary at $bin"
id munge >/dev/null 2>&1 || fail "no munge user (is the munge package installed?)"

# --- munge: the system key (created if missing), our own socket, pid, seed and log files.
if [[ ! -s /etc/munge/munge.key ]]; then
  echo "slurm_sweep: creating /etc/munge/munge.key" >&2
  install -d -o munge -g munge -m 700 /etc/munge
  mungekey --create --keyfile=/etc/munge/munge.key 2>/dev/null ||
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
  chown munge:munge /etc/munge/munge.key
  chmod 400 /etc/munge/munge.key
fi
install -d -o munge -g munge -m 700 "$tmp/munge"
sock=$tmp/munge/munge.socket
setpriv --reuid=munge --regid=munge --init-groups munged --foreground --force \
  --socket="$sock" --pid-file="$tmp/munge/munged.pid" --seed-file="$tmp/munge/munged.seed" \
  --log-file="$tmp/munge/munged.log" >"$tmp/munge/stdout.log" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [[ -S $sock ]] && break; kill -0 "${pids[0]}" 2>/dev/null || break; sleep 0.1; done
[[ -S $sock ]] || { cat "$tmp/munge/stdout.log" >&2; fail "munged did not start"; }

# --- slurm.conf: two free TCP ports, state/spool/logs in $tmp, the node's real CPU count.
free_port() {
  local p
  for _ in $(seq 100); do
    p=$((20000 + RANDOM % 40000))
    [[ $p != "${1:-}" ]] || continue
    (echo >"/dev/tcp/127.0.0.1/$p") 2>/dev/null && continue   # something listens there
    echo "$p"; return
  done
  return 1
}
ctld_port=$(free_port) || fail "no free port"
slurmd_port=$(free_port "$ctld_port") || fail "no free port"
cpus=$(nproc)
mkdir -p "$tmp/state" "$tmp/spool/slurmd-localhost" "$tmp/log"
export SLURM_CONF=$tmp/slurm.conf
cat > "$SLURM_CONF" <<CONF
ClusterName=skillspace-test
SlurmctldHost=localhost
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool/slurmd-%n
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd-%n.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SwitchType=switch/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SchedulerType=sched/builtin
SlurmctldTimeout=30
SlurmdTimeout=30
MinJobAge=300
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF

slurmctld -D -c -f "$SLURM_CONF" >"$tmp/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N localhost -f "$SLURM_CONF" >"$tmp/log/slurmd.out" 2>&1 &
pids+=($!)

state=""
for _ in $(seq 60); do
  for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null || fail "a daemon exited (pid $p)"; done
  state=$(sinfo -h -N -n localhost -o '%t' 2>/dev/null || true)
  [[ $state == idle ]] && break
  sleep 0.5
done
[[ $state == idle ]] || fail "node localhost not idle after 30 s (sinfo state: '${state:-none}')"
echo "slurm_sweep: one-node SLURM up in $((SECONDS - start)) s (ports $ctld_port, $slurmd_port; $cpus CPUs)" >&2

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
