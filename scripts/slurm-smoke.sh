#!/usr/bin/env bash
# End-to-end check of `photonmap slurm` on a real Slurm (issue 15):
#  1. starts a private single-node cluster on this machine from Debian's
#     packages (munged, slurmctld, slurmd on 127.0.0.1, its own ports,
#     key and state in a temporary folder; configured here, nothing in /etc);
#  2. submits a 4-task array of a kit scene and its merge job;
#  3. checks the merged image equals a one-machine render of the same
#     passes and seed (relMSE <= 1e-5);
#  4. deletes one task's image, re-submits, and checks that only that
#     range was rendered again (the other pieces untouched, their tasks
#     logged as skipped without loading the scene) and the merge again
#     equals the one-machine image;
#  5. stops the daemons.
# Exits 0 only when all of that held. Needs root (slurmd runs jobs as their
# user) and `slurm-wlm munge` (scripts/install-test-packages.sh installs them).
#
#   PHOTONMAP=target/release/photonmap scripts/slurm-smoke.sh
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=$(realpath "${PHOTONMAP:-target/release/photonmap}")
fail() { echo "slurm smoke: FAILED: $*" >&2; exit 1; }
[ -x "$BIN" ] || fail "no photonmap binary at $BIN (cargo build --release -p photonmap-cli, or set PHOTONMAP)"
for p in munged slurmctld slurmd sbatch squeue scontrol; do
    command -v "$p" >/dev/null || fail "$p is missing: apt-get install slurm-wlm munge (scripts/install-test-packages.sh)"
done
[ "$(id -u)" = 0 ] || fail "needs root: slurmd must be able to start jobs"

T=$(mktemp -d /tmp/photonmap-slurm.XXXXXX)
chmod 700 "$T"
mkdir -p "$T/state" "$T/spool" "$T/log" "$T/out"
export SLURM_CONF=$T/slurm.conf
stop() {
    scontrol shutdown >/dev/null 2>&1 || true
    [ -f "$T/munged.pid" ] && kill "$(cat "$T/munged.pid")" 2>/dev/null || true
    sleep 0.5
    pkill -f "slurmd.*$T" 2>/dev/null || true
}
on_exit() {
    local rc=$?
    stop
    if [ $rc != 0 ]; then
        echo "--- daemon logs ($T/log) and job logs:" >&2
        tail -n 20 "$T"/log/*.log "$T"/out/*.parts/logs/* 2>/dev/null >&2 || true
    else
        rm -rf "$T"
    fi
}
trap on_exit EXIT

# --- a private cluster: munge with its own key and socket, one node.
dd if=/dev/urandom of="$T/munge.key" bs=1024 count=1 status=none
chmod 400 "$T/munge.key"
munged --force --key-file="$T/munge.key" --socket="$T/munge.sock" --pid-file="$T/munged.pid" \
    --log-file="$T/log/munged.log" --seed-file="$T/munge.seed"
HOST=$(hostname -s)
cat >"$SLURM_CONF" <<EOF
ClusterName=photonmap-smoke
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$T/munge.sock
CredType=cred/munge
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/log/slurmctld.log
SlurmdLogFile=$T/log/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=smoke Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld
slurmd
for _ in $(seq 100); do
    sinfo -h -o %t 2>/dev/null | grep -q idle && break
    sleep 0.2
done
sinfo -h -o %t | grep -q idle || fail "the node never came up"
echo "slurm smoke: cluster up ($(sinfo -h -o '%P %D node(s) %c CPUs' | head -1))"

# --- the render: pm on cornell-glass (caustics, gathering), small and quick.
FLAGS=(tests/scenes/cornell-glass.gltf --method pm --width 48 --height 36
    --global-photons 3000 --caustic-photons 3000 --seed 5)
OUT=$T/out/glass.exr
PARTS=$T/out/glass.parts

# Submits the array and its merge; waits for both; checks they completed.
submit_and_wait() {
    local ids render merge
    ids=$("$BIN" slurm "${FLAGS[@]}" -o "$OUT" --passes 8 --tasks 4 --submit)
    render=$(awk '$1 == "render" {print $2}' <<<"$ids")
    merge=$(awk '$1 == "merge" {print $2}' <<<"$ids")
    [ -n "$render" ] && [ -n "$merge" ] || fail "no job ids from photonmap slurm: $ids"
    for _ in $(seq 600); do
        [ -z "$(squeue -h -j "$render,$merge" 2>/dev/null)" ] && break
        sleep 0.2
    done
    [ -z "$(squeue -h -j "$render,$merge" 2>/dev/null)" ] || fail "jobs still queued after 120 s"
    local done_tasks
    done_tasks=$(scontrol -o show job "$render" | grep -c "JobState=COMPLETED" || true)
    [ "$done_tasks" = 4 ] || fail "$done_tasks of 4 array tasks completed"
    scontrol -o show job "$merge" | grep -q "JobState=COMPLETED" || fail "the merge job did not complete"
    LAST_ARRAY=$render
}

# relMSE of the merged image against a one-machine render of passes 0..8.
check_equal() {
    local e
    e=$("$BIN" compare "$OUT" "$T/one.exr" | awk '/^relmse:/ {print $2}')
    awk -v e="$e" 'BEGIN { exit !(e <= 1e-5) }' || fail "merged image differs from one machine's: relMSE $e"
    echo "slurm smoke: merged = one machine (relMSE $e)"
}

start=$(date +%s)
submit_and_wait
"$BIN" render "${FLAGS[@]}" --threads 2 --pass-range 0..8 -o "$T/one.exr" 2>/dev/null
check_equal

# --- a node failure: one task's image is lost. Only that range re-runs.
mapfile -t pieces < <(ls "$PARTS"/*.exr)
[ ${#pieces[@]} = 4 ] || fail "expected 4 pieces, found ${#pieces[@]}"
lost=${pieces[2]}
declare -A before
for p in "${pieces[@]}"; do before[$p]=$(stat -c %y "$p"); done
rm "$lost"
first_array=$LAST_ARRAY
submit_and_wait
[ "$LAST_ARRAY" != "$first_array" ] || fail "no new array job"
[ -f "$lost" ] || fail "the lost piece $lost was not rendered again"
for p in "${pieces[@]}"; do
    [ "$p" = "$lost" ] && continue
    [ "$(stat -c %y "$p")" = "${before[$p]}" ] || fail "$p was rendered again although it was there"
done
# Skipped before loading the scene: the tasks' flags and files are the ones
# their pieces' records name.
skipped=$(grep -l "of this render: skipped .*the scene was not loaded" "$PARTS"/logs/render-"$LAST_ARRAY"_*.log | wc -l)
rendered=$(grep -l "^rendered " "$PARTS"/logs/render-"$LAST_ARRAY"_*.log | wc -l)
[ "$skipped" = 3 ] && [ "$rendered" = 1 ] || fail "re-submitted: $skipped tasks skipped, $rendered rendered (want 3 and 1)"
grep -q "^rendered .*$(basename "$lost")" "$PARTS"/logs/render-"$LAST_ARRAY"_*.log || fail "the task that re-rendered is not the lost piece's"
echo "slurm smoke: re-submitted: 3 ranges skipped, only $(basename "$lost") rendered again"
check_equal

stop
echo "slurm smoke: OK in $(($(date +%s) - start)) s"
