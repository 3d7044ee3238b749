#!/usr/bin/env bash
# A one-node Slurm cluster (munged, slurmctld, slurmd from Debian's slurm-wlm) that runs
# deploy/slurm/ingest.sbatch; tests/distributed.rs runs it as
#   unshare -n -p -f --mount-proc tests/tools/slurm_cluster.sh TMP AIGD SESSIONS WORK
# In its own network namespace (loopback only) and PID namespace: the daemons reach nothing
# outside, no other Slurm on the machine is seen, and the kernel ends them when this script
# ends. Prints `sbatch N`, the exit status of `sbatch --wait` (non-zero when a task failed);
# the tasks' logs are TMP/aigd-ingest-*.log, the daemons' TMP/*.log.
set -euo pipefail
tmp=$1 aigd=$2 sessions=$3 work=$4
here=$(cd "$(dirname "$0")/../.." && pwd)
ip link set lo up
# getaddrinfo (AI_ADDRCONFIG) finds no IPv4 address while only 127.0.0.1 is configured, and
# Slurm then cannot resolve even "127.0.0.1": give loopback one more address, reaching nowhere.
ip addr add 10.254.0.1/32 dev lo
h=$(hostname)
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/munge"
cat > "$tmp/slurm.conf" <<CONF
ClusterName=aigdtest
SlurmctldHost=$h(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/sock
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
NodeName=$h NodeAddr=127.0.0.1 CPUs=2 RealMemory=1000 State=UNKNOWN
PartitionName=test Nodes=$h Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$tmp/slurm.conf
head -c 1024 /dev/urandom > "$tmp/munge/key"
chmod 400 "$tmp/munge/key"
munged --socket="$tmp/munge/sock" --key-file="$tmp/munge/key" --pid-file="$tmp/munge/pid" \
  --log-file="$tmp/munge/log" --seed-file="$tmp/munge/seed" --force
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 100); do
  sinfo -h -o %T 2>/dev/null | grep -q idle && break
  sleep 0.2
done
sinfo > "$tmp/sinfo.log" 2>&1
cd "$tmp"
status=0
AIGD=$aigd SESSIONS=$sessions WORK=$work sbatch --wait "$here/deploy/slurm/ingest.sbatch" \
  > "$tmp/sbatch.log" 2>&1 || status=$?
echo "sbatch $status"
