#!/usr/bin/env bash
# Start the three-process co-simulation (plant-proc, ctrl-proc, hysteresis-proc)
# wired over iceoryx2, wait for it, and print the summary.
#
#   scripts/launch.sh [--scenario NAME|PATH] [--mode realtime|lockstep] [--seed N]
#                     [--duration S] [--noise-scale S] [--switching SPEC]
#                     [--out DIR] [--domain NAME]
#                     [--wait STRATEGY] [--timeout S] [--transport iceoryx2|uds]
#                     [--pin P:C:A] [--plant-wait STRATEGY] [--fifo PRIO]
#                     [--rate-scale S] [--spin-us US] [--grace S] [--no-mlockall]
#                     [--plot] [--no-build]
#
# Same flags and meanings as `cosim sim`. Defaults: example2, realtime, a
# domain unique to this launch, out = runs/<scenario>-seed<seed>-<mode>.
# --mode realtime (default): the plant ticks every dt of wall time (wall
# period dt / --rate-scale), a late u_k is a counted deadline miss; prints the
# latency/jitter table and writes DIR/*.hgrm. --mode lockstep: deterministic,
# as fast as possible. --spin-us: the plant sleeps until this long before each
# tick, then spins; --grace: seconds of silence after which the plant names
# the silent peer and stops.
# --pin P:C:A pins plant, controller, actuator to CPU lists P, C, A
# (e.g. 0:1:1); --wait and --transport are passed to all three,
# --plant-wait overrides --wait for the plant (e.g. `spin` when it is pinned
# alone on a CPU). --fifo PRIO runs all three SCHED_FIFO (each process warns
# and carries on where not permitted); mlockall is on in realtime unless
# --no-mlockall.
#
# --plot draws the run's figures at the end (`cosim plot DIR`: SVG + PNG in
# the run folder, diverged runs included).
#
# Builds the release binaries first (a no-op when they are fresh; skipped
# with --no-build or when cargo is absent). If one process fails, the others
# get the peer timeout to notice and exit on their own, then SIGTERM. The exit
# code is the first failure's (3 = the run diverged, 130 = interrupted, 1 =
# error; 128+N = a process died of signal N), 0 when all three succeed.
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
BIN="$TARGET_DIR/release"

usage() {
  sed -n '2,33p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
}

die() {
  echo "launch.sh: $*" >&2
  exit 2
}

scenario="example2"
mode="realtime"
domain=""
timeout="3"
build=1
plot=0
common=()   # flags given to all three processes
out=""
pin=""
plant_wait=""
fifo=""
wait_s=""

need() { [ $# -ge 2 ] || die "$1 needs a value (see --help)"; }

while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) need "$@"; scenario="$2"; shift 2 ;;
    --mode) need "$@"; mode="$2"; shift 2 ;;
    --wait) need "$@"; wait_s="$2"; shift 2 ;;
    --seed|--duration|--noise-scale|--switching|--transport|--rate-scale|--spin-us|--grace|--wake-ahead-us)
      need "$@"; common+=("$1" "$2"); shift 2 ;;
    --timeout) need "$@"; timeout="$2"; shift 2 ;;
    --out) need "$@"; out="$2"; shift 2 ;;
    --domain) need "$@"; domain="$2"; shift 2 ;;
    --pin) need "$@"; pin="$2"; shift 2 ;;
    --plant-wait) need "$@"; plant_wait="$2"; shift 2 ;;
    --fifo) need "$@"; fifo="$2"; shift 2 ;;
    --no-mlockall) common+=("$1"); shift ;;
    --no-build) build=0; shift ;;
    --plot) plot=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) die "unknown argument \`$1\` (see --help)" ;;
  esac
done

case "$mode" in
  realtime|lockstep) ;;
  *) die "--mode $mode: expected realtime or lockstep" ;;
esac
generated=0
if [ -z "$domain" ]; then
  domain="run-$$-$(date +%s%N)"
  generated=1
fi

if [ "$build" = 1 ] && command -v cargo >/dev/null 2>&1; then
  pkgs=(-p plant-proc -p ctrl-proc -p hysteresis-proc)
  [ "$plot" = 1 ] && pkgs+=(-p cosim)
  (cd "$ROOT" && cargo build --release --quiet "${pkgs[@]}") \
    || die "cargo build failed"
fi
bins=(plant-proc ctrl-proc hysteresis-proc)
[ "$plot" = 1 ] && bins+=(cosim)
for b in "${bins[@]}"; do
  [ -x "$BIN/$b" ] || die "missing $BIN/$b (run: cargo build --release)"
done

common+=(--scenario "$scenario" --mode "$mode" --domain "$domain" --timeout "$timeout")
# Real-time default waits (measured, see BENCHMARKS.md): the controller and
# the actuator block on events (a spinning or yielding peer steals the CPU
# the plant's timer needs); the plant yields while it awaits u_k.
if [ "$mode" = realtime ] && [ -z "$wait_s" ]; then
  wait_s="block"
  [ -n "$plant_wait" ] || plant_wait="yield"
