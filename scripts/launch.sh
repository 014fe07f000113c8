#!/usr/bin/env bash
# The three-process co-simulation: builds the release binaries if they are
# stale (skipped with --no-build or without cargo), then runs
#
#   cosim launch [flags]
#
# with the same flags and its exit code (0 ok, 1 error, 3 diverged,
# 130 interrupted, 128+N a process killed by signal N). Every default lives
# in Rust; `scripts/launch.sh --help` prints cosim launch's flags.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
build_then_exec cosim launch "$@"
