#!/usr/bin/env bash
# Regenerates every figure and number of docs/RESULTS.md:
#   1. one sample path (seed 1) of each example, with all figures (cosim sim --plot);
#   2. a Monte Carlo over $PATHS paths (seeds 1..=$PATHS) of each (cosim mc);
#   3. copies the PNGs (and the Monte Carlo SVG/JSON/CSV) into docs/figures/.
# Full outputs (traces, SVGs) stay under $OUT (default runs/results, not committed).
#
#   scripts/results.sh                 # 1,000 paths each, full 40 s runs (~22 min on 2 shared cores)
#   PATHS=100 scripts/results.sh       # quicker
#   THREADS=1 scripts/results.sh       # results are identical for any thread count
set -euo pipefail
cd "$(dirname "$0")/.."
PATHS=${PATHS:-1000}
SEED=${SEED:-1}
OUT=${OUT:-runs/results}
FIG=docs/figures
THREAD_ARGS=()
if [ -n "${THREADS:-}" ]; then THREAD_ARGS=(--threads "$THREADS"); fi

cargo build --release -p cosim
B=target/release/cosim
mkdir -p "$OUT" "$FIG"

# Sample paths: the paper's figures (Example 1 with the printed noise diverges
# on most seeds, so the noise-0.1 variant is the one shown in full).
for sc in example2 example1-noise0.1 example1; do
  "$B" sim --scenario "$sc" --seed "$SEED" --out "$OUT/$sc" --plot || true   # exit 3 = diverged
  rm -rf "${FIG:?}/$sc" && mkdir -p "$FIG/$sc"
  cp "$OUT/$sc"/*.png "$OUT/$sc/summary.json" "$FIG/$sc/"
done

# Monte Carlo.
for sc in example2 example1-noise0.1 example1; do
  "$B" mc --scenario "$sc" --paths "$PATHS" --seed "$SEED" "${THREAD_ARGS[@]}" --out "$OUT/mc-$sc"
  rm -rf "${FIG:?}/mc-$sc" && mkdir -p "$FIG/mc-$sc"
  cp "$OUT/mc-$sc"/{mc.png,mc.svg,mc.json,mc_timecourse.csv,mc_timing.json} "$FIG/mc-$sc/"
done
echo "figures in $FIG, full outputs in $OUT"
