#!/usr/bin/env bash
# The soak: one real-time run of M minutes (example2, the launch defaults)
# whose three processes are sampled every 10 s for resident memory
# (/proc/PID/status VmRSS, RssAnon, RssFile, RssShmem; the plant's mapped
# record from /proc/PID/smaps) and open descriptors (/proc/PID/fd):
#
#   scripts/soak.sh [--minutes M] [--rate-scale R] [--scenario NAME] [--out DIR] [--no-build]
#
# M defaults to 60; R (the wall rate over example2's 1 kHz) to 1, so 10 is
# a 10 kHz soak; NAME defaults to example2. The samples go to DIR/soak.csv (default DIR
# runs/soak-<unix seconds>, which also holds the run); the summary table
# is printed. Growth = median of the last 3 samples − median of the first
# 3 after the warm-up (min(60 s, a quarter of the run)), of VmRSS less the
# mapped record; allowed: 2 MiB + 1 %, 2 descriptors. Exit 0 the run completed and nothing
# grew; 0 too when it completed but was too short to judge (fewer than 6
# samples after the warm-up: a run of under about 1.5 minutes; the table says
# "not judged" and the last line "NOT JUDGED"); 1 on growth, a run that
# did not complete, or bad input.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
build_then_exec soak "$@"
