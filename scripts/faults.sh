#!/usr/bin/env bash
# The fault campaign: random faults of the three processes (SIGKILL,
# SIGTERM, SIGSTOP held past the grace) at random steps, in lockstep and
# in real time, every trial checked (exit code, the one line naming the
# process, time to detection, the record without a torn row, a byte prefix
# of the in-process reference or of the run's own replay):
#
#   scripts/faults.sh [--trials N] [--seed S] [--timeout S] [--grace S]
#                     [--min-step K] [--max-step K] [--out DIR] [--keep] [--no-build]
#
# Builds the release binaries (skipped with --no-build), then runs
# fault-campaign with the same flags and its exit code (0 all passed, 1 a
# trial failed or bad input). It prints the seed first, a line per trial
# and the table per (mode, signal, victim); DIR/trials.csv has every trial,
# and the run folders of failed trials stay in DIR (default runs/faults-S).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
build_then_exec fault-campaign "$@"
