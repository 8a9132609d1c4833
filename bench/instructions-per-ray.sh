#!/usr/bin/env bash
# Instructions per incoherent ray of snell's traversal, exactly: callgrind
# counts the instructions inside `Accel::closest` (closest hits) and
# `Accel::occluded` (shadow rays) during `snell bench`, at two counts of
# incoherent rays; everything else the bench traces (camera rays, the
# render) is the same in both runs, so the difference over the extra rays
# is the cost of one incoherent ray alone. That holds while 2 × RAYS stays
# under the 640 × 480 camera rays (the bench repeats those per multiple of
# its ray count) and while its replay of the render's rays runs once,
# which under callgrind's slowdown its 0.3 s minimum ensures.
#
#   bench/instructions-per-ray.sh [MESH.obj]    (default: the shared igea)
#
# Env: BIN (target/release/snell), RAYS (100000: the extra rays).
# Optional, not part of the tests; needs valgrind. Takes about two minutes.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
MESH="${1:-$ROOT/../shared/assets/obj/igea/igea_268k.obj}"
BIN="${BIN:-$ROOT/target/release/snell}"
RAYS="${RAYS:-100000}"
[ $((2 * RAYS)) -lt 307200 ] || { echo "RAYS must stay under 153600" >&2; exit 2; }
[ -f "$MESH" ] || { echo "no mesh at $MESH" >&2; exit 2; }
command -v valgrind > /dev/null || { echo "valgrind is not installed" >&2; exit 2; }
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT

# Instructions collected inside function $1 with $2 incoherent rays.
collected() {
  valgrind --tool=callgrind --callgrind-out-file="$TMP/out" --toggle-collect="$1" \
    "$BIN" bench --scene "$MESH" --spp 1 --size 640x480 --rays "$2" 2>&1 |
    sed -n 's/.*Collected : //p' | tr -d ,
}

for f in closest occluded; do
  a=$(collected "snell::accel::Accel::$f" "$RAYS")
  b=$(collected "snell::accel::Accel::$f" $((2 * RAYS)))
  echo "$f: $(( (b - a) / RAYS )) instructions per incoherent ray ($(basename "$MESH"))"
done
