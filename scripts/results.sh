#!/usr/bin/env bash
# Regenerates every figure and number of docs/RESULTS.md:
#   sim    one sample path (seed 1) of each example, with all figures (cosim sim --plot),
#          and the noise-free run (--noise-scale 0) of example2 and example1-noise0.1;
#   mc     a Monte Carlo over $PATHS paths (seeds 1..=$PATHS) of each (cosim mc);
#   rt     two real-time runs of example2 on this machine (cosim launch --mode realtime):
#          1 kHz for 30 s and 10 kHz (--rate-scale 10) for 20 s; their summary.json is
#          kept in docs/figures/rt-1khz/ and rt-10khz/ (what the sweep marks); and
#          example1-noise0.1 at its own rate (dt = 1e-4: 10 kHz), seeds 1..3, 5 s each;
#   sweep  the latency sweep (cosim sweep) of example2 and example1-noise0.1: constant
#          latency 0..5 dt and i.i.d. loss 0..50 % (no delay), arrival actuation, the
#          two real-time runs of example2 marked;
#   compare the paper's controller against a PD (example2 --compare example2-pd): the
#          example2 sweep's points, SWEEP_PATHS_E2 paths x 40 s, one figure with both;
#   speed  the Monte Carlo speed: cosim mc --scenario example2 --paths 200 --duration 40
#          --threads 2, three times: the median paths/s, and paths per CPU second;
# and copies the figures and data into docs/figures/. Full outputs (traces, SVG
# figures, per-path CSV) stay under $OUT (default runs/results, not committed).
#
#   scripts/results.sh                     # everything (~45 min on this shared 2-core machine)
#   STEPS="sweep" scripts/results.sh       # only the sweep (reuses docs/figures/rt-*)
#   PATHS=100 scripts/results.sh           # a quicker Monte Carlo
#   THREADS=1 scripts/results.sh           # results are identical for any thread count
#
# Sweep sizes: SWEEP_PATHS_E2 (200) paths x 40 s for example2, SWEEP_PATHS_E1 (100)
# paths x SWEEP_DURATION_E1 (20) s for example1-noise0.1 (dt = 1e-4: ten times the
# steps per second of example2). SWEEP_SCENARIOS ("example2 example1-noise0.1") picks
# which of the two the sweep step runs.
set -euo pipefail
cd "$(dirname "$0")/.."
PATHS=${PATHS:-1000}
SEED=${SEED:-1}
OUT=${OUT:-runs/results}
STEPS=${STEPS:-sim mc rt sweep compare speed}
SWEEP_PATHS_E2=${SWEEP_PATHS_E2:-200}
SWEEP_PATHS_E1=${SWEEP_PATHS_E1:-100}
SWEEP_DURATION_E1=${SWEEP_DURATION_E1:-20}
SWEEP_SCENARIOS=${SWEEP_SCENARIOS:-example2 example1-noise0.1}
FIG=docs/figures
THREAD_ARGS=()
if [ -n "${THREADS:-}" ]; then THREAD_ARGS=(--threads "$THREADS"); fi
step() { [[ " $STEPS " == *" $1 "* ]]; }

cargo build --release --workspace --bins
B=target/release/cosim
mkdir -p "$OUT" "$FIG"
load() { cut -d' ' -f1-3 /proc/loadavg; }

