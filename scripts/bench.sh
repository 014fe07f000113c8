#!/usr/bin/env bash
# The latency benchmark (figures, not a test), side by side in one run, under
# random switching (mean dwell 50 ms, --switching random:0.05):
#
#   scripts/bench.sh [--seconds S] [--out DIR] [--no-build]
#
#   iceoryx2-1khz   three processes over iceoryx2, real time, example2 (dt 1e-3)
#   uds-1khz        the same over Unix datagram sockets
#   *-1khz-wake100  the same two with the low-latency peer wait
#                   (--wait yield --wake-ahead-us 100); extra keys
#   *-10khz-pinned  10 kHz with the plant alone on CPU 0 never sleeping and
#                   the peers yield-polling on CPU 1; extra keys
#   timer-1khz      timer-only loop (timer-floor), no IPC: the wake-up floor
#   iceoryx2-10khz  example2 at --rate-scale 10 (100 µs wall per step) over
#                   iceoryx2, real time (see below for why not example1)
#   uds-10khz       the same over Unix datagram sockets
#   timer-10khz     timer-only loop at 10 kHz
#   lockstep-iceoryx2, lockstep-uds   lockstep maximum rate (example2)
#   in-process      `cosim sim` (example2), the same models in one loop
#
# Each real-time run lasts S seconds (default 30). Defaults of launch.sh
# otherwise (wait strategies, --spin-us, mlockall, no pinning, SCHED_OTHER).
# Writes DIR/bench.json (keyed by configuration: loop_latency_ns and
# tick_lateness_ns as {p50,p99,p999,max} where they apply, miss_rate,
# steps_per_s), every run's folder (summary.json, *.hgrm) under DIR, prints
# the table and writes it to BENCHMARKS.md with the machine, the command, the
# date and the targets. Default DIR: runs/bench-<date>.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BIN="${CARGO_TARGET_DIR:-$ROOT/target}/release"
seconds=30
out=""
build=1
cmdline="scripts/bench.sh $*"
die() { echo "bench.sh: $*" >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) [ $# -ge 2 ] || die "--seconds needs a value"; seconds="$2"; shift 2 ;;
    --out) [ $# -ge 2 ] || die "--out needs a value"; out="$2"; shift 2 ;;
    --no-build) build=0; shift ;;
    -h|--help) sed -n '2,24p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown argument \`$1\` (see --help)" ;;
  esac
done
awk -v s="$seconds" 'BEGIN { exit !(s + 0 > 0) }' || die "--seconds $seconds: expected a positive number"
command -v jq >/dev/null 2>&1 || die "needs jq"
[ -n "$out" ] || out="$ROOT/runs/bench-$(date +%Y%m%d-%H%M%S)"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
cd "$ROOT"

if [ "$build" = 1 ]; then
  cargo build --release --quiet -p plant-proc -p ctrl-proc -p hysteresis-proc -p cosim \
    || die "cargo build failed"
fi

sw=(--switching random:0.05)
# The plant's default --spin-us (shared_types::ipc::DEFAULT_SPIN_US), used for
# the timer-only floor too so that both wake up the same way.
spin=0
log="$out/bench.log"
: >"$log"
echo "bench.sh: $seconds s per real-time run; folders and logs in $out" >&2
load_before="$(cut -d' ' -f1-3 /proc/loadavg)"

