#!/usr/bin/env bash
# One (method, seed) task of the seed study, by the recipe in docs/training.md
# ("The seed-study recipe"): three stages, each `dsarl train --keep-best`
# (validation cases only), each resumable. Rerunning the script continues
# where it stopped: a finished stage is skipped (its .done file), a stage with
# a checkpoint resumes from it (memory included, so bit for bit).
#
#   run_task.sh METHOD SEED RUNDIR
#     METHOD: dsarl | sarl | dsarl_crowdnav_reward | sarl_paper_reward
#     RUNDIR: where the task's files go (RUNDIR/METHOD_sSEED/)
#   env: DSARL      the dsarl program (default build/release/host_tools/dsarl)
#        MAX_MINUTES stop each stage with a checkpoint after this long (0: none)
#        STAGE1_SCHEDULE, STAGE2_SCHEDULE, STAGE3_SCHEDULE  schedule files in
#                    place of the recipe's (tests use tiny ones; a run made so
#                    is not a recipe run)
#        STAGE1_ARGS  more `dsarl train` options for stage 1, split on spaces
#                    (tests: narrow layer widths; not a recipe run either)
#
# Exit codes: 0 all three stages done; 3 stopped early with a checkpoint
# (rerun to continue); anything else is an error.
set -euo pipefail
usage() { echo "usage: $0 METHOD SEED RUNDIR (METHOD: dsarl, sarl, dsarl_crowdnav_reward, sarl_paper_reward)" >&2; exit 2; }
[[ $# -eq 3 ]] || usage
method=$1 seed=$2 rundir=$3
[[ $seed =~ ^[0-9]+$ ]] || { echo "$0: SEED must be a non-negative integer, got '$seed'" >&2; exit 2; }
case $method in
  dsarl) policy=dsarl reward=paper ;;
  sarl) policy=sarl reward=crowdnav ;;
  dsarl_crowdnav_reward) policy=dsarl reward=crowdnav ;;
  sarl_paper_reward) policy=sarl reward=paper ;;
  *) usage ;;
esac
here=$(cd "$(dirname "$0")" && pwd)
dsarl=${DSARL:-$here/../../build/release/host_tools/dsarl}
[[ -x $dsarl ]] || { echo "$0: no dsarl program at $dsarl (build it, or set DSARL)" >&2; exit 2; }
max_minutes=${MAX_MINUTES:-0}
dir=$rundir/${method}_s$seed
mkdir -p "$dir"

# stage NAME ARGS...: runs `dsarl train` for one stage unless it is done.
stage() {
  local name=$1; shift
  [[ -e $dir/$name.done ]] && return 0
  local resume=()
  [[ -e $dir/$name.ckpt ]] && resume=(--resume)
  echo "[$method s$seed] $name: $(date -u +%FT%TZ) start${resume:+ (resume)}" >> "$dir/times.log"
  local line
  line=$("$dsarl" train "$@" --seed "$seed" --threads 1 --keep-best --quiet --max-minutes "$max_minutes" \
    --out "$dir/$name.json" --checkpoint "$dir/$name.ckpt" "${resume[@]}" 2>> "$dir/$name.log" | tee -a "$dir/$name.log")
  echo "[$method s$seed] $name: $(date -u +%FT%TZ) $line" >> "$dir/times.log"
  if [[ $line == *"stopped early"* ]]; then
    echo "[$method s$seed] $name stopped early; rerun to continue" >&2
    exit 3
  fi
  touch "$dir/$name.done"
}

s1_schedule=()
[[ -n ${STAGE1_SCHEDULE:-} ]] && s1_schedule=(--schedule "$STAGE1_SCHEDULE")
read -r -a s1_args <<< "${STAGE1_ARGS:-}"
stage s1 --policy "$policy" --setting invisible --reward "$reward" "${s1_schedule[@]}" "${s1_args[@]}"
stage s2 --init-weights "$dir/s1.json" --schedule "${STAGE2_SCHEDULE:-$here/stage2_eps005.json}"
stage s3 --init-weights "$dir/s2.json" --schedule "${STAGE3_SCHEDULE:-$here/stage3_eps002.json}"
cp "$dir/s3.json" "$dir/final.json"
echo "[$method s$seed] done: $dir/final.json"
