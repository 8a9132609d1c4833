#!/bin/bash
# render.sh PIPELINE OUT SHARDS HOST...: GNU parallel runs one shard per job
# over ssh (hosts share OUT, e.g. over NFS, and have snell on their PATH),
# then merges locally. A failed shard can be rerun alone with --resume.
set -euo pipefail
PIPELINE=${1:?pipeline}; OUT=${2:?shared out dir}; SHARDS=${3:?shard count}; shift 3
HOSTS=$(IFS=,; echo "$*")
mkdir -p "$OUT"
seq 0 $((SHARDS - 1)) | parallel --sshlogin "${HOSTS:-:}" --jobs 1 --halt now,fail=1 \
    "cd $(pwd) && snell run '$PIPELINE' --headless --out '$OUT' --shard {}/$SHARDS"
snell merge "$OUT"/film-shard-*-of-"$SHARDS".snellck --pipeline "$PIPELINE" --out "$OUT"
