#!/usr/bin/env bash
# The seed study on a real Slurm: a one-node cluster on localhost (munged,
# slurmctld, slurmd, all started here and stopped at the end) runs a tiny
# two-task array through host_tools/sweep/submit_slurm.sh. One task is
# requeued mid-run (`scontrol requeue`, which kills it); the test checks that
# both weights files appear, that the requeued task resumed from its
# checkpoint, and that its weights are bit for bit those of the same task run
# uninterrupted outside Slurm. Traffic stays on localhost.
#   slurm_sweep_test.sh DSARL_PROGRAM SOURCE_DIR
set -euo pipefail
dsarl=$1 src=$2
sweep=$src/host_tools/sweep
for p in munged slurmctld slurmd sbatch scontrol squeue sinfo python3; do
  command -v "$p" > /dev/null || { echo "slurm test: $p not found (apt-get install slurm-wlm munge)" >&2; exit 1; }
done
tmp=$(mktemp -d /tmp/dsarl-slurm.XXXXXX)
pids=()
cleanup() {
  local rc=$?
  if (( rc != 0 )); then
    for f in "$tmp"/log/*.log "$tmp"/runs/slurm-*.out; do [[ -e $f ]] && { echo "== $f"; tail -n 20 "$f"; }; done
  fi
  [[ -n ${SLURM_CONF:-} ]] && scancel --quiet --full "${job:-0}" 2> /dev/null || true
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
  wait 2> /dev/null || true
  rm -rf "$tmp"
  exit $rc
}
trap cleanup EXIT
mkdir -p "$tmp"/{log,munge,spool,state,runs,ref}
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

# munge, with a key of its own and its socket in tmp.
dd if=/dev/urandom of="$tmp/munge/key" bs=1024 count=1 status=none
chmod 700 "$tmp/munge"; chmod 400 "$tmp/munge/key"
socket=$tmp/munge/munge.socket
munged --foreground --force --key-file="$tmp/munge/key" --socket="$socket" --pid-file="$tmp/munge/munged.pid" \
  --log-file="$tmp/log/munged.log" --seed-file="$tmp/munge/seed" > "$tmp/log/munged.out" 2>&1 &
pids+=($!)

cat > "$tmp/slurm.conf" <<CONF
ClusterName=dsarltest
SlurmctldHost=localhost
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
JobRequeue=1
ReturnToService=2
MpiDefault=none
NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 RealMemory=2000 State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$tmp/slurm.conf
slurmctld -D -i -f "$SLURM_CONF" > "$tmp/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N localhost > "$tmp/log/slurmd.out" 2>&1 &
pids+=($!)
for i in $(seq 60); do
  [[ $(sinfo -h -o %t 2> /dev/null) == idle ]] && break
  sleep 1
done
[[ $(sinfo -h -o %t) == idle ]] || { echo "slurm test: the node did not come up idle: $(sinfo -h 2>&1)" >&2; exit 1; }
echo "slurm test: one-node cluster up ($(sinfo -h -o '%P %D %t'))"

# Tiny schedules: a stage 1 long enough to be interrupted after a checkpoint.
cat > "$tmp/s1.json" <<'J'
{"il_episodes": 4, "il_epochs": 2, "rl_episodes": 24, "train_batches": 2, "batch_size": 20, "evaluation_interval": 10, "val_cases": 2, "checkpoint_interval": 2, "capacity": 2000}
J
cat > "$tmp/s23.json" <<'J'
{"rl_episodes": 4, "epsilon_start": 0.05, "epsilon_end": 0.05, "epsilon_decay": 1, "train_batches": 2, "batch_size": 20, "evaluation_interval": 2, "val_cases": 2, "checkpoint_interval": 2, "capacity": 300}
J
export STAGE1_SCHEDULE=$tmp/s1.json STAGE2_SCHEDULE=$tmp/s23.json STAGE3_SCHEDULE=$tmp/s23.json DSARL=$dsarl
# Narrow networks: the same scheduling and resume, a fraction of the MACs under ASan.
export STAGE1_ARGS="--mlp1 32,16 --mlp2 16,16 --attention 16,1 --mlp3 32,1"

# The reference: the task to be interrupted, run to the end without Slurm.
"$sweep/run_task.sh" sarl 7 "$tmp/ref" > "$tmp/log/ref.out" 2>&1 &
ref_pid=$!

# Both tasks SARL (the cheaper network), narrow: under ASan on a loaded 2-core
# machine a full-size DSARL task took over 10 minutes. A 60-minute limit leaves
# the tasks room.
job=$("$sweep/submit_slurm.sh" "$tmp/runs" 60 "sarl_paper_reward sarl" 7)
echo "slurm test: submitted array job $job (tasks: $(tr '\n' ';' < "$tmp/runs/tasks.txt"))"
# Task 1 is "sarl 7": requeue it once its stage 1 has a checkpoint and is not done.
victim=$tmp/runs/sarl_s7
for i in $(seq 600); do
  [[ -e $victim/s1.ckpt && ! -e $victim/s1.done ]] && break
  [[ -e $victim/s1.done ]] && { echo "slurm test: stage 1 finished before it could be interrupted" >&2; exit 1; }
  sleep 0.5
done
[[ -e $victim/s1.ckpt ]] || { echo "slurm test: no stage-1 checkpoint after 300 s" >&2; exit 1; }
scontrol requeue "${job}_1"
echo "slurm test: requeued ${job}_1 mid-run (stage 1 checkpoint present, stage not done)"

for i in $(seq 1500); do
  [[ -z $(squeue -h -j "$job" 2> /dev/null) ]] && break
  sleep 1
done
[[ -z $(squeue -h -j "$job") ]] || { echo "slurm test: the array did not finish in 1500 s: $(squeue -h -j "$job")" >&2; exit 1; }
wait "$ref_pid" || { echo "slurm test: the reference run failed" >&2; cat "$tmp/log/ref.out" >&2; exit 1; }

fail=0
for t in sarl_paper_reward_s7 sarl_s7; do
  if [[ -e $tmp/runs/$t/final.json ]]; then echo "slurm test: $t wrote final.json"; else echo "slurm test: FAIL: $t has no final.json" >&2; fail=1; fi
done
if grep -q 's1: .* start (resume)' "$victim/times.log" && grep -q 'restart 1' "$tmp"/runs/slurm-*_1.out; then
  echo "slurm test: the requeued task ran again (restart 1) and resumed stage 1 from its checkpoint"
else
  echo "slurm test: FAIL: no resumed run of the requeued task" >&2; cat "$victim/times.log" >&2; fail=1
fi
# Same weights as the uninterrupted run (provenance differs: wall time, dates).
if python3 - "$tmp/ref/sarl_s7/final.json" "$victim/final.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
for m in (a, b):
    m.pop("provenance", None)
sys.exit(0 if a == b else 1)
PY
then echo "slurm test: the requeued task's weights equal the uninterrupted run's, bit for bit"
else echo "slurm test: FAIL: the requeued task's weights differ from the uninterrupted run's" >&2; fail=1
fi
(( fail == 0 )) && echo "slurm test: passed"
exit $fail
