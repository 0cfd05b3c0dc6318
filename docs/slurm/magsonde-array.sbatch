#!/bin/bash
# One large magsonde Monte Carlo study as a Slurm job array of 16 shards,
# followed by a merge job that runs only when every shard has succeeded.
# Explained in docs/reliability.md ("Running a large study on a cluster").
#
# Submit both jobs from the directory that holds the scenario:
#
#   bash magsonde-array.sbatch scenario.toml
#
# or by hand:
#
#   mkdir -p logs
#   JOBID=$(sbatch --parsable magsonde-array.sbatch scenario.toml)
#   sbatch --dependency=afterok:${JOBID%%;*} --job-name=magsonde-merge \
#       --output=logs/magsonde-merge-%j.out \
#       --wrap "magsonde merge shards/* --out merged"
#
# Result: merged/summary.json, summary.csv, scenario.resolved.toml, figures/
# (and trials.csv with per_trial_output), byte-identical to
# `magsonde run scenario.toml --out merged` on one machine.
#
# A failed task K can be resubmitted alone (sbatch --array=K ...): shards are
# deterministic, and N below stays 16. Adaptive scenarios cannot be sharded.
#
#SBATCH --job-name=magsonde-shard
#SBATCH --array=0-15
#SBATCH --cpus-per-task=4
#SBATCH --mem=2G
#SBATCH --time=04:00:00
#SBATCH --output=logs/magsonde-%A_%a.out

set -euo pipefail

SCENARIO=${1:?usage: bash magsonde-array.sbatch SCENARIO.toml}
# Number of shards: must equal the size of --array above (0-15). Not
# $SLURM_ARRAY_TASK_COUNT, which is 1 when a single task is resubmitted.
N=16
# Extra options for every shard, e.g. MAGSONDE_ARGS="--force --seed 7".
MAGSONDE_ARGS=${MAGSONDE_ARGS:-}
# Extra sbatch options for both submissions when this script submits itself;
# they override the #SBATCH lines above. A node with fewer than 4 CPUs or
# less than 2G per task never starts a task of the defaults, so give e.g.
# MAGSONDE_SBATCH_OPTS="--cpus-per-task=1 --mem=500M" (or a --partition).
MAGSONDE_SBATCH_OPTS=${MAGSONDE_SBATCH_OPTS:-}

if [[ -z "${SLURM_ARRAY_TASK_ID:-}" ]]; then
    # Not inside Slurm: submit the array, then the merge that depends on it.
    mkdir -p logs
    # shellcheck disable=SC2086 # split into options on purpose
    JOBID=$(sbatch --parsable $MAGSONDE_SBATCH_OPTS "$0" "$SCENARIO")
    JOBID=${JOBID%%;*}
    # shellcheck disable=SC2086
    sbatch $MAGSONDE_SBATCH_OPTS --dependency=afterok:"$JOBID" --job-name=magsonde-merge \
        --output=logs/magsonde-merge-%j.out \
        --wrap "magsonde merge shards/* --out merged"
    echo "submitted shards as job $JOBID and a merge into merged/ after it"
    exit 0
fi

# shellcheck disable=SC2086 # MAGSONDE_ARGS is split into options on purpose
magsonde run "$SCENARIO" \
    --shard "$SLURM_ARRAY_TASK_ID/$N" \
    --out "shards/$SLURM_ARRAY_TASK_ID" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --quiet $MAGSONDE_ARGS
