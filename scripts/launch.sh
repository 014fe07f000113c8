#!/usr/bin/env bash
# The three-process co-simulation: builds the release binaries if they are
# stale (skipped with --no-build or without cargo), then runs
#
#   cosim launch [flags]
#
# with the same flags and its exit code (0 ok, 1 error, 3 diverged,
# 130 interrupted, 128+N a process killed by signal N). Every default lives
# in Rust; `scripts/launch.sh --help` prints cosim launch's flags.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BIN="${CARGO_TARGET_DIR:-$ROOT/target}/release"
build=1
args=()
for a in "$@"; do
  case "$a" in
    --no-build) build=0 ;;
    *) args+=("$a") ;;
  esac
done
if [ "$build" = 1 ] && command -v cargo >/dev/null 2>&1; then
  (cd "$ROOT" && cargo build --release --quiet -p plant-proc -p ctrl-proc -p hysteresis-proc -p cosim) \
    || { echo "launch.sh: cargo build failed" >&2; exit 1; }
fi
[ -x "$BIN/cosim" ] || { echo "launch.sh: missing $BIN/cosim (run: cargo build --release)" >&2; exit 1; }
exec "$BIN/cosim" launch "${args[@]}"
