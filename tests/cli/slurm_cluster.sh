#!/usr/bin/env bash
# A real single-node Slurm cluster on this machine, for the sweep's Slurm test: munged, slurmctld
# and slurmd from Debian's packages, every file (config, state, sockets, logs) under DIR, the
# daemons on ports of their own so that nothing of the machine's is touched.
#   slurm_cluster.sh start DIR   generates DIR/slurm.conf, starts the daemons, waits for the node;
#                                prints the environment to export (SLURM_CONF) on stdout
#   slurm_cluster.sh stop DIR    stops what `start` started (safe to call twice)
# Exit code 2 when the packages are not installed or this is not root (the caller skips with the
# message).
set -euo pipefail
action="${1:?usage: slurm_cluster.sh start|stop DIR}"
DIR="$(mkdir -p "${2:?usage: slurm_cluster.sh start|stop DIR}" && cd "$2" && pwd)"

stop() {
  for daemon in slurmd slurmctld munged; do
    if [[ -f "$DIR/$daemon.pid" ]]; then
      kill "$(cat "$DIR/$daemon.pid")" 2>/dev/null || true
    fi
  done
  for daemon in slurmd slurmctld munged; do
    [[ -f "$DIR/$daemon.pid" ]] || continue
    local pid; pid="$(cat "$DIR/$daemon.pid")"
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
    rm -f "$DIR/$daemon.pid"
  done
}

if [[ "$action" == stop ]]; then stop; exit 0; fi
[[ "$action" == start ]] || { echo "unknown action $action" >&2; exit 64; }

for tool in munged slurmctld slurmd sbatch scontrol sinfo; do
  command -v "$tool" >/dev/null || PATH="$PATH:/usr/sbin"
  command -v "$tool" >/dev/null || { echo "Slurm/munge not installed ($tool missing)" >&2; exit 2; }
done

[[ $(id -u) -eq 0 ]] || { echo "slurmd must run as root (this test is run as $(id -un))" >&2; exit 2; }

host="$(hostname -s)"
cpus="$(nproc)"
memory_mb="$(awk '/MemTotal/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)"
port="$(( 20000 + RANDOM % 20000 ))"
mkdir -p "$DIR/state" "$DIR/spool" "$DIR/log"
chmod 700 "$DIR"

# munge: its own key, socket and files (munged insists on private permissions).
dd if=/dev/urandom of="$DIR/munge.key" bs=1024 count=1 status=none
chmod 400 "$DIR/munge.key"
munged --force --key-file="$DIR/munge.key" --socket="$DIR/munge.socket" \
  --pid-file="$DIR/munged.pid" --log-file="$DIR/log/munged.log" --seed-file="$DIR/munge.seed"

cat > "$DIR/slurm.conf" <<CONF
ClusterName=scenic-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=$(id -un)
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$DIR/munge.socket
CredType=cred/munge
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=600
KillWait=5
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory_mb State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$DIR/slurm.conf"
slurmctld -c -f "$SLURM_CONF"   # -c: a clean state, no jobs of an earlier cluster
slurmd -f "$SLURM_CONF"
for _ in $(seq 100); do
  if sinfo -h -N -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then
    echo "export SLURM_CONF=$SLURM_CONF"
    exit 0
  fi
  sleep 0.2
done
echo "the Slurm node did not come up; logs:" >&2
tail -n 20 "$DIR/log/"*.log >&2 || true
stop
exit 1
