#!/usr/bin/env bash
# snell's sampler against each of Mitsuba 3's at every power-of-two sample
# count: RMSE at equal spp against one high-spp Mitsuba reference, for
# snell's default path tracer, the same with Mitsuba's Russian roulette
# depth and factor (from depth 5, continuing with min(0.95, max β η²):
# rr_scale 1, though Mitsuba takes β after the vertex's BRDF weight and
# snell before, so the samplers compare under nearly the same roulette), and
# Mitsuba with each sampler, each at the count that sampler really renders.
# The ratio columns divide snell's RMSE by Mitsuba's at the same count: at
# or below 1 for every sampler is "as good as Mitsuba's best".
#
# Optional, not part of the tests. Needs the Mitsuba anchor virtualenv:
#   bash ../shared/anchors/mitsuba/setup.sh
# Usage: bench/vs-mitsuba-spp.sh [SCENE.scn]   (default scenes/cornell.scn)
# Env:   MAX_SPP (1024; the sweep is 16, 32, ... MAX_SPP), RES (160x120: small enough that
#        Mitsuba renders every count in one pass),
#        REF_SPP (8192), REF (mitsuba: its independent sampler; snell: snell's Sobol
#        points, for scenes where Mitsuba's own reference is too noisy), VARIANT (llvm_ad_rgb), SEED (1),
#        MI_SAMPLERS ("independent multijitter orthogonal ldsampler"),
#        OUT (output/vs-mitsuba-spp), MITSUBA_ANCHOR (../shared/anchors/mitsuba)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=bench/mitsuba.sh
source "$ROOT/bench/mitsuba.sh"
MAX_SPP="${MAX_SPP:-1024}"; RES="${RES:-160x120}"; REF_SPP="${REF_SPP:-8192}"; SEED="${SEED:-1}"
VARIANT="${VARIANT:-llvm_ad_rgb}"; OUT="${OUT:-$ROOT/output/vs-mitsuba-spp}"; REF="${REF:-mitsuba}"
MI_SAMPLERS="${MI_SAMPLERS-independent multijitter orthogonal ldsampler}"
SCENE="$(realpath "${1:-$ROOT/scenes/cornell.scn}")"
NAME="$(basename "$SCENE" .scn)"; D="$OUT/$NAME"; mkdir -p "$D"
(cd "$ROOT" && cargo build --release -q)
SNELL="$ROOT/target/release/snell"
COUNTS=""; for ((n = 16; n <= MAX_SPP; n *= 2)); do COUNTS="$COUNTS $n"; done

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'), $(nproc) cores; $(date -u +%F)"
echo "scene $NAME, size $RES, seed $SEED, reference: $REF $REF_SPP spp ($([ "$REF" = snell ] && echo "sobol, seed 9999" || echo "$VARIANT, independent sampler"))"
REF_EXR="$D/ref-$REF-$REF_SPP.exr"
if [ -f "$REF_EXR" ]; then :
elif [ "$REF" = snell ]; then
  # snell's own Sobol render with another seed: far less noise than an
  # independent one of the same count (it is the only usable reference
  # where Mitsuba's uniform light choice leaves its own one too noisy).
  snell_pipeline "$SCENE" "$REF_SPP" 9999 ref.exr "$RES" > "$D/ref.toml"
  "$SNELL" run "$D/ref.toml" --headless --fresh --out "$D/ref-snell" >/dev/null
  mv "$D/ref-snell/ref.exr" "$REF_EXR"
else
  "$PY" "$ANCHOR/scn2mi.py" "$SCENE" "$REF_SPP" "$VARIANT" "$REF_EXR" --res "$RES" --seed 9999 >/dev/null
fi

# Mitsuba's samplers round the count up to what their constructions take
# (orthogonal: 16 -> 25; see mi_render). So each Mitsuba image is held
# against snell at the count Mitsuba actually rendered, read from snell's
# progressive curve (convergence.csv has the RMSE after every pass): snell
# renders to the largest count needed.
# Mitsuba renders each count in one pass (--chunk-spp): its default splits
# 1024 spp into four 256-spp passes with other seeds, which would cost its
# low-discrepancy samplers their stratification past 256.
: > "$D/mitsuba.txt"
for n in $COUNTS; do
  for smp in $MI_SAMPLERS; do
    m="$(mi_render "$SCENE" "$n" "$D/mi-$smp-$n.exr" --res "$RES" \
        --seed "$SEED" --ref "$REF_EXR" --sampler "$smp" --chunk-spp "$n")"
    read -r _ rmse count <<< "$m"
    echo "$smp $n $count $rmse" >> "$D/mitsuba.txt"
  done
done
PASSES="$(awk '$3 > m { m = $3 } END { print m }' "$D/mitsuba.txt")"
snell_pipeline "$SCENE" "$PASSES" "$SEED" snell.exr "$RES" > "$D/snell.toml"
"$SNELL" converge "$D/snell.toml" --reference "$REF_EXR" --passes "$PASSES" \
  --variant "sobol:render.sampler=sobol" --variant "sobol-rr5:render.params.rr_depth=5;render.params.rr_scale=1" \
  --out "$D/snell" >/dev/null
# One row per requested count and Mitsuba sampler: the count it rendered,
# its RMSE, snell's at that count (default, and with Mitsuba's roulette), and
# snell's over Mitsuba's. The reference's own noise adds to every RMSE in
# squares and pulls the ratios towards 1 at high counts. The reference is
# an independent render of REF_SPP samples, so its noise² is σ²/REF_SPP;
# Mitsuba's independent sampler at its lowest count n, where RMSE² =
# σ²/n + noise², gives noise² = n·RMSE² / (REF_SPP + n). The starred
# columns are the ratios with it taken out.
echo "RMSE at equal spp (snell read at the count each Mitsuba sampler rendered)"
awk -v ref="$REF_SPP" -v kind="$REF" 'NR == FNR { if (FNR > 1) { split($0, f, ","); r[f[1], f[2]] = f[4] } next }
  { n++; smp[n] = $1; req[n] = $2; act[n] = $3; mi[n] = $4
    if ($1 == "independent" && (!lo || $3 < lo)) { lo = $3; e = $4 } }
  function clean(e) { e = e * e - noise2; return e > 0 ? sqrt(e) : 0 }
  END { noise2 = 0
    if (lo && kind == "mitsuba") {
      noise2 = lo * e * e / (ref + lo)
      printf "reference noise (from the independent sampler at %d spp): RMSE %.4g\n", lo, sqrt(noise2)
    } else print "reference noise: not estimated (a snell reference: the starred columns equal the plain ones)"
    printf "%6s %-12s %7s %10s %10s %10s %7s %9s %9s %9s\n", "spp", "sampler", "actual", "mitsuba", "snell", "snell-rr5", "ratio", "rr5-ratio", "ratio*", "rr5*"
    for (i = 1; i <= n; i++) { s = r["\"sobol\"", act[i]]; q = r["\"sobol-rr5\"", act[i]]; m = clean(mi[i])
      printf "%6d %-12s %7d %10.4g %10.4g %10.4g %7.3f %9.3f %9.3f %9.3f\n", req[i], smp[i], act[i], mi[i], s, q,
        s / mi[i], q / mi[i], (m > 0 ? clean(s) / m : 0), (m > 0 ? clean(q) / m : 0) } }' \
  "$D/snell/convergence.csv" "$D/mitsuba.txt"
echo "(ratio*: the same with the reference noise taken out)"
