#!/usr/bin/env bash
# snell (gltf-pbr, the glTF default) against Blender Cycles, the glTF peer
# (../shared/anchors/cycles), on the Khronos samples in ../shared/assets:
# each file gets the anchor's three-quarter camera, both render it under a
# uniform white world, and bench/agreement.py compares the means and the
# 12 × 12-pixel cells.
#
# Optional, not part of the tests. Needs the anchors' virtualenvs:
#   bash ../shared/anchors/cycles/setup.sh; bash ../shared/anchors/mitsuba/setup.sh
# Usage: bench/vs-cycles.sh [NAME...]   Env: SPP (1024), SIZE (160x120), OUT (output/vs-cycles)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
ANCHOR="${CYCLES_ANCHOR:-$ROOT/../shared/anchors/cycles}"
ASSETS="${ASSETS:-$ROOT/../shared/assets}"
BPY="${BPY_VENV:-$HOME/.cache/anchors/bpy-venv}/bin/python"
MPY="${MITSUBA_VENV:-$HOME/.cache/anchors/mitsuba-venv}/bin/python"
SPP="${SPP:-1024}"; SIZE="${SIZE:-160x120}"; OUT="${OUT:-$ROOT/output/vs-cycles}"
W="${SIZE%x*}"; H="${SIZE#*x}"
mkdir -p "$OUT"
(cd "$ROOT" && cargo build --release -q)
SNELL="$ROOT/target/release/snell"
names=("$@"); [ ${#names[@]} -gt 0 ] || names=(Box BoxTextured Duck AttenuationTest TransmissionRoughnessTest)
for name in "${names[@]}"; do
  src=$(ls "$ASSETS"/gltf/"$name"/*.glb)
  glb="$OUT/$name.glb"
  "$BPY" "$ANCHOR/add_view_camera.py" "$src" "$glb" --aspect "$(echo "$W / $H" | bc -l)" > /dev/null
  cat > "$OUT/$name.toml" <<TOML
[load]
scene = "$glb"
[render]
passes = $SPP
width = $W
height = $H
[environment]
color = [1.0, 1.0, 1.0]
[[export]]
path = "snell.exr"
TOML
  echo "== $name ($SPP spp, $SIZE)"
  "$SNELL" run "$OUT/$name.toml" --headless --fresh --out "$OUT/$name-snell" | grep '^\[render\]' | sed 's/ (0 dropped.*//'
  "$BPY" "$ANCHOR/gltf_cycles.py" "$glb" "$OUT/$name-cycles.exr" --res "$SIZE" --spp "$SPP" --world 1,1,1 | tail -n 1
  "$MPY" "$ROOT/bench/agreement.py" "$OUT/$name-snell/snell.exr" "$OUT/$name-cycles.exr"
done