fi
plant_extra=()
[ -n "$out" ] && plant_extra=(--out "$out")
peer_wait=()
[ -n "$wait_s" ] && peer_wait=(--wait "$wait_s")
[ -n "$plant_wait" ] || plant_wait="$wait_s"
[ -n "$plant_wait" ] && plant_extra+=(--wait "$plant_wait")
pre=()
[ -n "$fifo" ] && common+=(--fifo "$fifo")
# A process that waits with `block` needs its publisher to notify events.
case "$wait_s,$plant_wait" in
  *block*) common+=(--events) ;;
esac
pin_plant=(); pin_ctrl=(); pin_act=()
if [ -n "$pin" ]; then
  IFS=: read -r p_cpu c_cpu a_cpu <<<"$pin"
  [ -n "$p_cpu" ] && [ -n "$c_cpu" ] && [ -n "$a_cpu" ] || die "--pin expects P:C:A, e.g. 0:1:1"
  pin_plant=(--cpu "$p_cpu"); pin_ctrl=(--cpu "$c_cpu"); pin_act=(--cpu "$a_cpu")
fi

names=(plant-proc ctrl-proc hysteresis-proc)
pids=()
codes=()

stop_all() {
  local sig="$1" i
  for i in 0 1 2; do
    if [ -z "${codes[$i]:-}" ] && [ -n "${pids[$i]:-}" ]; then
      kill "-$sig" "${pids[$i]}" 2>/dev/null || true
    fi
  done
}

interrupted=0
on_signal() {
  interrupted=1
  stop_all TERM
}
trap on_signal INT TERM

"${pre[@]}" "$BIN/ctrl-proc" "${common[@]}" "${peer_wait[@]}" "${pin_ctrl[@]}" &
pids[1]=$!
"${pre[@]}" "$BIN/hysteresis-proc" "${common[@]}" "${peer_wait[@]}" "${pin_act[@]}" &
pids[2]=$!
plant_log=""
if [ "$plot" = 1 ]; then
  # the plant names its output folder on stdout ("wrote DIR/trace.csv ...")
  plant_log=$(mktemp)
  "${pre[@]}" "$BIN/plant-proc" "${common[@]}" "${plant_extra[@]}" "${pin_plant[@]}" > >(tee "$plant_log") &
else
  "${pre[@]}" "$BIN/plant-proc" "${common[@]}" "${plant_extra[@]}" "${pin_plant[@]}" &
fi
pids[0]=$!

first_fail=""
fail_time=""
termed=0
# Grace period for the survivors to notice a failed peer on their own.
grace_ms=$(awk -v t="$timeout" 'BEGIN { printf "%d", (t + 2) * 1000 }')

now_ms() { date +%s%3N; }

while :; do
  running=0
  for i in 0 1 2; do
    [ -n "${codes[$i]:-}" ] && continue
    if kill -0 "${pids[$i]}" 2>/dev/null && \
       ! grep -q '^State:.*Z' "/proc/${pids[$i]}/status" 2>/dev/null; then
      running=$((running + 1))
      continue
    fi
    wait "${pids[$i]}"
    codes[$i]=$?
    if [ "${codes[$i]}" != 0 ] && [ -z "$first_fail" ]; then
      first_fail="${codes[$i]}"
      fail_time=$(now_ms)
      if [ "${codes[$i]}" -gt 128 ] && [ "${codes[$i]}" != 130 ]; then
        echo "launch.sh: ${names[$i]} died of signal $(( ${codes[$i]} - 128 ))" >&2
      fi
    fi
  done
  [ "$running" = 0 ] && break
  if [ -n "$fail_time" ] && [ "$termed" = 0 ] && [ $(( $(now_ms) - fail_time )) -gt "$grace_ms" ]; then
    echo "launch.sh: stopping the remaining processes" >&2
    stop_all TERM
    termed=1
    fail_time=$(now_ms)
  elif [ "$termed" = 1 ] && [ $(( $(now_ms) - fail_time )) -gt 3000 ]; then
    stop_all KILL
    termed=2
  fi
  sleep 0.05
done

# iceoryx2 keeps a 16-byte management segment per domain after the last
# process left; a domain made for this launch is never reused, so drop it.
if [ "$generated" = 1 ]; then
  rm -f /dev/shm/cosim_"${domain}"_* 2>/dev/null || true
fi

if [ "$plot" = 1 ] && [ "$interrupted" = 0 ]; then
  sleep 0.1  # let tee finish
  run_dir=$(sed -n 's|^wrote \(.*\)/trace\.csv and summary\.json$|\1|p' "$plant_log" | tail -n 1)
  rm -f "$plant_log"
  if [ -n "$run_dir" ] && [ -f "$run_dir/trace.csv" ]; then
    "$BIN/cosim" plot "$run_dir" || echo "launch.sh: plotting $run_dir failed" >&2
  else
    echo "launch.sh: --plot: the plant wrote no trace to plot" >&2
  fi
fi

if [ "$interrupted" = 1 ]; then
  echo "launch.sh: interrupted" >&2
  exit 130
fi
if [ -n "$first_fail" ]; then
  echo "launch.sh: failed (exit codes: plant-proc ${codes[0]}, ctrl-proc ${codes[1]}, hysteresis-proc ${codes[2]})" >&2
  exit "$first_fail"
fi
exit 0