rt() { # rt KEY SCENARIO SIM_SECONDS [launch flags...] (a --spin-us among them overrides $spin)
  local key="$1" scen="$2" dur="$3"; shift 3
  local sp=(--spin-us "$spin")
  case " $* " in *" --spin-us "*) sp=() ;; esac
  echo "bench.sh: $key" >&2
  scripts/launch.sh --no-build --mode realtime --scenario "$scen" --duration "$dur" \
    "${sp[@]}" "${sw[@]}" --out "$out/$key" "$@" >>"$log" 2>&1 \
    || echo "bench.sh: WARNING: $key exited non-zero (see $log)" >&2
}
timer() { # timer KEY RATE
  echo "bench.sh: $1" >&2
  "$BIN/timer-floor" --rate "$2" --seconds "$seconds" --spin-us "$spin" --json "$out/$1.json" >>"$log" 2>&1
}
lockstep() { # lockstep KEY [launch flags...]
  local key="$1"; shift
  echo "bench.sh: $key" >&2
  scripts/launch.sh --no-build --mode lockstep --scenario example2 --duration 40 \
    "${sw[@]}" --out "$out/$key" "$@" >>"$log" 2>&1 \
    || echo "bench.sh: WARNING: $key exited non-zero (see $log)" >&2
}

# 10 kHz: example2 at --rate-scale 10 (dt = 1e-3 of simulated time every
# 100 µs of wall time). Example 1 (dt = 1e-4, even example1-noise0.1) leaves
# its divergence bound within a few dozen steps once inputs are held after
# deadline misses, which ends the run before it measured anything.
sim10=$(awk -v s="$seconds" 'BEGIN { print s * 10 }')
r10=(--rate-scale 10)
rt iceoryx2-1khz example2 "$seconds"
rt uds-1khz example2 "$seconds" --transport uds
# Low-latency variant: peers yield-poll, but only from 100 µs before the next
# sample is due (they sleep through the rest of the period).
rt iceoryx2-1khz-wake100 example2 "$seconds" --wait yield --wake-ahead-us 100
rt uds-1khz-wake100 example2 "$seconds" --transport uds --wait yield --wake-ahead-us 100
timer timer-1khz 1000
rt iceoryx2-10khz example2 "$sim10" "${r10[@]}"
rt uds-10khz example2 "$sim10" "${r10[@]}" --transport uds
# Pinned variant at 10 kHz: the plant alone on CPU 0, never sleeping (spin
# longer than the period), controller and actuator yield-polling on CPU 1.
rt iceoryx2-10khz-pinned example2 "$sim10" "${r10[@]}" --pin 0:1:1 --spin-us 100000 --plant-wait yield --wait yield
rt uds-10khz-pinned example2 "$sim10" "${r10[@]}" --transport uds --pin 0:1:1 --spin-us 100000 --plant-wait yield --wait yield
timer timer-10khz 10000
lockstep lockstep-iceoryx2
lockstep lockstep-uds --transport uds
echo "bench.sh: in-process" >&2
"$BIN/cosim" sim --scenario example2 --duration 40 "${sw[@]}" --out "$out/in-process" >>"$log" 2>&1

q4='{p50, p99, p999, max}'
{
  echo '{'
  first=1
  for key in iceoryx2-1khz uds-1khz iceoryx2-1khz-wake100 uds-1khz-wake100 iceoryx2-10khz uds-10khz \
             iceoryx2-10khz-pinned uds-10khz-pinned; do
    f="$out/$key/summary.json"
    [ -f "$f" ] || continue
    [ $first = 1 ] || echo ','
    first=0
    printf '"%s": ' "$key"
    jq -c "{loop_latency_ns: (.latency.loop_latency_ns | $q4),
            loop_latency_co_ns: (.latency.loop_latency_co_ns | $q4),
            tick_lateness_ns: (.latency.tick_lateness_ns | $q4),
            miss_rate, deadline_misses, steps, steps_per_s: (.steps / .wall_s),
            real_time_factor, ended_by}" "$f"
  done
  for key in timer-1khz timer-10khz; do
    f="$out/$key.json"
    [ -f "$f" ] || continue
    echo ','
    printf '"%s": ' "$key"
    jq -c "{tick_lateness_ns: (.tick_lateness_ns | $q4), miss_rate,
            steps_per_s: .rate_hz, spin_us}" "$f"
  done
  for key in lockstep-iceoryx2 lockstep-uds in-process; do
    f="$out/$key/summary.json"
    [ -f "$f" ] || continue
    echo ','
    printf '"%s": ' "$key"
    jq -c '{miss_rate: null, steps, steps_per_s: (.steps / .wall_s),
            round_trip_ns: (if .round_trip_ns then (.round_trip_ns | {p50, p99, p999, max}) else null end)}' "$f"
  done
  echo '}'
} | jq . >"$out/bench.json"

