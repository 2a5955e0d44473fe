#!/usr/bin/env bash
# A single-node SLURM on this machine (munge, slurmctld, slurmd), for the SLURM tests
# (tests/test_slurm.py) and for trying `hiqarl sweep --backend slurm` without a cluster.
#
# Installs Debian's slurm-wlm and munge with apt-get where they are missing, writes
# /etc/slurm/slurm.conf (one node with this machine's CPUs and memory, select/cons_tres,
# proctrack/linuxproc, task/none, no accounting, 120 s between a job's SIGTERM and its SIGKILL)
# and starts what is not running. Two partitions share the node: `debug`, the default, and
# `urgent`, of a higher PriorityTier, whose jobs preempt those of `debug` when they need its CPUs
# (PreemptType=preempt/partition_prio, PreemptMode=REQUEUE: a preempted job gets SIGTERM, then
# SIGKILL 120 s later, and SLURM requeues it). slurmd starts under `nice -n 5`, so every job it
# runs does too: a SLURM test then yields to the machine's other work. Safe to run again: a SLURM
# that already answers with this config is left as it is, one of an older config of this script
# is restarted with the new one, an existing slurm.conf this script did not write is never
# touched. Needs root (or password-less sudo) and apt-get; where it cannot start SLURM it says
# why in one line on stderr and exits 1.
set -uo pipefail

MARK="# written by hiqarl launchers/local_slurm.sh"
CONF=/etc/slurm/slurm.conf

say() { echo "local_slurm: $*"; }
fail() { echo "local_slurm: cannot start SLURM: $*" >&2; exit 1; }

node_state() { sinfo -h -N -o %T 2>/dev/null | head -n 1; }
ours() { [ -e "$CONF" ] && grep -qxF "$MARK" "$CONF"; }
slurmd_alive() { [ -s /run/slurmd.pid ] && [ -d "/proc/$(cat /run/slurmd.pid)" ]; }

# slurm.conf: this machine's name, CPUs (those this process may use) and memory
NODE=$(hostname -s)
CPUS=$(nproc)
MEMORY=$(awk '/^MemTotal:/ {print int($2 / 1024 * 0.95)}' /proc/meminfo)
wanted_conf() { cat <<EOF
$MARK
ClusterName=local
SlurmctldHost=$NODE(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
# a cancelled or preempted training ends its iteration and writes its checkpoint before SIGKILL
KillWait=120
# jobs of a higher PriorityTier partition preempt those of a lower one: requeued, not suspended
PreemptType=preempt/partition_prio
PreemptMode=REQUEUE
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEMORY State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP PriorityTier=1
PartitionName=urgent Nodes=ALL MaxTime=INFINITE State=UP PriorityTier=2 PreemptMode=OFF
EOF
}

# a SLURM that answers: a cluster's (left alone), or ours with this config and its slurmd
if command -v sbatch >/dev/null 2>&1 && timeout 10 scontrol ping 2>/dev/null | grep -q "is UP" \
    && { ! ours || { slurmd_alive && [ "$(cat "$CONF")" = "$(wanted_conf)" ]; }; }; then
  case "$(node_state)" in
    idle*|mixed*|allocated*|completing*) say "SLURM already answers ($(node_state))"; exit 0 ;;
  esac
fi

if [ "$(id -u)" -eq 0 ]; then
  AS_ROOT=()
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
  AS_ROOT=(sudo -n)
else
  fail "it needs root (or password-less sudo) to install and start the daemons"
fi
root() { "${AS_ROOT[@]}" "$@"; }

missing=()
for tool in munged slurmctld slurmd sbatch; do
  command -v "$tool" >/dev/null 2>&1 || [ -x "/usr/sbin/$tool" ] || missing+=("$tool")
done
if [ ${#missing[@]} -gt 0 ]; then
  command -v apt-get >/dev/null 2>&1 || fail "${missing[*]} missing and no apt-get to install them"
  say "installing slurm-wlm and munge (apt-get)"
  root apt-get update -qq >/dev/null 2>&1 || fail "apt-get update failed (no network?)"
  root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    slurm-wlm munge >/dev/null 2>&1 || fail "apt-get install slurm-wlm munge failed"
fi
export PATH="$PATH:/usr/sbin:/sbin"

# munge: the key (Debian's package makes one; a bare install may not) and the daemon
if [ ! -s /etc/munge/munge.key ]; then
  root mkdir -p /etc/munge
  root dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none \
    || fail "cannot write /etc/munge/munge.key"
  root chown munge:munge /etc/munge/munge.key && root chmod 400 /etc/munge/munge.key
fi
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  root mkdir -p /run/munge /var/log/munge /var/lib/munge
  root chown munge:munge /run/munge /var/log/munge /var/lib/munge
  root runuser -u munge -- munged || fail "munged did not start (see /var/log/munge/munged.log)"
  for _ in $(seq 20); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.5; done
  munge -n 2>/dev/null | unmunge >/dev/null 2>&1 || fail "munged does not answer"
fi

if [ -e "$CONF" ] && ! grep -qxF "$MARK" "$CONF"; then
  fail "$CONF exists and was not written by this script (a real cluster's?); it is not touched"
fi
WANTED=$(wanted_conf)
changed=0
if [ ! -e "$CONF" ] || [ "$(cat "$CONF")" != "$WANTED" ]; then
  root mkdir -p /etc/slurm
  printf '%s\n' "$WANTED" | root tee "$CONF.tmp" >/dev/null && root mv "$CONF.tmp" "$CONF" \
    || fail "cannot write $CONF"
  changed=1
fi
root mkdir -p /var/spool/slurmctld /var/spool/slurmd /var/log/slurm

running() { [ -s "$1" ] && root kill -0 "$(cat "$1")" 2>/dev/null; }
if [ "$changed" -eq 1 ]; then  # daemons of an older config of ours read the new one
  for pidfile in /run/slurmd.pid /run/slurmctld.pid; do
    if running "$pidfile"; then
      root kill "$(cat "$pidfile")"
      for _ in $(seq 20); do running "$pidfile" || break; sleep 0.5; done
    fi
  done
fi
running /run/slurmctld.pid || root slurmctld || fail "slurmctld did not start (see /var/log/slurm/slurmctld.log)"
running /run/slurmd.pid || root nice -n $((5 - $(nice))) slurmd || fail "slurmd did not start (see /var/log/slurm/slurmd.log)"

for _ in $(seq 60); do
  case "$(node_state)" in
    idle*|mixed*|allocated*|completing*) say "SLURM up: node $NODE, $CPUS CPUs, ${MEMORY} MB, partitions debug and urgent (preempts debug)"; exit 0 ;;
    down*|drain*) root scontrol update nodename="$NODE" state=resume >/dev/null 2>&1 ;;
  esac
  sleep 1
done
fail "node $NODE is $(node_state || echo unknown) after 60 s (see /var/log/slurm/slurmd.log)"
