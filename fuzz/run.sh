#!/usr/bin/env bash
# Runs every fuzz target for a bounded time (default 60 s each) and prints
# executions and crashes. Needs cargo-fuzz (`cargo install cargo-fuzz`);
# libFuzzer's instrumentation needs nightly features, which the stable
# toolchain unlocks with RUSTC_BOOTSTRAP=1.
set -uo pipefail
cd "$(dirname "$0")"
SECONDS_EACH=${1:-60}
export RUSTC_BOOTSTRAP=1
status=0
for t in scn pipeline obj gltf; do
    log=$(mktemp)
    cargo fuzz run "$t" --release -- -max_total_time="$SECONDS_EACH" >"$log" 2>&1
    rc=$?
    execs=$(grep -o '^Done [0-9]* runs' "$log" | grep -o '[0-9][0-9]*' | tail -1)
    crashes=$(ls artifacts/"$t" 2>/dev/null | grep -c '^crash-' || true)
    echo "$t: ${execs:-?} executions, ${crashes:-0} crashes (exit $rc)"
    [ "$rc" -ne 0 ] && { tail -30 "$log"; status=1; }
    rm -f "$log"
done
exit $status
