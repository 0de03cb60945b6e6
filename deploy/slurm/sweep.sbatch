#!/usr/bin/env bash
# One shard of an amca sweep per task of a Slurm job array.
#
#   sbatch --array=1-N deploy/slurm/sweep.sbatch SWEEP.toml OUT_DIR [amca sweep options...]
#
# Task K runs `amca sweep SWEEP.toml --shard K/N --out OUT_DIR/shard-K --resume` with
# `amca` from $AMCA_BIN or PATH and --jobs $SLURM_CPUS_PER_TASK (default 1). When every
# task has finished:   amca merge OUT_DIR/shard-* --out OUT_DIR/merged
#
# N is the array's size (1-N). To rerun some tasks only (e.g. --array=3,7), say what N
# was:  sbatch --array=3,7 --export=ALL,AMCA_SHARDS=8 deploy/slurm/sweep.sbatch ...
# A task that was killed (time limit, preemption, node failure) and is run again keeps
# the rows it had written (--resume). Results never depend on N, K or the cores.
#
#SBATCH --job-name=amca-sweep
#SBATCH --cpus-per-task=1
#SBATCH --output=amca-sweep-%A_%a.out
set -euo pipefail

usage="usage: sbatch --array=1-N $0 SWEEP.toml OUT_DIR [amca sweep options...]"
sweep=${1:?$usage}
out=${2:?$usage}
shift 2
: "${SLURM_ARRAY_TASK_ID:?not a job-array task; $usage}"

amca=${AMCA_BIN:-amca}
if ! command -v "$amca" >/dev/null 2>&1; then
    echo "error: cannot run \`$amca\`: put amca on PATH or set AMCA_BIN" >&2
    exit 2
fi

if [[ -n ${AMCA_SHARDS:-} ]]; then
    n=$AMCA_SHARDS
elif [[ ${SLURM_ARRAY_TASK_MIN:-1} == 1 && ${SLURM_ARRAY_TASK_COUNT:-} == "${SLURM_ARRAY_TASK_MAX:-}" ]]; then
    n=$SLURM_ARRAY_TASK_MAX
else
    echo "error: the array is not 1-N (min ${SLURM_ARRAY_TASK_MIN:-?}, max ${SLURM_ARRAY_TASK_MAX:-?}, count ${SLURM_ARRAY_TASK_COUNT:-?}); set AMCA_SHARDS=N" >&2
    exit 2
fi
k=$SLURM_ARRAY_TASK_ID

echo "amca sweep $sweep: shard $k/$n on $(hostname) with ${SLURM_CPUS_PER_TASK:-1} cores"
exec "$amca" sweep "$sweep" --shard "$k/$n" --out "$out/shard-$k" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" --resume "$@"