# --- table -----------------------------------------------------------------
us() { jq -r "$1 // empty | . / 1000 | . * 10 | round / 10" "$out/bench.json"; }
row() { # row KEY
  local k="$1"
  printf '| %-21s | %8s | %8s | %8s | %9s | %8s | %8s | %8s | %9s | %9s | %10s | %-18s |\n' "$k" \
    "$(us ".\"$k\".loop_latency_ns.p50")" "$(us ".\"$k\".loop_latency_ns.p99")" \
    "$(us ".\"$k\".loop_latency_ns.p999")" "$(us ".\"$k\".loop_latency_ns.max")" \
    "$(us ".\"$k\".tick_lateness_ns.p50")" "$(us ".\"$k\".tick_lateness_ns.p99")" \
    "$(us ".\"$k\".tick_lateness_ns.p999")" "$(us ".\"$k\".tick_lateness_ns.max")" \
    "$(jq -r ".\"$k\".miss_rate // \"-\" | if type == \"number\" then (. * 1e6 | round / 1e6) else . end" "$out/bench.json")" \
    "$(jq -r ".\"$k\".steps_per_s // empty | round" "$out/bench.json")" \
    "$(jq -r ".\"$k\" | if .ended_by == null then \"\" else \"\\(.ended_by) (\\(.steps) steps)\" end" "$out/bench.json")"
}
table="$(
  echo '| configuration         | loop p50 | loop p99 | p99.9    | loop max  | tick p50 | tick p99 | p99.9    | tick max  | miss rate | steps/s    | run                |'
  echo '|-----------------------|---------:|---------:|---------:|----------:|---------:|---------:|---------:|----------:|----------:|-----------:|--------------------|'
  for k in iceoryx2-1khz uds-1khz iceoryx2-1khz-wake100 uds-1khz-wake100 timer-1khz \
           iceoryx2-10khz uds-10khz iceoryx2-10khz-pinned uds-10khz-pinned timer-10khz \
           lockstep-iceoryx2 lockstep-uds in-process; do
    row "$k"
  done
)"

