#!/usr/bin/env bash
# snell and Mitsuba 3 side by side on the bench scenes (diffuse, glass): the same
# .scn scene, size and spp, RUNS interleaved runs each, against one
# high-spp Mitsuba reference. Prints samples/s, RMSE, the speed ratio, and
# snell's RMSE at Mitsuba's wall time (equal-time error).
#
# Optional, not part of the tests. Needs the Mitsuba anchor virtualenv:
#   bash ../shared/anchors/mitsuba/setup.sh
# Usage: bench/vs-mitsuba.sh [SCENE.scn ...]
# Env:   SPP (256), RES (320x240), RUNS (3), REF_SPP (2048), VARIANT (llvm_ad_rgb),
#        SAMPLER (snell's render.sampler: sobol, or independent as Mitsuba's),
#        MI_SAMPLERS (Mitsuba samplers held against snell by efficiency:
#        "independent multijitter orthogonal ldsampler"; empty to skip),
#        OUT (output/vs-mitsuba), MITSUBA_ANCHOR (../shared/anchors/mitsuba),
#        REF (mitsuba: its independent sampler at REF_SPP; snell: the mean of
#        two snell renders of REF_PASSES (4096) passes with their own seeds,
#        whose difference measures its noise; for scenes where Mitsuba's
#        reference is too noisy to resolve the errors, such as its uniform
#        choice between a small bright light and a large dim one)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=bench/mitsuba.sh
source "$ROOT/bench/mitsuba.sh"
SPP="${SPP:-256}"; RES="${RES:-320x240}"; RUNS="${RUNS:-3}"; REF_SPP="${REF_SPP:-2048}"
VARIANT="${VARIANT:-llvm_ad_rgb}"; SAMPLER="${SAMPLER:-sobol}"; OUT="${OUT:-$ROOT/output/vs-mitsuba}"
MI_SAMPLERS="${MI_SAMPLERS-independent multijitter orthogonal ldsampler}"
REF="${REF:-mitsuba}"; REF_PASSES="${REF_PASSES:-4096}"
case "$REF" in mitsuba | snell) ;; *) echo "REF must be mitsuba or snell, not $REF" >&2; exit 2 ;; esac
W="${RES%x*}"; H="${RES#*x}"
mkdir -p "$OUT"
(cd "$ROOT" && cargo build --release -q)
SNELL="$ROOT/target/release/snell"

