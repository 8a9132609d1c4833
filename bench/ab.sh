#!/usr/bin/env bash
# Before/after timing on a shared 2-core machine: is command A faster or
# slower than command B, and by how much, with a standard error?
#
#   bench/ab.sh [-n PAIRS] 'COMMAND A' 'COMMAND B'
#
# Each pair runs A and B at the same time, one on each core (taskset), and
# swaps the cores every pair. Both see the same neighbours' load and the
# same clock drift, which on these machines moves absolute times by up to
# 30% within minutes while the ratio of the two stays put. A pair's figure is
# A's CPU time (user + system) over B's; the summary is their geometric mean
# with one standard error and a 95% interval (Student's t), so "A is 4%
# faster" is a claim only when the interval excludes 1.
#
# Give each command a single-threaded job (`--threads 1`) of a few seconds,
# and its own output directory: the two run side by side. For example, a
# build of the plugins against another's:
#
#   bench/ab.sh -n 30 \
#     'SNELL_PLUGIN_PATH=new target/release/snell run pipelines/cornell.toml --headless --fresh --threads 1 --set render.passes=8 --set pipeline.output_dir=/tmp/ab-a' \
#     'SNELL_PLUGIN_PATH=old old/snell run pipelines/cornell.toml --headless --fresh --threads 1 --set render.passes=8 --set pipeline.output_dir=/tmp/ab-b'
#
# Plugins found on SNELL_PLUGIN_PATH are a user's, so the host's path kernel
# does not stand in for their `path` (render.kernel = "kernel" warns, "auto"
# says nothing but the `[bvh]` log line): that pair times the plugins. To time
# the kernel, leave SNELL_PLUGIN_PATH unset and run each build's own binary.
#
# Instruction counts (callgrind) are exact but are not time: on this
# machine a sampler change that cut a render's instructions by 4% measured
# 1.005 ± 0.011 (one s.e.) here (docs/performance.md, "Measuring").
set -euo pipefail
export LC_ALL=C

usage() {
  sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//' >&2
  echo "  -n PAIRS: pairs to run (default 20, at least 2); CPUS='a b': the two cores (default '0 1')" >&2
  exit 2
}
PAIRS=20
if [ "${1:-}" = "-n" ]; then
  [ $# -ge 2 ] || usage
  PAIRS="$2"
  shift 2
fi
[[ "$PAIRS" =~ ^[0-9]+$ ]] && [ "$PAIRS" -ge 2 ] || usage
[ $# -eq 2 ] || usage
A="$1"
B="$2"
read -r CPU0 CPU1 <<<"${CPUS:-0 1}"
command -v taskset >/dev/null || { echo "ab.sh: needs taskset (util-linux)" >&2; exit 2; }

TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT

# CPU seconds (user + system) of command $1 pinned to core $2, its output in
# $3; fails if the command fails.
cpu_time() {
  local t
  t=$( { TIMEFORMAT='%U %S'; time taskset -c "$2" bash -c "$1" >"$3" 2>&1; } 2>&1 | tail -1) || return 1
  awk '{ print $1 + $2 }' <<<"$t"
}

# Stops process $1 and everything it started.
kill_tree() {
  local c
  for c in $(pgrep -P "$1" 2>/dev/null || true); do kill_tree "$c"; done
  kill "$1" 2>/dev/null || true
}

# Fails with the output of a command that failed, stopping the pair's
# other command (so that nothing is left running on a core).
check() {
  if ! wait "$1" || ! awk '{ exit !($1 > 0) }' "$TMP/$2"; then
    echo "ab.sh: command $2 failed (or took no CPU time); its output:" >&2
    tail -20 "$TMP/$2.log" >&2
    kill_tree "$3"
    exit 1
  fi
}

printf '%-5s %10s %10s %8s\n' pair "A cpu s" "B cpu s" "A/B"
for i in $(seq 1 "$PAIRS"); do
  if [ $((i % 2)) = 1 ]; then ca=$CPU0 cb=$CPU1; else ca=$CPU1 cb=$CPU0; fi
  cpu_time "$A" "$ca" "$TMP/A.log" >"$TMP/A" &
  pa=$!
  cpu_time "$B" "$cb" "$TMP/B.log" >"$TMP/B" &
  pb=$!
  check "$pa" A "$pb"
  check "$pb" B "$pa"
  ta=$(cat "$TMP/A")
  tb=$(cat "$TMP/B")
  printf '%-5s %10s %10s %8s\n' "$i" "$ta" "$tb" "$(awk -v a="$ta" -v b="$tb" 'BEGIN { printf "%.4f", a / b }')"
  echo "$ta $tb" >>"$TMP/pairs"
done
# The mean and standard error of the log ratios; the interval uses
# Student's t for n - 1 degrees of freedom (a few pairs are not many), and
# the s.e. printed is on the ratio's scale (geometric mean × s.e. of the logs).
awk '{ l = log($1 / $2); s += l; ss += l * l; n++ }
  END {
    split("12.71 4.30 3.18 2.78 2.57 2.45 2.36 2.31 2.26 2.23 2.20 2.18 2.16 2.14 2.13 2.12 2.11 2.10 2.09 2.09 2.08 2.07 2.07 2.06 2.06 2.06 2.05 2.05 2.05 2.04", tq, " ")
    df = n - 1; t = df <= 30 ? tq[df] : (df <= 60 ? 2.00 : 1.98)
    m = s / n; v = (ss - n * m * m) / df; if (v < 0) v = 0; se = sqrt(v / n)
    printf "A/B geometric mean %.4f, s.e. %.4f, 95%% interval %.4f to %.4f (%d pairs)\n",
      exp(m), exp(m) * se, exp(m - t * se), exp(m + t * se), n
  }' "$TMP/pairs"
