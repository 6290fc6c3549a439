#!/usr/bin/env bash
# The seed study as one Slurm job array: one task per (method, seed), each
# running the recipe (docs/training.md) through slurm_task.sh. Prints the
# array's job id. Rerunning the same RUNDIR continues finished and stopped
# tasks where they are (run_task.sh skips and resumes).
#
#   submit_slurm.sh RUNDIR [TIME] [METHODS] [SEEDS] [-- SBATCH_OPTIONS...]
#     TIME: each task's time limit per run (Slurm's --time; default 4:00:00)
#     defaults: METHODS "dsarl sarl", SEEDS "1 2 3"
#   env: DSARL the dsarl program (default: build/release/host_tools/dsarl)
set -euo pipefail
[[ $# -ge 1 ]] || { echo "usage: $0 RUNDIR [TIME] [METHODS] [SEEDS] [-- SBATCH_OPTIONS...]" >&2; exit 2; }
rundir=$(mkdir -p "$1" && cd "$1" && pwd) time=${2:-4:00:00} methods=${3:-dsarl sarl} seeds=${4:-1 2 3}
shift $(( $# < 4 ? $# : 4 ))
[[ ${1:-} == -- ]] && shift
here=$(cd "$(dirname "$0")" && pwd)
dsarl=${DSARL:-$here/../../build/release/host_tools/dsarl}
[[ -x $dsarl ]] || { echo "$0: no dsarl program at $dsarl (build it, or set DSARL)" >&2; exit 2; }
tasks=$rundir/tasks.txt
for s in $seeds; do for m in $methods; do echo "$m $s"; done; done > "$tasks"
n=$(wc -l < "$tasks")
sbatch --parsable --array=0-$((n - 1)) --time="$time" --output="$rundir/slurm-%A_%a.out" \
  --export=ALL,DSARL_SWEEP_DIR="$here",DSARL="$(cd "$(dirname "$dsarl")" && pwd)/$(basename "$dsarl")" \
  "$@" "$here/slurm_task.sh" "$tasks" "$rundir"
