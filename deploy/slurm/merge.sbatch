#!/bin/bash
# Sums the shards' films and writes the pipeline's exports.
#SBATCH --job-name=snell-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:20:00
set -euo pipefail
PIPELINE=${1:?pipeline file}
OUT=${2:?output directory}
exec snell merge "$OUT"/film-shard-*-of-*.snellck --pipeline "$PIPELINE" --out "$OUT"
