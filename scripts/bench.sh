#!/usr/bin/env bash
# The latency benchmark (figures, not a test): builds the release binaries if
# they are stale (skipped with --no-build or without cargo), installs
# cyclictest (Debian package rt-tests) where the machine allows (root and
# apt-get; otherwise the cyclictest rows say it is absent), then runs
#
#   cosim bench [flags]          e.g. scripts/bench.sh --seconds 30
#
# with the same flags and its exit code. The configurations, their hygiene
# and the targets live in Rust (cosim/src/bench/); `scripts/bench.sh --help`
# prints cosim bench's flags (and installs nothing).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
help=0
for a in "$@"; do
  case "$a" in -h|--help) help=1 ;; esac
done
if [ "$help" = 0 ] && ! command -v cyclictest >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "bench.sh: installing rt-tests (cyclictest)" >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq rt-tests >/dev/null 2>&1 \
      || echo "bench.sh: could not install rt-tests; the cyclictest rows will be absent" >&2
  else
    echo "bench.sh: cyclictest (rt-tests) is absent and cannot be installed here; its rows will be absent" >&2
  fi
fi
cd "$ROOT"
build_then_exec cosim bench "$@"
