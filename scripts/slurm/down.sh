#!/usr/bin/env bash
# Stops the daemons scripts/slurm/up.sh started (slurmd, slurmctld, munged), by PID file.
D=${PIPE_SLURM_DIR:-/tmp/pipe-slurm}
SUDO=; [ "$(id -u)" = 0 ] || SUDO=sudo
pf=("$D/slurmd.pid" "$D/slurmctld.pid" /run/munge/munged.pid)
for f in "${pf[@]}"; do [ -s "$f" ] && $SUDO kill "$(cat "$f")" 2>/dev/null; done
for _ in $(seq 60); do
  alive=0
  for f in "${pf[@]}"; do [ -s "$f" ] && $SUDO kill -0 "$(cat "$f")" 2>/dev/null && alive=1; done
  [ $alive = 0 ] && break
  sleep 0.25
done
exit 0
