# Sourced by the bench scripts that run Mitsuba 3 (ROOT set, `set -e` on):
# finds the anchor (MITSUBA_ANCHOR, default ../shared/anchors/mitsuba) and
# its virtualenv, and defines mi_render.
ANCHOR="${MITSUBA_ANCHOR:-$ROOT/../shared/anchors/mitsuba}"
[ -f "$ANCHOR/env.sh" ] || { echo "no Mitsuba anchor at $ANCHOR" >&2; exit 1; }
# shellcheck disable=SC1091
source "$ANCHOR/env.sh"
PY="$MITSUBA_VENV/bin/python"
[ -x "$PY" ] || { echo "no Mitsuba virtualenv at $MITSUBA_VENV: run bash $ANCHOR/setup.sh" >&2; exit 1; }

# mi_render SCENE.scn SPP OUT.exr [scn2mi options...]: renders with
# $VARIANT and prints "SECONDS RMSE COUNT" (RMSE nan without --ref). COUNT
# is the sample count Mitsuba rendered: a sampler rounds SPP up to what it
# takes (orthogonal: the square of a prime, 256 -> 289; ldsampler: a power
# of 4; multijitter: near factors, 32 -> 35) and says so in a warning.
mi_render() {
  local scene="$1" spp="$2" out="$3" log count last sec rmse
  shift 3
  # `|| return`: errexit is off inside the caller's $(...), so a failed
  # render must fail the call itself (callers assign its output first).
  log="$("$PY" "$ANCHOR/scn2mi.py" "$scene" "$spp" "$VARIANT" "$out" "$@" 2>&1)" ||
    { echo "$log" >&2; return 1; }
  count="$(echo "$log" | sed -n 's/.*round[a-z ]* to \([0-9]*\).*/\1/p' | tail -n 1)"
  last="$(echo "$log" | tail -n 1)"
  sec="$(echo "$last" | sed -n 's/.*seconds=\([^ ]*\).*/\1/p')"
  rmse="$(echo "$last" | sed -n 's/.*rmse=\([^ ]*\).*/\1/p')"
  echo "$sec ${rmse:-nan} ${count:-$spp}"
}

# diffuse_only SCENE.scn: true when every material of the scene is diffuse
# (Ks = 0, no Kt): the scenes `snell bench` and the `diffuse` plugin render
# as Mitsuba does.
diffuse_only() {
  awk '$1 == "brdf" && ($5 + $6 + $7 > 0 || NF > 8) { found = 1 } END { exit found }' "$1"
}

# snell_materials SCENE.scn: the [materials] table that renders the scene's
# materials as scn2mi.py hands them to Mitsuba. All diffuse: the `diffuse`
# plugin. Anything else (scn2mi takes glass, Kd = Ks = 0, and F = 1 metal):
# `ggx` with the exact dielectric Fresnel term, which gives a material with
# Ks = Kt = 0 Lambert's BRDF as well.
snell_materials() {
  if diffuse_only "$1"; then
    printf '[materials]\nbrdf = "diffuse"\n'
  else
    printf '[materials]\nbrdf = "ggx"\n[materials.params]\nfresnel = "dielectric"\n'
  fi
}

# snell_pipeline SCENE.scn PASSES SEED EXPORT [WxH]: prints the pipeline
# that renders the scene as Mitsuba does (snell_materials) to EXPORT, at the
# scene's own size unless WxH is given. Emitters are one-sided, as
# scn2mi.py's area emitters are (a .scn light is two-sided by default).
snell_pipeline() {
  local scene="$1" passes="$2" seed="$3" export="$4" res="${5:-}"
  printf '[load]\nscene = "%s"\n[render]\npasses = %s\nseed = %s\n' "$(realpath "$scene")" "$passes" "$seed"
  [ -z "$res" ] || printf 'width = %s\nheight = %s\n' "${res%x*}" "${res#*x}"
  printf '[light]\ntwo_sided = false\n'
  snell_materials "$scene"
  printf '[[export]]\npath = "%s"\n' "$export"
}
