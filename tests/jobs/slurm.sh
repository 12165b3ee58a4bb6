#!/bin/bash
# The Slurm recipe on a real, one-node Slurm cluster: munge, slurmctld and slurmd started
# here on localhost with a private configuration, recipes/slurm-submit.sh run as the
# README says, and the merged image compared with the whole render. Needs root and the
# Debian packages slurm-wlm and munge (.ci/run installs them).
#   tests/jobs/slurm.sh TURBORAY SCENE.ray N
set -euo pipefail
bin=$(realpath "$1"); scene=$(realpath "$2"); n=${3:-3}
repo=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d /tmp/turboray-slurm.XXXXXX)
mkdir -p "$work/bin" "$work/state" "$work/spool" "$work/munge" "$work/out"
ln -s "$bin" "$work/bin/turboray"
export PATH="$work/bin:$PATH"
cleanup() {
    [ -f "$work/slurmd.pid" ] && kill "$(cat "$work/slurmd.pid")" 2>/dev/null || true
    [ -f "$work/slurmctld.pid" ] && kill "$(cat "$work/slurmctld.pid")" 2>/dev/null || true
    [ -f "$work/munge/munged.pid" ] && kill "$(cat "$work/munge/munged.pid")" 2>/dev/null || true
    sleep 1
    rm -rf "$work"
}
trap cleanup EXIT
# munge, with its own key and socket.
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 2>/dev/null
chmod 400 "$work/munge/munge.key"
munged --force --key-file="$work/munge/munge.key" --socket="$work/munge/socket" \
    --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" \
    --seed-file="$work/munge/seed"
cat > "$work/slurm.conf" <<CONF
ClusterName=turboray
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
NodeName=localhost CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"
slurmctld -i
slurmd -N localhost
for _ in $(seq 60); do
    sinfo -h -o %T 2>/dev/null | grep -q idle && break
    sleep 1
done
sinfo
cd "$work"
# The README's recipe, as written.
read -r jid mid < <("$repo/recipes/slurm-submit.sh" "$scene" "$n" "$work/out" "$work/image.png")
for _ in $(seq 600); do
    [ -z "$(squeue -h -j "$jid,$mid" 2>/dev/null)" ] && break
    sleep 1
done
ls "$work/out"
[ -f "$work/image.png" ] || { echo "no merged image"; cat "$work"/*.log; exit 1; }
turboray render "$scene" -o "$work/whole.png" --quiet
cmp "$work/image.png" "$work/whole.png"
echo "slurm: $n array tasks merged to the whole render's image"
