#!/usr/bin/env bash
# Start a single-node SLURM cluster on this machine (slurmctld + slurmd on localhost, munge for
# authentication), for running the workflow with `--executor slurm` where there is no real
# cluster: the test of the SLURM profile, or trying the profile before a lab's cluster.
#
# Installs Debian's slurm-wlm and munge when missing (needs root: apt-get). The node offers
# this machine's CPUs and its memory less 1 GiB; no cgroups (process tracking by /proc), no
# accounting database (job states come from squeue, as profiles/slurm/config.yaml says).
# Idempotent: a running cluster is left as it is. Stop it with scripts/slurm/stop_cluster.sh.
#
# usage: scripts/slurm/start_cluster.sh            (prints the node line of sinfo when ready)
set -euo pipefail

as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

if ! command -v slurmctld > /dev/null || ! command -v munged > /dev/null; then
  echo "start_cluster: installing Debian's slurm-wlm and munge"
  as_root apt-get update -qq
  DEBIAN_FRONTEND=noninteractive as_root apt-get install -y -qq slurm-wlm munge > /dev/null
fi

if sinfo -h -o "%T" 2> /dev/null | grep -qE "idle|mixed|allocated"; then
  echo "start_cluster: a cluster is already running: $(sinfo -h -N -o '%N %c CPUs %m MB %T')"
  exit 0
fi

node=$(hostname -s)
mem_mb=$(( $(awk '/MemTotal/ {print int($2 / 1024)}' /proc/meminfo) - 1024 ))
# the node's CPUs as slurmd sees the hardware (sockets, cores, threads); not nproc, which
# follows OMP_NUM_THREADS
hardware=$(slurmd -C | head -n 1 | sed -E 's/^NodeName=[^ ]+ //; s/ RealMemory=[0-9]+//')

# munge: one key, the daemon as its own user
as_root mkdir -p /etc/munge /var/lib/munge /var/log/munge /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  as_root dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
as_root chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge
as_root chmod 0700 /etc/munge /var/lib/munge /var/log/munge
as_root chmod 0400 /etc/munge/munge.key
as_root chmod 0755 /run/munge
if ! pgrep -x munged > /dev/null; then
  as_root runuser -u munge -- /usr/sbin/munged
fi

as_root mkdir -p /etc/slurm /var/lib/slurm/slurmctld /var/lib/slurm/slurmd /var/log/slurm /run/slurm
as_root tee /etc/slurm/slurm.conf > /dev/null <<EOF
# written by fingernail's scripts/slurm/start_cluster.sh: one node, this machine
ClusterName=fingernail
SlurmctldHost=${node}(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=/var/lib/slurm/slurmctld
SlurmdSpoolDir=/var/lib/slurm/slurmd
SlurmctldPidFile=/run/slurm/slurmctld.pid
SlurmdPidFile=/run/slurm/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
ReturnToService=2
# finished jobs stay visible to squeue for 10 minutes (the executor polls squeue, no sacct)
MinJobAge=600
SlurmdTimeout=300
NodeName=${node} NodeAddr=127.0.0.1 ${hardware} RealMemory=${mem_mb} State=UNKNOWN
PartitionName=main Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF

pgrep -x slurmctld > /dev/null || as_root /usr/sbin/slurmctld -c -i
pgrep -x slurmd > /dev/null || as_root /usr/sbin/slurmd

for _ in $(seq 1 60); do
  if sinfo -h -o "%T" 2> /dev/null | grep -qE "^idle"; then
    echo "start_cluster: ready: $(sinfo -h -N -o '%N %c CPUs %m MB %T')"
    exit 0
  fi
  sleep 1
done
echo "start_cluster: the node did not come up; see /var/log/slurm/slurmctld.log and slurmd.log" >&2
sinfo -N >&2 || true
tail -n 20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2 || true
exit 1
