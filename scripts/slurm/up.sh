#!/usr/bin/env bash
# A single-node Slurm cluster (munge + slurmctld + slurmd) on 127.0.0.1, without systemd, for
# the tests and for trying `pipe run --executor slurm` on one machine. Installs Debian's
# packages if missing (root or sudo); a second call while it is up only prints the export.
#   eval "$(bash scripts/slurm/up.sh)"     # → export SLURM_CONF=/tmp/pipe-slurm/slurm.conf
#   bash scripts/slurm/down.sh            # stops every daemon it started, by PID
# Settings that matter (each cost a failed run when missing): munged runs as its own user;
# no cgroup plugins (sandboxes and containers lack a usable cgroup fs); DefMemPerCPU, else
# every job takes all memory and jobs serialise; batch_sched_delay=0, else one scheduling
# pass per 3 s; kill_invalid_depend under DependencyParameters (pipe cancels dependants of
# a failed job itself, so clusters without it work too: PIPE_SLURM_KILL_INVALID_DEPEND=0
# leaves it out, as scripts/test does).
set -euo pipefail
D=${PIPE_SLURM_DIR:-/tmp/pipe-slurm}
export SLURM_CONF="$D/slurm.conf"
SUDO=; [ "$(id -u)" = 0 ] || SUDO=sudo
if [ -s "$D/slurmctld.pid" ] && $SUDO kill -0 "$(cat "$D/slurmctld.pid")" 2>/dev/null \
  && [ "$(timeout 3 sinfo -h -n localhost -o %T 2>/dev/null)" = idle ]; then
  echo "export SLURM_CONF=$SLURM_CONF"; exit 0
fi
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
  echo "slurm: installing slurmctld slurmd slurm-client munge" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
    slurmctld slurmd slurm-client munge >/dev/null
fi
$SUDO mkdir -p "$D"/{state,spool,log}
$SUDO chmod 755 "$D"
[ -s /etc/munge/munge.key ] || { $SUDO mungekey --create --keyfile=/etc/munge/munge.key
  $SUDO chown munge:munge /etc/munge/munge.key; $SUDO chmod 0400 /etc/munge/munge.key; }
$SUDO mkdir -p /run/munge /var/log/munge /var/lib/munge
$SUDO chown munge:munge /run/munge /var/log/munge /var/lib/munge
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  $SUDO runuser -u munge -- /usr/sbin/munged
  for _ in $(seq 50); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.1; done
fi
CPUS=$(nproc)
MEM=$(( $(awk '/MemTotal/{print $2}' /proc/meminfo) / 1024 - 512 ))
$SUDO tee "$SLURM_CONF" >/dev/null <<CONF
ClusterName=pipe-local
SlurmctldHost=localhost
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$D/state
SlurmdSpoolDir=$D/spool
SlurmctldPidFile=$D/slurmctld.pid
SlurmdPidFile=$D/slurmd.pid
SlurmctldLogFile=$D/log/slurmctld.log
SlurmdLogFile=$D/log/slurmd.log
SlurmctldPort=${PIPE_SLURM_PORT:-6817}
SlurmdPort=$(( ${PIPE_SLURM_PORT:-6817} + 1 ))
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
SchedulerType=sched/backfill
$( [ "${PIPE_SLURM_KILL_INVALID_DEPEND:-1}" = 1 ] && echo DependencyParameters=kill_invalid_depend )
SchedulerParameters=batch_sched_delay=0
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=1024
ReturnToService=2
MinJobAge=600
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
$SUDO env SLURM_CONF="$SLURM_CONF" slurmctld -c -f "$SLURM_CONF"
$SUDO env SLURM_CONF="$SLURM_CONF" slurmd -N localhost -f "$SLURM_CONF"
ok=0; deadline=$((SECONDS + 30))
while [ $SECONDS -lt $deadline ]; do
  [ "$(timeout 3 sinfo -h -n localhost -o %T 2>/dev/null)" = idle ] && { ok=1; break; }
  sleep 0.25
done
[ $ok = 1 ] || { echo "slurm: the node did not come up; last log lines:" >&2; tail -n 30 "$D"/log/*.log >&2; exit 1; }
echo "export SLURM_CONF=$SLURM_CONF"