SCENES=("$@")
if [ ${#SCENES[@]} -eq 0 ]; then
  SCENES=("$ROOT/scenes/cornell.scn")
  IGEA="$ROOT/../shared/assets/obj/igea/igea_268k.obj"
  if [ -f "$IGEA" ]; then
    # The 268k-triangle statue, centred and scaled to 1.6 units as `snell
    # bench` places it, on a floor under a sphere light (diffuse only).
    read -r TX TY TZ S FLOOR < <(awk '$1 == "v" {
        for (i = 2; i <= 4; i++) { if (!n || $i < lo[i]) lo[i] = $i; if (!n || $i > hi[i]) hi[i] = $i } n = 1 }
      END { e = 0; for (i = 2; i <= 4; i++) if (hi[i] - lo[i] > e) e = hi[i] - lo[i]; s = 1.6 / e
        printf "%g %g %g %g %g\n", -(lo[2] + hi[2]) / 2 * s, -(lo[3] + hi[3]) / 2 * s, -(lo[4] + hi[4]) / 2 * s, s, -(hi[3] - lo[3]) / 2 * s - 0.1 }' "$IGEA")
    cat > "$OUT/igea-room.scn" <<SCN
screen $W $H
camera 0 0.1 2.6 0.45
brdf 0.7 0.7 0.7 0 0 0 0
mesh $(realpath "$IGEA") $TX $TY $TZ $S
box -4 $FLOOR -4 8 0.1 8
light 30 30 30
sphere 1 2 1.5 0.25
SCN
    SCENES+=("$OUT/igea-room.scn")
  fi
fi

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'), $(nproc) cores; $(date -u +%F)"
echo "snell $("$SNELL" --version | cut -d' ' -f2); $("$PY" -c 'import mitsuba, drjit; print("mitsuba", mitsuba.__version__, "drjit", drjit.__version__)') ($VARIANT)"
if [ "$REF" = snell ]; then ref_what="snell, 2 x $REF_PASSES passes"; else ref_what="Mitsuba $REF_SPP spp"; fi
echo "size $RES, $SPP spp, $RUNS interleaved runs, reference: $ref_what; snell sampler $SAMPLER, Mitsuba independent"
printf '%-22s %-8s %12s %10s %12s\n' scene renderer samples/s seconds rmse
for scene in "${SCENES[@]}"; do
  name="$(basename "$scene" .scn)"; d="$OUT/$name"; mkdir -p "$d"
  ref_noise=""
  if [ "$REF" = snell ]; then
    # Two halves with their own seeds: their mean is the reference, and
    # E[(a - b)^2] = 2 var, so the mean's noise is sqrt(mean((a - b)^2) / 4).
    for seed in 9998 9999; do
      snell_pipeline "$scene" "$REF_PASSES" "$seed" ref.exr "$RES" > "$d/ref-$seed.toml"
      "$SNELL" run "$d/ref-$seed.toml" --headless --fresh --set "pipeline.output_dir=$d/ref-$seed" >/dev/null
    done
    ref_noise="$("$PY" - "$d/ref-9998/ref.exr" "$d/ref-9999/ref.exr" "$d/ref.exr" <<'PY'
import sys, numpy as np, mitsuba as mi
mi.set_variant("scalar_rgb")
a, b = (np.array(mi.Bitmap(f), dtype=np.float64)[..., :3] for f in sys.argv[1:3])
mi.Bitmap(((a + b) / 2).astype(np.float32)).write(sys.argv[3])
print(np.sqrt(np.mean((a - b) ** 2) / 4))
PY
)"
  else
    "$PY" "$ANCHOR/scn2mi.py" "$scene" "$REF_SPP" "$VARIANT" "$d/ref.exr" --res "$RES" --seed 9999 >/dev/null
  fi
  snell_pipeline "$scene" "$SPP" 1 snell.exr "$RES" > "$d/snell.toml"
  for run in $(seq 1 "$RUNS"); do
    "$SNELL" converge "$d/snell.toml" --reference "$d/ref.exr" --passes "$SPP" \
      --set "render.seed=$run" --set "render.sampler=$SAMPLER" --out "$d/snell-$run" >/dev/null
    last="$(tail -n 1 "$d/snell-$run/convergence.csv")"
    s_sec="$(echo "$last" | cut -d, -f3)"; s_rmse="$(echo "$last" | cut -d, -f4)"
    m="$(mi_render "$scene" "$SPP" "$d/mi-$run.exr" --res "$RES" --seed "$run" --ref "$d/ref.exr")"
    read -r m_sec m_rmse _ <<< "$m"
    # snell's error at Mitsuba's wall time: the last pass finished by then.
    s_eq="$(awk -F, -v t="$m_sec" 'NR > 1 && $3 <= t { r = $4 } END { print r }' "$d/snell-$run/convergence.csv")"
    echo "$name $run $s_sec $s_rmse $m_sec $m_rmse $s_eq" >> "$d/runs.txt"
    awk -v n="$name" -v s="$s_sec" -v r="$s_rmse" -v px=$((W * H * SPP)) \
      'BEGIN { printf "%-22s %-8s %12.4g %10.3f %12.4g\n", n, "snell", px / s, s, r }'
    awk -v n="$name" -v s="$m_sec" -v r="$m_rmse" -v px=$((W * H * SPP)) \
      'BEGIN { printf "%-22s %-8s %12.4g %10.3f %12.4g\n", n, "mitsuba", px / s, s, r }'
  done
  # The ceilings of snell's single-ray tracing: camera rays alone (the
  # `depth` integrator, one closest hit per sample, through the same render
  # loop; its `li_n` traces them in packets of eight), and the path render's own rays traced again with nothing else
  # (`snell bench`: the samples/s if shading, sampling and bookkeeping were
  # free). A path tracer cannot beat either.
  # (`snell bench` renders with `diffuse`: a scene with other materials gets none.)
  c_sps=nan; t_sps=nan; t_rays=nan; rps=nan
  if diffuse_only "$scene"; then
    c_sps="$("$SNELL" bench --scene "$scene" --integrator depth --spp "$SPP" --size "${W}x${H}" \
        --rays 1024 --json 2>/dev/null | "$PY" -c 'import json, sys; print(json.load(sys.stdin)[0]["msamples_s"] * 1e6)')"
    read -r t_sps t_rays rps < <("$SNELL" bench --scene "$scene" --spp 16 --size "${W}x${H}" --rays 1024 \
        --json 2>/dev/null | "$PY" -c 'import json, sys; f = json.load(sys.stdin)[0]
print(f["traversal_bound_msamples_s"] * 1e6, f["render_traversal_mrays_s"] * 1e6, f["rays_per_sample"])')
  fi
  # Medians over the runs: speed ratio, RMSE ratio, equal-time RMSE; then
  # the ceilings against Mitsuba's median samples/s and the 2x target.
  tail -n "$RUNS" "$d/runs.txt" | awk -v n="$name" -v c="$c_sps" -v tb="$t_sps" -v tr="$t_rays" -v r="$rps" -v px=$((W * H * SPP)) '
    { ss[NR] = $3; sr[NR] = $4; ms[NR] = $5; mr[NR] = $6; se[NR] = $7 }
    function med(a, k,   i, j, t, b) { for (i = 1; i <= k; i++) b[i] = a[i]
      for (i = 1; i <= k; i++) for (j = i + 1; j <= k; j++) if (b[j] < b[i]) { t = b[i]; b[i] = b[j]; b[j] = t }
      return (k % 2) ? b[(k + 1) / 2] : (b[k / 2] + b[k / 2 + 1]) / 2 }
    END { k = NR
      printf "%s: median speed ratio snell/mitsuba = %.2f; RMSE snell %.4g vs mitsuba %.4g (ratio %.2f); at mitsuba'"'"'s time snell RMSE %.4g\n",
        n, med(ms, k) / med(ss, k), med(sr, k), med(mr, k), med(sr, k) / med(mr, k), med(se, k)
      mm = px / med(ms, k)
      if (c == "nan") { printf "%s: the 2x target is %.4g samples/s (ceilings measured on diffuse scenes only)\n", n, 2 * mm; exit }
      printf "%s: the 2x target is %.4g samples/s. Ceilings: camera rays alone (depth integrator) %.4g samples/s = %.2fx mitsuba'"'"'s path tracer;\n", n, 2 * mm, c, c / mm
      printf "%s:   traversal alone (the path render'"'"'s %.2f rays/sample traced again at %.4g rays/s) %.4g samples/s = %.2fx mitsuba\n", n, r, tr, tb, tb / mm }'
  # Against each of Mitsuba's samplers at the same spp, RUNS runs each:
  # samples/s ratio, RMSE ratio, and efficiency 1/(MSE·time) relative to
  # the sampler with the highest median efficiency (snell's medians from
  # the runs above).
  [ -n "$MI_SAMPLERS" ] || continue
  : > "$d/samplers.txt"
  for run in $(seq 1 "$RUNS"); do
    for smp in $MI_SAMPLERS; do
      # samples/s counts what Mitsuba rendered (it rounds up: mi_render).
      m="$(mi_render "$scene" "$SPP" "$d/mi-$smp-$run.exr" --res "$RES" \
          --seed "$run" --ref "$d/ref.exr" --sampler "$smp")"
      echo "$smp $m" >> "$d/samplers.txt"
    done
  done
  # Every RMSE here holds the reference's own noise, which pulls every
  # efficiency ratio towards 1. Mitsuba's independent runs at SPP against
  # an independent reference at REF_SPP have MSE = v/SPP + v/REF_SPP, so
  # the reference's part is MSE * SPP / (SPP + REF_SPP) (the median over
  # the runs), and the second efficiency takes it out of every MSE.
  # A snell reference's noise was measured from its halves.
  if [ -n "$ref_noise" ]; then
    ref_mse="$(awk -v e="$ref_noise" 'BEGIN { print e * e }')"
  else
    ref_mse="$(tail -n "$RUNS" "$d/runs.txt" | awk -v s="$SPP" -v rs="$REF_SPP" '{ print $6 * $6 * s / (s + rs) }' | sort -g |
      awk '{ a[NR] = $1 } END { print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2 }')"
  fi
  tail -n "$RUNS" "$d/runs.txt" | awk -v spp="$SPP" '{ print "snell", $3, $4, spp }' | cat - "$d/samplers.txt" | awk -v n="$name" -v spp="$SPP" -v px=$((W * H)) -v rv="$ref_mse" '
    { k = ++cnt[$1]; t[$1, k] = $2; r[$1, k] = $3; c[$1] = $4; if (!($1 in seen)) { seen[$1] = 1; order[++no] = $1 } }
    function eff(name, i, out,   m) { m = r[name, i] * r[name, i] - out * rv; return m > 0 ? 1 / (m * t[name, i]) : -1 }
    function med(name, col,   i, j, x, b, k) { k = cnt[name]
      for (i = 1; i <= k; i++) b[i] = (col == 1) ? t[name, i] : (col == 2) ? r[name, i] : eff(name, i, col == 4)
      for (i = 1; i <= k; i++) for (j = i + 1; j <= k; j++) if (b[j] < b[i]) { x = b[i]; b[i] = b[j]; b[j] = x }
      if (col == 4 && b[1] < 0) return -1  # a run within the noise: not resolved
      return (k % 2) ? b[(k + 1) / 2] : (b[k / 2] + b[k / 2 + 1]) / 2 }
    function rel(s, col, best) { return (med(s, col) > 0 && med(best, col) > 0) ? sprintf("%.2f", med(s, col) / med(best, col)) : "n/a" }
    END { best = ""; clean = ""
      for (i = 2; i <= no; i++) { s = order[i]; if (best == "" || med(s, 3) > med(best, 3)) best = s; if (clean == "" || med(s, 4) > med(clean, 4)) clean = s }
      printf "%s: samplers at %d spp (medians of %d runs); efficiency 1/(MSE*t) relative to mitsuba %s, its best\n", n, spp, cnt["snell"], best
      printf "%s: and with the reference'"'"'s noise (RMSE %.3g) taken out of every MSE, relative to mitsuba %s\n", n, sqrt(rv), clean
      printf "%-22s %-22s %6s %12s %10s %12s %12s %12s\n", "scene", "renderer", "spp", "samples/s", "rmse", "efficiency", "relative", "noise out"
      for (i = 1; i <= no; i++) { s = order[i]
        printf "%-22s %-22s %6d %12.4g %10.4g %12.4g %12.2f %12s\n", n, (s == "snell" ? "snell" : "mitsuba " s), c[s], px * c[s] / med(s, 1), med(s, 2), med(s, 3), med(s, 3) / med(best, 3), rel(s, 4, clean) } }'
done
