#!/usr/bin/env bash
# A real single-node Slurm cluster, and the job array of
# docs/slurm/magsonde-array.sbatch run on it:
#   bash .ci/slurm-check.sh [MAGSONDE_BINARY]
#
# 1. installs Debian's slurm-wlm and munge if they are missing (skips the
#    check, with a message and exit 0, where apt-get cannot install them);
# 2. starts munged (if none runs), slurmctld and slurmd as root, with a
#    slurm.conf of its own in a temporary directory: one node, one partition,
#    CPUs from `nproc`, memory from /proc/meminfo;
# 3. submits the array of 16 shards and its merge job on a small scenario
#    (scenarios/rolloff-sweep.toml at 4,000 trials), with
#    MAGSONDE_SBATCH_OPTS="--cpus-per-task=1 --mem=500M" so that it fits a
#    2-core machine, and waits for both jobs;
# 4. compares merged/summary.json and merged/summary.csv with a single
#    `magsonde run` of the same scenario, byte for byte;
# 5. stops the daemons it started, by their process ids, whatever happens.
#
# MAGSONDE_BINARY defaults to target/debug/magsonde (built by
# `cargo test --workspace`), else target/release/magsonde. Exits 1 on a
# difference or a failed job. Documented in docs/reliability.md.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)

bin=${1:-}
if [[ -z "$bin" ]]; then
    for b in "$repo/target/debug/magsonde" "$repo/target/release/magsonde"; do
        if [[ -x "$b" ]]; then bin=$b; break; fi
    done
fi
if [[ -z "$bin" || ! -x "$bin" ]]; then
    echo "slurm-check: no magsonde binary (build one, or pass its path)" >&2
    exit 1
fi
bin=$(realpath "$bin")

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    echo "slurm-check: installing slurm-wlm and munge from Debian's packages"
    if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
        apt-get install -y -qq slurm-wlm munge; } >/tmp/slurm-check-apt.log 2>&1; then
        echo "slurm-check: SKIPPED, apt-get could not install slurm-wlm and munge" \
            "(log: /tmp/slurm-check-apt.log)"
        exit 0
    fi
fi

work=$(mktemp -d /tmp/slurm-check.XXXXXX)
pids=()
cleanup() {
    local status=$?
    for pid in "${pids[@]}"; do
        kill "$pid" 2>/dev/null || true
    done
    for pid in "${pids[@]}"; do
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    done
    if [[ $status -ne 0 ]]; then
        echo "slurm-check: FAILED; logs in $work" >&2
        tail -n 20 "$work"/*.log 2>/dev/null >&2 || true
    else
        rm -rf "$work"
    fi
    exit $status
}
trap cleanup EXIT

# --- munge -----------------------------------------------------------------
if ! munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
    if [[ ! -s /etc/munge/munge.key ]]; then
        mkdir -p /etc/munge
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
        chown munge:munge /etc/munge/munge.key
        chmod 400 /etc/munge/munge.key
    fi
    mkdir -p /run/munge /var/lib/munge /var/log/munge
    chown munge:munge /run/munge /var/lib/munge /var/log/munge
    runuser -u munge -- /usr/sbin/munged --foreground >"$work/munged.log" 2>&1 &
    pids+=($!)
    for _ in $(seq 50); do
        munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1 && break
        sleep 0.1
    done
    munge -n </dev/null | unmunge >/dev/null
fi

# --- slurm -----------------------------------------------------------------
node=$(hostname -s)
cpus=$(nproc)
mem_mb=$(( $(awk '/^MemTotal:/ {print $2}' /proc/meminfo) / 1024 - 512 ))
mkdir -p "$work/state" "$work/spool"
cat >"$work/slurm.conf" <<EOF
ClusterName=magsonde-ci
SlurmctldHost=$node(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=ci Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$work/slurm.conf

/usr/sbin/slurmctld -D -f "$SLURM_CONF" >"$work/slurmctld.out.log" 2>&1 &
pids+=($!)
/usr/sbin/slurmd -D -f "$SLURM_CONF" >"$work/slurmd.out.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do
    state=$(sinfo -h -n "$node" -o %T 2>/dev/null || true)
    [[ "$state" == idle* ]] && break
    sleep 0.2
done
echo "slurm-check: $(sinfo -V), node $node with $cpus CPUs and ${mem_mb} MB: ${state:-no answer}"
[[ "$state" == idle* ]]

# --- the job array and its merge --------------------------------------------
mkdir -p "$work/job/bin"
ln -s "$bin" "$work/job/bin/magsonde"
cp "$repo/scenarios/rolloff-sweep.toml" "$work/job/scenario.toml"
cd "$work/job"
export PATH="$work/job/bin:$PATH"
export MAGSONDE_ARGS="--trials 4000 --no-plots"
export MAGSONDE_SBATCH_OPTS="--cpus-per-task=1 --mem=500M --partition=ci"
bash "$repo/docs/slurm/magsonde-array.sbatch" scenario.toml | tee submit.out
array=$(sed -n 's/^submitted shards as job \([0-9]*\).*/\1/p' submit.out)
merge=$(squeue -h -o %i -n magsonde-merge | head -n 1)
[[ -n "$array" && -n "$merge" ]]
states() { scontrol -o show job "$1" | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | sort | uniq -c | tr -s ' ' | tr '\n' ';'; }
start=$SECONDS
while :; do
    merge_state=$(scontrol -o show job "$merge" | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')
    case "$merge_state" in
        COMPLETED) break ;;
        FAILED|CANCELLED|TIMEOUT|OUT_OF_MEMORY|NODE_FAIL)
            echo "slurm-check: the merge job ended $merge_state" >&2; exit 1 ;;
    esac
    if states "$array" | grep -Eq "FAILED|CANCELLED|TIMEOUT|OUT_OF_MEMORY|NODE_FAIL"; then
        echo "slurm-check: a shard failed: $(states "$array")" >&2
        cat logs/*.out >&2 || true
        exit 1
    fi
    if (( SECONDS - start > 900 )); then
        echo "slurm-check: not done after 900 s: shards $(states "$array") merge $merge_state" >&2
        squeue >&2
        exit 1
    fi
    sleep 1
done
echo "slurm-check: shards $(states "$array") merge $merge_state"
[[ -s merged/summary.json ]] || { echo "slurm-check: no merged/summary.json" >&2; exit 1; }

magsonde run scenario.toml --trials 4000 --no-plots --out single --quiet --threads "$cpus" >/dev/null
status=0
for f in summary.json summary.csv; do
    if cmp -s "merged/$f" "single/$f"; then
        echo "slurm-check: merged/$f is byte-identical to a single run ($(wc -c <"single/$f") bytes)"
    else
        echo "slurm-check: merged/$f DIFFERS from a single run" >&2
        diff "merged/$f" "single/$f" | head -n 20 >&2 || true
        status=1
    fi
done
echo "slurm-check: $(ls -d shards/* | wc -l) shards, $(ls logs | wc -l) job logs, $(( SECONDS - start )) s"
exit $status