# Sample paths: the paper's figures (Example 1 with the printed noise diverges
# on most seeds, so the noise-0.1 variant is the one shown in full).
if step sim; then
  for sc in example2 example1-noise0.1 example1; do
    "$B" sim --scenario "$sc" --seed "$SEED" --out "$OUT/$sc" --plot || [ $? -eq 3 ]   # 3 = diverged
    rm -rf "${FIG:?}/$sc" && mkdir -p "$FIG/$sc"
    cp "$OUT/$sc"/*.png "$OUT/$sc/summary.json" "$FIG/$sc/"
  done
  for sc in example2 example1-noise0.1; do
    "$B" sim --scenario "$sc" --seed "$SEED" --noise-scale 0 --out "$OUT/$sc-noise0"
    cp "$OUT/$sc-noise0/summary.json" "$FIG/$sc/summary-noise0.json"
  done
fi

# Monte Carlo.
if step mc; then
  for sc in example2 example1-noise0.1 example1; do
    echo "mc $sc: load before $(load)"
    "$B" mc --scenario "$sc" --paths "$PATHS" --seed "$SEED" "${THREAD_ARGS[@]}" --out "$OUT/mc-$sc"
    rm -rf "${FIG:?}/mc-$sc" && mkdir -p "$FIG/mc-$sc"
    cp "$OUT/mc-$sc"/{mc.png,mc.svg,mc.json,mc_timecourse.csv,mc_timing.json} "$FIG/mc-$sc/"
  done
fi

# Real-time runs on this machine: the measured latencies the sweep marks.
if step rt; then
  for run in "1khz 1 30" "10khz 10 20"; do
    read -r name scale secs <<<"$run"
    echo "real time $name: load before $(load)"
    "$B" launch --mode realtime --scenario example2 --rate-scale "$scale" --duration "$secs" \
      --no-status --out "$OUT/rt-$name" || [ $? -eq 3 ]
    rm -rf "${FIG:?}/rt-$name" && mkdir -p "$FIG/rt-$name"
    cp "$OUT/rt-$name/summary.json" "$FIG/rt-$name/"
    echo "real time $name: load after $(load)"
  done
  for seed in 1 2 3; do
    name=rt-example1-noise0.1-seed$seed
    echo "real time $name: load before $(load)"
    "$B" launch --mode realtime --scenario example1-noise0.1 --seed "$seed" --duration 5 \
      --no-status --out "$OUT/$name" || [ $? -eq 3 ]
    rm -rf "${FIG:?}/$name" && mkdir -p "$FIG/$name"
    cp "$OUT/$name/summary.json" "$FIG/$name/"
  done
fi

# The latency sweep: --latency const:k·dt for k in 0..5 and none,loss:P.
if step sweep; then
  # Latencies in periods: example2's boundary lies between 1.75 and 2.5 dt,
  # example1-noise0.1 changes its mind below one period (finer there).
  E2_K="0 0.25 0.5 0.75 1 1.25 1.5 1.75 2 2.25 2.5 3 4 5"
  E1_K="0 0.1 0.2 0.25 0.3 0.4 0.5 0.6 0.7 0.75 0.8 0.9 1 1.5 2 3 4 5"
  for spec in "example2 1000 $SWEEP_PATHS_E2 40 E2_K" "example1-noise0.1 100 $SWEEP_PATHS_E1 $SWEEP_DURATION_E1 E1_K"; do
    read -r sc dt_us paths secs klist <<<"$spec"
    [[ " $SWEEP_SCENARIOS " == *" $sc "* ]] || continue
    args=()
    for k in ${!klist}; do
      args+=(--latency "const:$(awk "BEGIN { print $k * $dt_us }")us")
    done
    for p in 0.01 0.02 0.05 0.1 0.2 0.3 0.4 0.5; do
      args+=(--latency "none,loss:$p")
    done
    echo "sweep $sc: load before $(load)"
    "$B" sweep --scenario "$sc" --paths "$paths" --duration "$secs" --seed "$SEED" \
      "${THREAD_ARGS[@]}" "${args[@]}" \
      --measured "$FIG/rt-1khz" --measured "$FIG/rt-10khz" --out "$OUT/sweep-$sc"
    echo "sweep $sc: load after $(load)"
    rm -rf "${FIG:?}/sweep-$sc" && mkdir -p "$FIG/sweep-$sc"
    cp "$OUT/sweep-$sc"/{sweep.json,sweep_timing.json,sweep.png,sweep.svg} "$FIG/sweep-$sc/"
  done
fi

# The paper's controller against a PD tuned for the same plant, at the
# example2 sweep's points (docs/RESULTS.md, "against a plain PD").
if step compare; then
  args=()
  for k in 0 0.25 0.5 0.75 1 1.25 1.5 1.75 2 2.25 2.5 3 4 5; do
    args+=(--latency "const:$(awk "BEGIN { print $k * 1000 }")us")
  done
  for p in 0.01 0.02 0.05 0.1 0.2 0.3 0.4 0.5; do
    args+=(--latency "none,loss:$p")
  done
  echo "compare: load before $(load)"
  "$B" sweep --scenario example2 --compare example2-pd --paths "$SWEEP_PATHS_E2" --duration 40 \
    --seed "$SEED" "${THREAD_ARGS[@]}" "${args[@]}" --out "$OUT/compare"
  echo "compare: load after $(load)"
  rm -rf "${FIG:?}/compare-example2-pd" && mkdir -p "$FIG/compare-example2-pd"
  cp "$OUT/compare"/compare.{png,svg} "$FIG/compare-example2-pd/"
  cp "$OUT/compare/sweep.json" "$FIG/compare-example2-pd/sweep-example2.json"
  cp "$OUT/compare/compare/sweep.json" "$FIG/compare-example2-pd/sweep-pd.json"
fi

# Monte Carlo speed: median paths/s of three identical runs, and paths per
# CPU second (user + sys: what an idle core would give, whatever the load).
if step speed; then
  rates=()
  cpu=()
  for i in 1 2 3; do
    echo "speed run $i: load before $(load)"
    /usr/bin/time -f "%U %S" -o "$OUT/speed-$i.cpu" \
      "$B" mc --scenario example2 --paths 200 --duration 40 --threads 2 --quiet --out "$OUT/speed-$i" >/dev/null
    rates+=("$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["paths_per_s"])' \
      "$OUT/speed-$i/mc_timing.json")")
    cpu+=("$(awk '{ printf "%.1f", 200 / ($1 + $2) }' "$OUT/speed-$i.cpu")")
  done
  echo "Monte Carlo speed (example2, 200 paths x 40 s, 2 threads), paths/s: ${rates[*]}"
  echo "median: $(printf '%s\n' "${rates[@]}" | sort -g | sed -n 2p); paths per CPU second: ${cpu[*]}; load now $(load)"
fi
echo "figures in $FIG, full outputs in $OUT"
