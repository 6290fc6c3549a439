#!/usr/bin/env bash
#SBATCH --job-name=dsarl-seed-study
#SBATCH --cpus-per-task=1
#SBATCH --requeue
#SBATCH --open-mode=append
# One Slurm array task of the seed study: line SLURM_ARRAY_TASK_ID (0-based)
# of TASKS ("METHOD SEED") through run_task.sh. Submit with submit_slurm.sh.
#
# The job's time limit becomes the trainer's --max-minutes, less a margin, so
# each stage stops with a checkpoint before Slurm would kill it; the task then
# requeues itself and its next run resumes. A task killed anyway (scancel,
# preemption, `scontrol requeue`) resumes from its last checkpoint, at most
# checkpoint_interval episodes back.
#   env: DSARL_SWEEP_DIR  this folder (Slurm runs a copy of this script)
#        SWEEP_MARGIN_MINUTES  stop this long before the limit (default 5)
set -euo pipefail
[[ $# -eq 2 ]] || { echo "usage: sbatch --array=0-N slurm_task.sh TASKS RUNDIR" >&2; exit 2; }
tasks=$1 rundir=$2
sweep=${DSARL_SWEEP_DIR:?set DSARL_SWEEP_DIR to host_tools/sweep (submit_slurm.sh does)}
line=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" "$tasks")
read -r method seed <<< "$line" || { echo "no task $SLURM_ARRAY_TASK_ID in $tasks" >&2; exit 2; }

# squeue's %l: [days-]hours:minutes:seconds, minutes:seconds, or UNLIMITED.
limit_minutes() {
  local l=$1 d=0 h=0 m=0
  [[ $l == UNLIMITED || $l == INFINITE ]] && { echo 0; return; }
  [[ $l == *-* ]] && { d=${l%%-*}; l=${l#*-}; }
  IFS=: read -r -a p <<< "$l"
  case ${#p[@]} in
    3) h=${p[0]} m=${p[1]} ;;
    2) m=${p[0]} ;;
    1) m=${p[0]} ;;
  esac
  echo $(( (10#$d * 24 + 10#$h) * 60 + 10#$m ))
}
limit=$(limit_minutes "$(squeue -h -j "$SLURM_JOB_ID" -o %l)")
max=0
(( limit > 0 )) && max=$(( limit - ${SWEEP_MARGIN_MINUTES:-5} ))
(( limit > 0 && max < 1 )) && max=1
echo "[slurm] job $SLURM_JOB_ID task $SLURM_ARRAY_TASK_ID ($method seed $seed), restart ${SLURM_RESTART_COUNT:-0}, limit ${limit} min, --max-minutes $max"
rc=0
MAX_MINUTES=$max "$sweep/run_task.sh" "$method" "$seed" "$rundir" || rc=$?
if (( rc == 3 )); then
  echo "[slurm] stopped with a checkpoint before the time limit; requeueing"
  scontrol requeue "$SLURM_JOB_ID"
  exit 0
fi
exit $rc
