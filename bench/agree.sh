#!/usr/bin/env bash
# snell against Mitsuba 3 on the real-scenes checks: two spheres (diffuse,
# rough metal) under scenes/sky.exr, and a rough absorbing glass block in
# a room. Renders both at SPP samples per pixel and prints the agreement
# of the means and of 12 × 12-pixel cells (bench/agreement.py).
#
# Optional, not part of the tests. Needs the Mitsuba anchor virtualenv:
#   bash ../shared/anchors/mitsuba/setup.sh
# Usage: bench/agree.sh      Env: SPP (4096), OUT (output/agree)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=bench/mitsuba.sh
source "$ROOT/bench/mitsuba.sh"
SPP="${SPP:-4096}"; OUT="${OUT:-$ROOT/output/agree}"
mkdir -p "$OUT"
(cd "$ROOT" && cargo build --release -q)
SNELL="$ROOT/target/release/snell"

echo "== sky: diffuse and rough-metal spheres under scenes/sky.exr, $SPP spp"
"$SNELL" run "$ROOT/pipelines/sky.toml" --headless --set "render.passes=$SPP" --out "$OUT/sky-snell" | grep '^\[render\]'
"$PY" "$ANCHOR/scn2mi.py" "$ROOT/scenes/sky.scn" "$SPP" llvm_ad_rgb "$OUT/sky-mitsuba.exr" \
  --envmap "$ROOT/scenes/sky.exr" --sampler stratified | tail -n 1
"$PY" "$ROOT/bench/agreement.py" "$OUT/sky-snell/sky.exr" "$OUT/sky-mitsuba.exr"

echo "== glass room: rough absorbing glass block, $SPP spp"
snell_pipeline "$ROOT/bench/agree/glass-room.scn" "$SPP" 1 snell.exr > "$OUT/glass-room.toml"
"$SNELL" run "$OUT/glass-room.toml" --headless --out "$OUT/glass-snell" | grep '^\[render\]'
"$PY" "$ANCHOR/scn2mi.py" "$ROOT/bench/agree/glass-room.scn" "$SPP" llvm_ad_rgb "$OUT/glass-mitsuba.exr" \
  --sampler stratified | tail -n 1
"$PY" "$ROOT/bench/agreement.py" "$OUT/glass-snell/snell.exr" "$OUT/glass-mitsuba.exr"