ratio() { jq -r "($1) as \$a | ($2) as \$b | if (\$a and \$b and \$b > 0) then (\$a / \$b * 100 | round / 100) else \"n/a\" end" "$out/bench.json"; }
r_p50_1k="$(ratio '."iceoryx2-1khz".loop_latency_ns.p50' '."uds-1khz".loop_latency_ns.p50')"
r_p50_10k="$(ratio '."iceoryx2-10khz".loop_latency_ns.p50' '."uds-10khz".loop_latency_ns.p50')"
r_p50_wake="$(ratio '."iceoryx2-1khz-wake100".loop_latency_ns.p50' '."uds-1khz-wake100".loop_latency_ns.p50')"
r_p50_pin="$(ratio '."iceoryx2-10khz-pinned".loop_latency_ns.p50' '."uds-10khz-pinned".loop_latency_ns.p50')"
miss10kp="$(jq -r '."iceoryx2-10khz-pinned".miss_rate // "n/a"' "$out/bench.json")"
r_tick_1k="$(ratio '."iceoryx2-1khz".tick_lateness_ns.p99' '."timer-1khz".tick_lateness_ns.p99')"
r_tick_10k="$(ratio '."iceoryx2-10khz".tick_lateness_ns.p99' '."timer-10khz".tick_lateness_ns.p99')"
miss10k="$(jq -r '."iceoryx2-10khz".miss_rate // "n/a"' "$out/bench.json")"
verdict() { # verdict VALUE LIMIT
  awk -v v="$1" -v l="$2" 'BEGIN { if (v == "n/a") print "n/a"; else if (v + 0 <= l + 0) print "met"; else printf "MISSED (%.2fx the limit)\n", v / l }'
}
targets="$(
  echo '| target | measured | verdict |'
  echo '|---|---:|---|'
  echo "| iceoryx2 loop p50 ≤ 0.6 × UDS p50 (1 kHz) | ${r_p50_1k} × | $(verdict "$r_p50_1k" 0.6) |"
  echo "| iceoryx2 loop p50 ≤ 0.6 × UDS p50 (10 kHz) | ${r_p50_10k} × | $(verdict "$r_p50_10k" 0.6) |"
  echo "| iceoryx2 loop p50 ≤ 0.6 × UDS p50 (1 kHz, --wait yield --wake-ahead-us 100) | ${r_p50_wake} × | $(verdict "$r_p50_wake" 0.6) |"
  echo "| tick lateness p99 ≤ 1.5 × timer floor p99 (1 kHz) | ${r_tick_1k} × | $(verdict "$r_tick_1k" 1.5) |"
  echo "| tick lateness p99 ≤ 1.5 × timer floor p99 (10 kHz) | ${r_tick_10k} × | $(verdict "$r_tick_10k" 1.5) |"
  echo "| iceoryx2 loop p50 ≤ 0.6 × UDS p50 (10 kHz, pinned variant) | ${r_p50_pin} × | $(verdict "$r_p50_pin" 0.6) |"
  echo "| 10 kHz deadline-miss rate ≤ 1e-4 (iceoryx2, pinned variant) | ${miss10kp} | $(verdict "$miss10kp" 0.0001) |"
  echo "| 10 kHz deadline-miss rate ≤ 1e-4 (iceoryx2) | ${miss10k} | $(verdict "$miss10k" 0.0001) |"
)"

# Hand-written analysis below the marker line of BENCHMARKS.md is kept.
marker='<!-- notes: kept by scripts/bench.sh -->'
notes=""
if [ -f "$ROOT/BENCHMARKS.md" ] && grep -qF "$marker" "$ROOT/BENCHMARKS.md"; then
  notes="$(awk -v m="$marker" 'found { print } $0 == m { found = 1 }' "$ROOT/BENCHMARKS.md")"
fi

cpu="$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1)"
machine="$(nproc) CPUs, ${cpu:-unknown CPU}, Linux $(uname -r)"
load_after="$(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "$table"
echo
echo "$targets"
echo "(µs; miss rate = deadline misses / steps; steps/s of the run's own loop; $machine; load average before $load_before, after $load_after)"

{
  echo "# Benchmarks"
  echo
  echo "Real-time loop latency and jitter of the three-process co-simulation under"
  echo "random switching (mean dwell 50 ms), with the Unix-socket baseline, the"
  echo "machine's timer-only wake-up floor, and the lockstep maximum rate."
  echo
  echo "- Command: \`$cmdline\` ($seconds s per real-time run)"
  echo "- Date: $(date -u '+%Y-%m-%d %H:%M UTC')"
  echo "- Machine: $machine"
  echo "- Load average before / after: $load_before / $load_after"
  echo "- Raw figures: \`bench.json\` and every run's \`summary.json\` and \`*.hgrm\` in the output folder"
  echo
  echo "Loop latency = x_k published → u_k received by the plant (each hop and"
  echo "compute time are in each run's summary.json); tick lateness = actual −"
  echo "scheduled wake of the plant's tick; all in µs. A miss is a u_k that did not"
  echo "arrive before tick k+1 (the plant held u_{k−1}); for the timer loop, a"
  echo "wake-up later than one whole period."
  echo
  echo "$table"
  echo
  echo "## Targets (ratios from this run)"
  echo
  echo "$targets"
  echo
  echo "$marker"
  if [ -n "$notes" ]; then echo "$notes"; fi
} >"$ROOT/BENCHMARKS.md"
echo "wrote $out/bench.json and BENCHMARKS.md" >&2
