#!/usr/bin/env bash
# Renders every file in ../shared/assets (glTF samples, OBJ boxes and
# meshes) under the shipped environment (scenes/sky.exr) with the default
# plugins (glTF files: gltf-pbr), and tiles them into docs/images/assets.png.
#
# Optional, not part of the tests: the assets are not in the repository.
# Usage: bench/contact-sheet.sh     Env: PASSES (256), SIZE (240x180), OUT (output/assets)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
ASSETS="${ASSETS:-$ROOT/../shared/assets}"
PASSES="${PASSES:-256}"; SIZE="${SIZE:-240x180}"; OUT="${OUT:-$ROOT/output/assets}"
W="${SIZE%x*}"; H="${SIZE#*x}"
mkdir -p "$OUT"
(cd "$ROOT" && cargo build --release -q && cargo build --release -q --example contact_sheet)
SNELL="$ROOT/target/release/snell"
tiles=()
render() { # NAME SCENE [EXTRA TOML]
  local name="$1" scene="$2" extra="${3:-}"
  cat > "$OUT/$name.toml" <<TOML
[load]
scene = "$scene"
[render]
passes = $PASSES
width = $W
height = $H
[environment]
map = "$ROOT/scenes/sky.exr"
[tonemap]
operator = "aces"
$extra
[[export]]
path = "$name.png"
[[export]]
path = "$name.exr"
TOML
  "$SNELL" run "$OUT/$name.toml" --headless --fresh --out "$OUT/$name" | grep '^\[render\]' | sed "s/^/$name: /"
  tiles+=("$OUT/$name/$name.png")
}
for f in "$ASSETS"/gltf/*/*.glb; do
  render "$(basename "$f" .glb)" "$f"
done
# McGuire's boxes: seen through their open side; their MTL is the seed's
# Phong model (Kd, Ks, Ns, Ni, Tf), which the `phong` plugin renders.
box_camera='[camera]
from = [0.0, 1.0, 3.4]
to = [0.0, 1.0, 0.0]
fov = 40.0
[materials]
brdf = "phong"
[materials.params.phong]
fresnel = "schlick"'
for f in "$ASSETS"/obj/CornellBox-McGuire/*.obj; do
  render "$(basename "$f" .obj)" "$f" "$box_camera"
done
for f in "$ASSETS"/obj/cornell_box/cornell_box.obj "$ASSETS"/obj/stanford-bunny/bunny_69k.obj \
         "$ASSETS"/obj/stanford-dragon/dragon_100k.obj "$ASSETS"/obj/igea/igea_268k.obj; do
  render "$(basename "$f" .obj)" "$f"
done
"$ROOT/target/release/examples/contact_sheet" "$ROOT/docs/images/assets.png" 4 "${tiles[@]}"
