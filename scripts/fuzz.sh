#!/usr/bin/env bash
# Fuzz everything a user hands in (tests/tests/it/fuzz): N generated inputs per
# target (default 1,000,000), release code with overflow checks (the `fuzz`
# profile of Cargo.toml), one target after the other, each on every CPU
# (--threads T: T worker threads; default the number of CPUs).
# Prints per target the inputs, the seconds the harness took for them, the
# rate, the failing inputs and the result, and exits non-zero if any target
# failed.
#
#   scripts/fuzz.sh [--cases N] [--target NAME]... [--hang-secs S] [--max-secs T]
#                   [--threads T]
#
# --max-secs T stops each target after T seconds, with fewer than N inputs
# if need be (the inputs column says how many ran; result "time limit").
# A failing target's log holds its first failing input, shrunk; a case that
# runs longer than S seconds (default 60) aborts its target and prints the
# input (a hang).
set -euo pipefail
cd "$(dirname "$0")/.."

cases=1000000
hang=60
max_secs=
threads=$(nproc 2>/dev/null || echo 1)
targets=()
all=(scenario_files plant_expressions switching_specs latency_specs plot_folders recover_folders figures)

while [ $# -gt 0 ]; do
  case "$1" in
    --cases) cases="$2"; shift 2 ;;
    --target) targets+=("$2"); shift 2 ;;
    --hang-secs) hang="$2"; shift 2 ;;
    --max-secs) max_secs="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    *) echo "fuzz.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
case "$cases" in
  ''|*[!0-9]*) echo "fuzz.sh: --cases needs a whole number, got '$cases'" >&2; exit 2 ;;
esac
case "$threads" in
  ''|*[!0-9]*|0) echo "fuzz.sh: --threads needs a whole number ≥ 1, got '$threads'" >&2; exit 2 ;;
esac
[ ${#targets[@]} -gt 0 ] || targets=("${all[@]}")

echo "building the fuzz targets (release)..."
cargo test --profile fuzz -p cosim-tests --test it --no-run 2>&1 | tail -n 2

log_dir=$(mktemp -d "${TMPDIR:-/tmp}/cosim-fuzz-logs.XXXXXX")
echo "load before: $(cat /proc/loadavg); $threads worker thread(s) per target"
printf '%-18s %10s %10s %12s %9s  %s\n' target inputs secs inputs/s failures result
failed=0
for t in "${targets[@]}"; do
  if COSIM_FUZZ_CASES="$cases" COSIM_FUZZ_HANG_SECS="$hang" COSIM_FUZZ_MAX_SECS="$max_secs" \
      COSIM_FUZZ_THREADS="$threads" \
      cargo test --profile fuzz -q -p cosim-tests --test it -- --exact "fuzz::$t" --nocapture \
      >"$log_dir/$t.log" 2>&1; then
    result=ok
  else
    result="FAILED (log: $log_dir/$t.log)"
    failed=1
  fi
  # The harness's line: fuzz-result NAME inputs=N secs=S rate=R failures=F
  line=$(grep -m1 "^fuzz-result $t " "$log_dir/$t.log" || true)
  if [ -n "$line" ]; then
    awk -v r="$result" '{
      for (i = 3; i <= NF; i++) { split($i, kv, "="); v[kv[1]] = kv[2] }
      if (r == "ok" && v["inputs"] != v["of"]) r = "ok (time limit: " v["inputs"] " of " v["of"] ")"
      printf "%-18s %10s %10s %12s %9s  %s\n", $2, v["inputs"], v["secs"], v["rate"], v["failures"], r
    }' <<<"$line"
  else
    printf '%-18s %10s %10s %12s %9s  %s\n' "$t" "$cases" - - - "$result (no result line: a hang or a crash)"
  fi
done
echo "load after: $(cat /proc/loadavg)"
if [ "$failed" -ne 0 ]; then
  echo "fuzz.sh: a target failed; its log holds the first failing input, shrunk" >&2
  exit 1
fi
rm -rf "$log_dir"
