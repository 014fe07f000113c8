#!/usr/bin/env bash
# Real time across a network link, beside the one-host transports: R
# interleaved rounds of one real-time run per row, each example2 at 1 kHz
# for S seconds (seed 2), all processes on CPU C at the default priorities:
#
#   iceoryx2     the three on one host (the default transport)
#   uds          Unix datagram sockets
#   zenoh        zenoh over loopback (`--transport zenoh`)
#   zenoh-veth   the controller in a network namespace of its own, joined to
#                the simulation side's by a veth pair: `cosim launch
#                --remote ctrl` in one, the ctrl-proc line it prints in the
#                other, as README "Hardware in the loop" gives them
#   zenoh-netem  the same with `tc netem delay 200us 50us` on the simulation
#                side's end of the pair (left out, with the reason, where the
#                kernel has no netem)
#
#   scripts/hil-bench.sh [--seconds S] [--rounds R] [--cpu C] [--out DIR] [--no-build]
#
# Prints, per row, the medians over the rounds of the loop latency's p50,
# p99, p99.9 and max and of the miss rate, from each run's summary.json
# (DIR/ROW-ROUND, default DIR runs/hil-bench-<unix seconds>). Needs root
# (network namespaces, SCHED_FIFO), iproute2 and jq; the namespaces it
# makes are removed on exit. C defaults to 1. Exit 0 when every run
# completed, 1 otherwise or on bad input.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
SECONDS_PER_RUN=15
ROUNDS=3
CPU=1
OUT="runs/hil-bench-$(date +%s)"
BUILD=1
while [ "$#" -gt 0 ]; do
  case "$1" in
    --seconds) SECONDS_PER_RUN="$2"; shift 2 ;;
    --rounds) ROUNDS="$2"; shift 2 ;;
    --cpu) CPU="$2"; shift 2 ;;
    *) common_arg "$@"; shift "$TOOK" ;;
  esac
done
[ "$(id -u)" = 0 ] || { echo "hil-bench.sh: needs root (network namespaces, SCHED_FIFO)" >&2; exit 1; }
for tool in ip jq; do
  command -v "$tool" >/dev/null 2>&1 || { echo "hil-bench.sh: '$tool' not found (Debian: apt-get install iproute2 jq)" >&2; exit 1; }
done
build_bins cosim plant-proc ctrl-proc hysteresis-proc
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"

# The two namespaces and the veth pair between them, removed on exit.
A="hilsim$$"
B="hilctl$$"
cleanup() { ip netns del "$A" 2>/dev/null || true; ip netns del "$B" 2>/dev/null || true; }
trap cleanup EXIT
ip netns add "$A" && ip netns add "$B" \
  && ip link add "$A" netns "$A" type veth peer name "$B" netns "$B" \
  && ip -n "$A" addr add 10.232.0.1/24 dev "$A" && ip -n "$B" addr add 10.232.0.2/24 dev "$B" \
  && for n in "$A" "$B"; do ip -n "$n" link set "$n" up && ip -n "$n" link set lo up; done \
  || { echo "hil-bench.sh: could not make the network namespaces" >&2; exit 1; }

rows=(iceoryx2 uds zenoh zenoh-veth zenoh-netem)
netem_why=""
if ! why=$(tc -n "$A" qdisc add dev "$A" root netem delay 200us 50us 2>&1); then
  netem_why="${why:-tc failed}"
  rows=(iceoryx2 uds zenoh zenoh-veth)
else
  tc -n "$A" qdisc del dev "$A" root
fi
common=(--scenario example2 --seed 2 --duration "$SECONDS_PER_RUN" --mode realtime
  --cpu "$CPU" --no-status --bin-dir "$BIN")

# One run of ROW into DIR; its summary.json is the result.
run() {
  local row="$1" dir="$2"
  case "$row" in
    iceoryx2|uds|zenoh)
      "$BIN/cosim" launch "${common[@]}" --transport "$row" --out "$dir" >"$dir.log" 2>&1 ;;
    zenoh-veth|zenoh-netem)
      [ "$row" = zenoh-netem ] && tc -n "$A" qdisc add dev "$A" root netem delay 200us 50us
      ip netns exec "$A" "$BIN/cosim" launch "${common[@]}" --transport zenoh --timeout 20 \
        --zenoh-listen tcp/0.0.0.0:7447 --remote ctrl --out "$dir" >"$dir.log" 2>&1 &
      local launch=$! line="" i
      for i in $(seq 200); do
        line=$(grep -A1 'run there:' "$dir.log" 2>/dev/null | sed -n 2p || true)
        [ -n "$line" ] && break
        sleep 0.05
      done
      [ -n "$line" ] || { echo "hil-bench.sh: cosim launch printed no remote command (see $dir.log)" >&2; return 1; }
      eval "set -- ${line//SIM_HOST/10.232.0.1}"
      shift
      ip netns exec "$B" "$BIN/ctrl-proc" "$@" --cpu "$CPU" >"$dir.ctrl.log" 2>&1 || true
      wait "$launch"
      local rc=$?
      [ "$row" = zenoh-netem ] && tc -n "$A" qdisc del dev "$A" root
      return "$rc" ;;
  esac
}

fail=0
for r in $(seq "$ROUNDS"); do
  for row in "${rows[@]}"; do
    dir="$OUT/$row-$r"
    if ! run "$row" "$dir"; then
      echo "hil-bench.sh: $row round $r failed: $(tail -1 "$dir.log")" >&2
      fail=1
    fi
  done
done

# Medians over the rounds, per row (FORMAT for printf; n/a without runs).
median() {
  sort -g | awk -v fmt="$1" '{a[NR]=$1} END {
    if (NR == 0) { print "n/a"; exit }
    m = (NR % 2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2
    printf fmt "\n", m }'
}
printf '\n%-12s %9s %9s %9s %10s %9s   (medians of %d rounds of %s s, example2 1 kHz, CPU %s)\n' \
  row "p50 µs" "p99 µs" "p99.9 µs" "max µs" "misses %" "$ROUNDS" "$SECONDS_PER_RUN" "$CPU"
for row in "${rows[@]}"; do
  vals=()
  for q in '.latency.loop_latency_ns.p50/1000|%.1f' '.latency.loop_latency_ns.p99/1000|%.1f' \
           '.latency.loop_latency_ns.p999/1000|%.1f' '.latency.loop_latency_ns.max/1000|%.1f' \
           '.timing.miss_rate*100|%.3f'; do
    vals+=("$(for r in $(seq "$ROUNDS"); do
          f="$OUT/$row-$r/summary.json"
          if [ -s "$f" ]; then jq -r "${q%%|*}" "$f"; fi
        done | median "${q#*|}")")
  done
  printf '%-12s %9s %9s %9s %10s %9s\n' "$row" "${vals[@]}"
done
[ -n "$netem_why" ] && echo "zenoh-netem: left out, tc netem here: $netem_why"
echo "runs in $OUT"
exit "$fail"
