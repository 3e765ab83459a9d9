#!/usr/bin/env bash
# Stop the single-node SLURM cluster of scripts/slurm/start_cluster.sh (its jobs are cancelled).
set -uo pipefail

as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

scancel --user="$(id -un)" 2> /dev/null
for daemon in slurmd slurmctld munged; do
  as_root pkill -x "$daemon" 2> /dev/null
done
for _ in $(seq 1 20); do
  pgrep -x slurmd > /dev/null || pgrep -x slurmctld > /dev/null || pgrep -x munged > /dev/null || exit 0
  sleep 0.5
done
echo "stop_cluster: a daemon is still running" >&2
exit 1
