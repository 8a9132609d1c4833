#!/bin/bash
# A Slurm job array: each task renders one share of the passes.
#   sbatch --array=0-15 deploy/slurm/render.sbatch pipelines/cornell.toml /shared/out
# then the dependent merge (see submit.sh).
#SBATCH --job-name=snell-shard
#SBATCH --cpus-per-task=8
#SBATCH --time=04:00:00
set -euo pipefail
PIPELINE=${1:?pipeline file}
OUT=${2:?output directory on a shared filesystem}
N=${SLURM_ARRAY_TASK_COUNT:?run as a job array}
# Each task checkpoints into its own film; a requeued task resumes it.
RESUME=""
[ -f "$OUT/film-shard-${SLURM_ARRAY_TASK_ID}-of-$N.snellck" ] && RESUME=--resume
exec snell run "$PIPELINE" --headless --out "$OUT" $RESUME \
    --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --shard-from-env SLURM_ARRAY_TASK_ID --shards "$N"
