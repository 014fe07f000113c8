#!/usr/bin/env bash
# Lockstep throughput, side by side: the in-process reference run (`cosim sim`),
# the three processes over iceoryx2, and the same three processes over Unix
# datagram sockets (same models, same loops, same wait strategy).
#
#   scripts/bench-lockstep.sh [--repeats N] [--config default|tuned|both]
#
# Configurations:
#   default  what `scripts/launch.sh` does out of the box: normal scheduling,
#            no pinning, --wait yield.
#   tuned    SCHED_FIFO 10 for all processes (needs CAP_SYS_NICE; the
#            in-process run too), plant pinned alone on CPU 0 and spinning,
#            controller and actuator sharing CPU 1 with --wait spin:5,yield.
# Each (configuration, scenario, transport) runs N times (default 5),
# interleaved; the table shows the median and the best steps/s.
# steps/s = steps / wall_s of the run's own loop (summary.json; process
# start-up and handshake excluded). Figures, not a test: on a shared 2-core
# machine the default configuration moves with the background load.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BIN="${CARGO_TARGET_DIR:-$ROOT/target}/release"
repeats=5
config=both
while [ $# -gt 0 ]; do
  case "$1" in
    --repeats) repeats="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    -h|--help) sed -n '2,20p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "bench-lockstep.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
case "$config" in
  both) configs=(default tuned) ;;
  default|tuned) configs=("$config") ;;
  *) echo "bench-lockstep.sh: --config default|tuned|both" >&2; exit 2 ;;
esac

(cd "$ROOT" && cargo build --release --quiet -p plant-proc -p ctrl-proc -p hysteresis-proc -p cosim)

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

# "scenario duration": example1 has dt = 1e-4 and its printed noise makes
# most paths diverge after a few seconds, so it runs 2 s (20,000 steps).
cases=("example2 40" "example1 2")

field() { # field NAME FILE -> numeric value of a top-level summary field
  sed -n "s/^  \"$1\": \([-0-9.eE+]*\),\{0,1\}$/\1/p" "$2" | head -1
}
rate() { # rate SUMMARY -> steps/s
  awk -v s="$(field steps "$1")" -v w="$(field wall_s "$1")" 'BEGIN { printf "%.0f", s / w }'
}
p50() { # round-trip p50 [us]
  sed -n '/"round_trip_ns"/,/}/s/^ *"p50": \([0-9]*\),\{0,1\}$/\1/p' "$1" | awk '{ printf "%.1f", $1 / 1000 }'
}
stats() { # stats VALUES... -> "median best"
  printf '%s\n' "$@" | sort -n | awk '{ a[NR] = $1 } END { m = (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2; printf "%.0f %.0f", m, a[NR] }'
}

printf '%-8s %-9s %7s | %-21s | %-21s | %-21s | %s\n' config scenario steps \
  "in-process med/best" "iceoryx2 med/best" "uds med/best" "rtt p50 iox2/uds [us]"
for cfg in "${configs[@]}"; do
  if [ "$cfg" = tuned ]; then
    pre=(chrt -f 10)
    flags=(--fifo 10 --pin 0:1:1 --plant-wait spin --wait spin:5,yield)
  else
    pre=()
    flags=()
  fi
  for c in "${cases[@]}"; do
    read -r scen dur <<<"$c"
    ip=(); ix=(); ud=(); ixr=(); udr=()
    steps=""
    for _ in $(seq "$repeats"); do
      "${pre[@]}" "$BIN/cosim" sim --scenario "$scen" --duration "$dur" --out "$tmp/ip" >/dev/null
      ip+=("$(rate "$tmp/ip/summary.json")")
      "$ROOT/scripts/launch.sh" --no-build --mode lockstep --scenario "$scen" --duration "$dur" --out "$tmp/ix" \
        "${flags[@]}" >/dev/null
      ix+=("$(rate "$tmp/ix/summary.json")"); ixr+=("$(p50 "$tmp/ix/summary.json")")
      "$ROOT/scripts/launch.sh" --no-build --mode lockstep --scenario "$scen" --duration "$dur" --out "$tmp/ud" \
        "${flags[@]}" --transport uds >/dev/null
      ud+=("$(rate "$tmp/ud/summary.json")"); udr+=("$(p50 "$tmp/ud/summary.json")")
      steps="$(field steps "$tmp/ix/summary.json")"
      cmp -s "$tmp/ip/trace.csv" "$tmp/ix/trace.csv" || echo "WARNING: $scen iceoryx2 trace differs from in-process" >&2
      cmp -s "$tmp/ip/trace.csv" "$tmp/ud/trace.csv" || echo "WARNING: $scen uds trace differs from in-process" >&2
    done
    read -r ipm ipb <<<"$(stats "${ip[@]}")"
    read -r ixm ixb <<<"$(stats "${ix[@]}")"
    read -r udm udb <<<"$(stats "${ud[@]}")"
    ixrm="$(printf '%s\n' "${ixr[@]}" | sort -n | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }')"
    udrm="$(printf '%s\n' "${udr[@]}" | sort -n | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }')"
    printf '%-8s %-9s %7s | %9s / %9s | %9s / %9s | %9s / %9s | %s / %s\n' "$cfg" "$scen" "$steps" \
      "$ipm" "$ipb" "$ixm" "$ixb" "$udm" "$udb" "$ixrm" "$udrm"
  done
done
echo "(steps/s; $(nproc) CPUs; load average $(cut -d' ' -f1-3 /proc/loadavg))"
