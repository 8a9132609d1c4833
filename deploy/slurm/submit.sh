#!/bin/bash
# submit.sh PIPELINE OUT SHARDS: the array, then a merge that waits for all of it.
set -euo pipefail
PIPELINE=${1:?pipeline}; OUT=${2:?out dir}; SHARDS=${3:-16}
mkdir -p "$OUT"
ARRAY=$(sbatch --parsable --array=0-$((SHARDS - 1)) "$(dirname "$0")/render.sbatch" "$PIPELINE" "$OUT")
sbatch --dependency=afterok:"$ARRAY" "$(dirname "$0")/merge.sbatch" "$PIPELINE" "$OUT"
