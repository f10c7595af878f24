#!/usr/bin/env bash
# A real single-node Slurm cluster on this machine (Debian's slurmctld + slurmd, munge for
# authentication), then the emitted job array of `trainer experiment all --quick` through it:
# sbatch the array, wait, --collect, and compare every table and CSV with the same quick
# experiment run directly. Exit 0 only if they are identical. Needs root (apt, daemons).
# Usage: scripts/slurm-local.sh [WORK_DIR]   (default target/slurm-local)
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
work=$(realpath -m "${1:-target/slurm-local}")
need=()
for c in slurmctld slurmd sbatch munged; do command -v "$c" >/dev/null || need+=("$c"); done
if [ ${#need[@]} -gt 0 ]; then
  echo "installing slurmctld slurmd slurm-client munge"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurmctld slurmd slurm-client munge >/dev/null
fi
cargo build --release -q -p trainer
T="$repo/target/release/trainer"

# --- the cluster --------------------------------------------------------------------------
rm -rf "$work" && mkdir -p "$work"/{state,spool,log}
host=$(hostname -s)
cpus=$(nproc)
mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 ))
cat > "$work/slurm.conf" <<CONF
ClusterName=local
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
MaxArraySize=10001
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"
if ! pgrep -x munged >/dev/null; then
  [ -s /etc/munge/munge.key ] || { mkdir -p /etc/munge; dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none; }
  mkdir -p /run/munge /var/lib/munge /var/log/munge
  chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge 2>/dev/null || true
  chmod 0400 /etc/munge/munge.key
  if id munge >/dev/null 2>&1; then su -s /bin/sh munge -c munged; else munged --force; fi
fi
stop() {
  pkill -F "$work/slurmd.pid" 2>/dev/null || true
  pkill -F "$work/slurmctld.pid" 2>/dev/null || true
}
trap stop EXIT
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 60); do
  sinfo -h -o %t 2>/dev/null | grep -Eq '^(idle|mix|alloc)' && break
  sleep 1
done
echo "cluster: $(sinfo -h -o '%P %D nodes, %c CPUs, state %t')"

# --- the experiment through the cluster, and directly --------------------------------------
# One seed everywhere (the default plan adds two at the headline points: 72 more tasks, past
# CI's time budget); the emitted commands then carry `--seeds 1` too.
"$T" experiment all --quick --seeds 1 --emit-jobs --out "$work/via-slurm" >/dev/null
start=$(date +%s)
TRAINER="$T" sbatch --wait --quiet --output="$work/log/task-%A_%a.out" \
  --export=ALL,TRAINER="$T" "$work/via-slurm/jobs-all.slurm"
echo "array of $(wc -l < "$work/via-slurm/jobs-all.txt") tasks done in $(( $(date +%s) - start )) s"
"$T" experiment all --quick --seeds 1 --collect --out "$work/via-slurm" >/dev/null
"$T" experiment all --quick --seeds 1 --quiet --out "$work/direct" >/dev/null
status=0
for f in $(cd "$work/direct" && find . -path ./jobs -prune -o \( -name '*.csv' -o -name '*.md' \) -print | sort); do
  if ! cmp -s "$work/direct/$f" "$work/via-slurm/$f"; then
    echo "differs: $f"; status=1
  fi
done
n=$(cd "$work/direct" && find . -path ./jobs -prune -o \( -name '*.csv' -o -name '*.md' \) -print | wc -l)
[ $status -eq 0 ] && echo "identical: all $n tables and CSVs of the direct run and the Slurm run"
exit $status
