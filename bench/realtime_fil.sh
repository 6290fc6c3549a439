#!/usr/bin/env bash
# Real-time firmware in the loop: plant and firmware threads on absolute
# CLOCK_MONOTONIC deadlines at the 250 ms control period, over the
# in-process CAN bus, with the q16 DSARL kernel. Prints the median / p99 /
# max of the snapshot-commit-to-command latency, the firmware-measured
# decision time and each loop's wake-up lateness (period jitter), and the
# machine it ran on. 1,000 periods take 250 s.
#   bench/realtime_fil.sh [PERIODS] [extra dsarl fil options]
set -euo pipefail
cd "$(dirname "$0")/.."
periods=${1:-1000}
shift || true
dsarl=build/release/host_tools/dsarl
[ -x "$dsarl" ] || { echo "realtime_fil: build first: cmake --preset release && cmake --build --preset release" >&2; exit 2; }
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load average $(cut -d' ' -f1-3 /proc/loadavg)"
mkdir -p out
"$dsarl" fil --policy weights/dsarl_invisible.json --engine q16 --realtime --periods "$periods" \
  --json out/fil_realtime.json --quiet "$@"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
