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
# with one standard error and a 95% interval (±1.96 s.e.), so "A is 4%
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
# Instruction counts (callgrind) are exact but are not time: on this
# machine a sampler change that cut a render's instructions by 4% measured
# 1.005 ± 0.011 here (docs/performance.md, "Measuring").
set -euo pipefail

PAIRS=20
if [ "${1:-}" = "-n" ]; then
  PAIRS="$2"
  shift 2
fi
if [ $# -ne 2 ]; then
  sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
A="$1"
B="$2"
command -v taskset >/dev/null || { echo "ab.sh: needs taskset (util-linux)" >&2; exit 2; }
[ "$(nproc)" -ge 2 ] || { echo "ab.sh: needs two cores" >&2; exit 2; }

# CPU seconds (user + system) of one command pinned to core $2.
cpu_time() {
  local out
  out=$( { TIMEFORMAT='%U %S'; time taskset -c "$2" bash -c "$1" >/dev/null 2>&1; } 2>&1 | tail -1)
  awk '{ print $1 + $2 }' <<<"$out"
}

TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
printf '%-5s %10s %10s %8s\n' pair "A cpu s" "B cpu s" "A/B"
for i in $(seq 1 "$PAIRS"); do
  if [ $((i % 2)) = 1 ]; then ca=0 cb=1; else ca=1 cb=0; fi
  cpu_time "$A" "$ca" >"$TMP/a" &
  pa=$!
  cpu_time "$B" "$cb" >"$TMP/b" &
  pb=$!
  wait "$pa" "$pb"
  ta=$(cat "$TMP/a")
  tb=$(cat "$TMP/b")
  printf '%-5s %10s %10s %8s\n' "$i" "$ta" "$tb" "$(awk -v a="$ta" -v b="$tb" 'BEGIN { printf "%.4f", a / b }')"
  echo "$ta $tb" >>"$TMP/pairs"
done
awk '{ l = log($1 / $2); s += l; ss += l * l; n++ }
  END {
    m = s / n; sd = n > 1 ? sqrt((ss - n * m * m) / (n - 1)) : 0; se = sd / sqrt(n)
    printf "A/B geometric mean %.4f, s.e. %.4f, 95%% interval %.4f to %.4f (%d pairs)\n",
      exp(m), exp(m) * se, exp(m - 1.96 * se), exp(m + 1.96 * se), n
  }' "$TMP/pairs"
