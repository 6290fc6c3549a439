#!/usr/bin/env bash
# The seed study on one machine, without a batch scheduler: every
# (method, seed) task of the recipe (docs/training.md) through run_task.sh,
# JOBS at a time, at nice 19. Rerun it to continue: finished stages are
# skipped, stopped ones resume from their checkpoints.
#
#   run_local.sh RUNDIR [JOBS] [METHODS] [SEEDS]
#     defaults: JOBS 1, METHODS "dsarl sarl", SEEDS "1 2 3"
set -euo pipefail
[[ $# -ge 1 ]] || { echo "usage: $0 RUNDIR [JOBS] [METHODS] [SEEDS]" >&2; exit 2; }
rundir=$1 jobs=${2:-1} methods=${3:-dsarl sarl} seeds=${4:-1 2 3}
[[ $jobs =~ ^[1-9][0-9]*$ ]] || { echo "$0: JOBS must be a positive integer, got '$jobs'" >&2; exit 2; }
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$rundir"
# Seed-major order, so that each seed's pair of methods finishes together.
for s in $seeds; do for m in $methods; do echo "$m $s"; done; done |
  xargs -P "$jobs" -L 1 bash -c 'nice -n 19 "$0" "$2" "$3" "$1" || echo "task $2 seed $3: exit $?" >&2' \
    "$here/run_task.sh" "$rundir"
