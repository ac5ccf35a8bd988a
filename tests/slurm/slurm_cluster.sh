# A one-node SLURM on localhost for the batch tests (tests/slurm/run_slurm_test.sh, run_manipulation_slurm_test.sh),
# sourced after `set -euo pipefail` with `test_name` naming the test in messages; it sets `here` (tests/slurm),
# `root`, `bin` (the skillspace binary: the test's $1, default build/skillspace) and `start` (SECONDS). Needs root and Debian's slurmctld, slurmd, slurm-client and munge
# (scripts/install-deps.sh). No systemd: it creates /etc/munge/munge.key if missing, starts munged as the
# munge user on its own socket, then slurmctld and slurmd (-N localhost) with a minimal slurm.conf in a temp
# dir `tmp` (linuxproc proctrack, no cgroups, free ports picked at start, state/spool/logs in the temp dir),
# and waits (30 s at most) for the node to be idle. On exit it stops the daemons by PID (scancel of `jobid`
# first if the test failed) and removes `tmp` (kept with SKILLSPACE_SLURM_TEST_KEEP=1). `fail MESSAGE` fails
# the test with the daemons' logs and the task logs under `$tmp/$task_logs` (a glob, set by the test). A system
# munged or SLURM already running is left alone: this one uses its own munge socket, ports, state and SLURM_CONF.
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
bin=$(realpath "${1:-$root/build/skillspace}")
start=$SECONDS

tmp=$(mktemp -d /tmp/skillspace-slurm.XXXXXX)
chmod 755 "$tmp"
pids=()
jobid=""
logs() {
  local f
  for f in "$tmp"/munge/munged.log "$tmp"/log/slurmctld.log "$tmp"/log/slurmd.log "$tmp"/log/*.out "$tmp"/${task_logs:-none}; do
    [[ -f $f ]] || continue
    echo "----- $f (last 60 lines)" >&2
    tail -n 60 "$f" >&2
  done
}
fail() {
  echo "$test_name: FAIL: $*" >&2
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
    echo "$test_name: kept $tmp" >&2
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
  echo "$test_name: creating /etc/munge/munge.key" >&2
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
echo "$test_name: one-node SLURM up in $((SECONDS - start)) s (ports $ctld_port, $slurmd_port; $cpus CPUs)" >&2

