#!/bin/sh
# The vcan suite: our programs and can-utils on a real Linux CAN stack
# (inside the QEMU guest of run_vm_tests.sh, or on a host with vcan0).
# POSIX sh (busybox in the guest). One "--- PASS|FAIL name" line per test,
# a summary line, exit 1 if any test failed.
# env: BIN (programs, also BIN/host_tools and BIN/tests), WEIGHTS (the
# DSARL weights file), OUT (files to export), IFACE (vcan0), REF_DIR
# (optional: in-process runs of test 4 made elsewhere, see there).
set -u
IFACE=${IFACE:-vcan0}
OUT=${OUT:-/tmp/vcan-out}
T=$(mktemp -d)
mkdir -p "$OUT"
passed=0; failed=0
mark=$(date +%s)
pass() { now=$(date +%s); echo "--- PASS $1 ($((now - mark)) s)"; mark=$now; passed=$((passed + 1)); }
fail() { now=$(date +%s); echo "--- FAIL $1 ($((now - mark)) s)"; mark=$now; failed=$((failed + 1)); }
check() { if [ "$1" -eq 0 ]; then pass "$2"; else fail "$2"; fi; }
prog() { for d in "$BIN" "$BIN/host_tools" "$BIN/tests"; do [ -x "$d/$1" ] && { echo "$d/$1"; return; }; done; echo "missing-$1"; }
# The programs with the generated q16 kernel built in: under emulation,
# quantizing at start-up (dsarl-firmware's default) takes one to two minutes
# a process. DSARL_VCAN_IN_MEMORY=1: test 2 runs dsarl-firmware itself.
FW=$(prog dsarl_vcan_firmware); PLANT=$(prog dsarl_vcan_plant); GTEST=$(prog dsarl_vcan_tests)
KERNEL="--policy $WEIGHTS --kernel generated"
BUS="--bus socketcan:$IFACE"
hexnode() { printf '%X' "$1"; }

start_fw() {  # NODE [options]: firmware in the background, its pid in FW_PID_NODE
  n=$1; shift
  # Lockstep tests compare outcomes, not timing: a loaded emulated machine may
  # pause a process longer than the default budget or snapshot age
  # (FW_MAX_AGE_MS, FW_BUDGET_US: a test of those checks sets its own).
  "$FW" $BUS --node "$n" $KERNEL --decision-budget-us "${FW_BUDGET_US:-10000000}" --max-age-ms "${FW_MAX_AGE_MS:-10000}" "$@" >"$T/fw$n.txt" 2>&1 &
  eval "FW_PID_$n=$!"
}
wait_fw() {  # NODE: its first status frame (the kernel is loaded, the socket bound)
  candump -L -n 1 -T 300000 "$IFACE,03$(hexnode "$1"):7FF" >/dev/null
}
stop_fw() {  # NODE [SIGNAL]: clean shutdown, the exit code
  eval "p=\$FW_PID_$1"
  kill -"${2:-TERM}" "$p"; wait "$p"
}
status_state() {  # NODE: FwState of its next status frame (decimal)
  line=$(candump -L -n 1 -T 5000 "$IFACE,03$(hexnode "$1"):7FF")
  echo "$line" | sed -n 's/.*#\(..\).*/\1/p' | sed 's/^0//'
}
plant() {  # NODE CASES [options]: lockstep run with comparison, output in plantNODE.txt
  n=$1; c=$2; shift 2
  "$PLANT" $BUS --node "$n" --cases "$c" $KERNEL --wait-firmware-s 300 --quiet-cases "$@" >"$T/plant$n.txt" 2>&1
}
identical() {  # NODE CASES: the plant's report says every case matched
  grep -q "case by case: $2 of $2 identical" "$T/plant$1.txt"
}

echo "=== vcan suite on $IFACE ($(cat /sys/class/net/$IFACE/mtu 2>/dev/null) byte MTU)"

# 1. The transport and the firmware core on the socket (GoogleTest).
#    None may skip here: this is the real CAN stack they exist for.
"$GTEST" --gtest_brief=1 >"$T/gtest.txt" 2>&1; rc=$?
tail -25 "$T/gtest.txt"
[ $rc -eq 0 ] && ! grep -q SKIPPED "$T/gtest.txt"
check $? "gtest: SocketCAN bus (round trip, filters, FD, timestamps, error frames -> firmware fault, send failures on a down link and a full queue (ENOBUFS), missing interface), none skipped"

# 2. can-utils as the plant: a hand-built snapshot (PROTOCOL.md) is answered.
FW_GENERATED=$FW; KERNEL_GENERATED=$KERNEL
if [ -n "${DSARL_VCAN_IN_MEMORY:-}" ]; then FW=$(prog dsarl-firmware); KERNEL="--policy $WEIGHTS --calibration-episodes 1"; fi
start_fw 1
wait_fw 1
candump -L -n 1 -T 60000 "$IFACE,021:7FF" >"$T/answer.txt" &
dump=$!
sleep 1
for f in 101#000030F800000000 111#0000D0075C3D0000 121#2C01E80300000000 131#EE0200009C0F001E 131#18FCF4013C80FD1E 141#01000200FA00C8A3; do
  cansend "$IFACE" "$f"
done
wait $dump
data=$(sed -n 's/.* 021#\([0-9A-F]*\)$/\1/p' "$T/answer.txt")
echo "answer to the hand-built snapshot: 021#$data"
# byte 5 = CmdSequenceEcho 01, high nibble of byte 6 = CmdMode 0 (policy)
[ "$(echo "$data" | cut -c11-12)" = 01 ] && [ "$(echo "$data" | cut -c13)" = 0 ]
check $? "cansend: a hand-built classic snapshot of node 1 is answered by a policy command echoing sequence 1"

# 3. An error frame from user space latches a fault; a hand-built Reset clears it.
cansend "$IFACE" 20000040#0000000000000000   # CAN_ERR_FLAG | CAN_ERR_BUSOFF
sleep 1
s_fault=$(status_state 1)
cansend "$IFACE" 011#5253542100000047
sleep 1
s_reset=$(status_state 1)
echo "state after bus-off: $s_fault, after Reset: $s_reset"
[ "$s_fault" = 4 ] && [ "$s_reset" = 1 ]
check $? "cansend: bus-off error frame -> fault (state 4); Reset 011#5253542100000047 -> wait-for-goal (state 1)"
stop_fw 1 INT
rc=$?
cat "$T/fw1.txt"
FW=$FW_GENERATED; KERNEL=$KERNEL_GENERATED
[ $rc -eq 0 ] && grep -q "1 resets" "$T/fw1.txt" && grep -q "1 error frames" "$T/fw1.txt"
check $? "firmware: clean shutdown on SIGINT, counters report the error frame and the reset"

# 4. Firmware and plant as separate processes, lockstep, >= 50 cases, split
#    over two firmware nodes on one bus, their plants running at once.
#    REF_DIR (run_vm_tests.sh): the in-process runs were computed natively
#    on the host with the same program (dsarl-plant --reference-out), so the
#    guest spends its time on the bus run and the comparison spans machines.
cases=${DSARL_VCAN_CASES:-50}
half=$((cases / 2))
expect2=""; expect3=""; reference="computed here"
if [ -n "${REF_DIR:-}" ]; then
  expect2="--expect $REF_DIR/lockstep_node2.json"; expect3="--expect $REF_DIR/lockstep_node3.json"; reference="computed on the host"
fi
start_fw 2; start_fw 3
plant 2 $half $expect2 & p2=$!
plant 3 $((cases - half)) --first $half $expect3 & p3=$!
wait $p2; r2=$?; wait $p3; r3=$?
stop_fw 2; stop_fw 3
for n in 2 3; do grep -E "^(over the bus|in-process|plant node|differ|case by case)" "$T/plant$n.txt"; done
[ $r2 -eq 0 ] && [ $r3 -eq 0 ] && identical 2 $half && identical 3 $((cases - half))
check $? "lockstep over vcan, two firmware nodes (2, 3) and two plants on one bus: all $cases cases identical to the in-process run ($reference)"
if [ $r2 -ne 0 ] || [ $r3 -ne 0 ]; then cat "$T/fw2.txt" "$T/fw3.txt"; fi

# 5. CAN FD snapshots (vcan's MTU is 72).
start_fw 7 --fd
plant 7 3 --fd; rc=$?
stop_fw 7
tail -3 "$T/plant7.txt"
[ $rc -eq 0 ] && identical 7 3
check $? "lockstep over vcan with CAN FD frames: 3 cases identical"

# 5b. Faults injected by the plant, a separate process (dsarl-plant --fault):
#     dropped snapshots, corrupted CRCs, two delayed and two stale snapshots, a
#     bus-off error frame, then a Reset. The firmware must reject and count
#     each corrupted and each late or old snapshot, miss the dropped periods,
#     latch the fault and clear it on the Reset; no policy command may come on
#     a faulted step (the plant counts them and fails on any); the plant
#     drives the episode to its end (exit 0). This node checks snapshot age
#     at 150 ms (the firmware's default): each delayed snapshot is at least
#     one 250 ms period late, each stale one 1 s old: 4 stale rejects.
FW_MAX_AGE_MS=150; start_fw 8; unset FW_MAX_AGE_MS
plant 8 1 --fault drop@2+4 --fault corrupt@8+2 --fault delay@11+2 --fault stale@15+2 --fault bus-off@18 --fault reset@20; rc=$?
stop_fw 8 INT; frc=$?
tail -2 "$T/plant8.txt"; cat "$T/fw8.txt"
counter() { sed -n "s/.* \([0-9][0-9]*\) $1.*/\1/p" "$T/fw8.txt" | head -1; }
reject() { sed -n "s/.*[( ]$1 \([0-9][0-9]*\).*/\1/p" "$T/fw8.txt" | head -1; }
policy_on_faults=$(sed -n 's/.* \([0-9][0-9]*\) policy commands on faulted steps.*/\1/p' "$T/plant8.txt")
echo "rejected: crc $(reject crc), stale $(reject stale), sequence $(reject sequence); policy commands on faulted steps: $policy_on_faults"
[ $rc -eq 0 ] && [ $frc -eq 0 ] && [ "$(reject crc)" -ge 2 ] && [ "$(reject stale)" -ge 4 ] && [ "$(counter 'missed periods')" -ge 2 ] &&
  [ "$(counter 'error frames')" -eq 1 ] && [ "$(counter resets)" -eq 1 ] && [ "$policy_on_faults" = 0 ]
check $? "dsarl-plant --fault (drop, corrupt, delay, stale, bus-off, reset): corrupt, late and old snapshots rejected and counted, drops missed, no motion on a faulted step, fault latched and reset"

# 6. candump -L captures a session; canplayer replays the plant's frames into
#    a fresh firmware, which sends the same answers.
start_fw 5
wait_fw 5
candump -L "$IFACE" >"$OUT/session.log" &
dump=$!
plant 5 2 --no-compare; rc=$?
sleep 1
kill $dump; wait $dump
stop_fw 5
grep -E " 1[0-4]5#" "$OUT/session.log" >"$T/plant_frames.log"
answers() { sed -n 's/.* 025#\([0-9A-F]*\)$/\1/p' "$1" | awk '{ m = substr($0, 13, 1); if (m == "0" || m == "3") print substr($0, 1, 12) }'; }
answers "$OUT/session.log" >"$T/answers_recorded.txt"
start_fw 5
wait_fw 5
candump -L "$IFACE,025:7FF" >"$T/replayed.log" &
dump=$!
sleep 1
# At the recorded pace (a lockstep session: one snapshot per answer), so the
# firmware's receive queue never overflows as it would with a burst (-t).
canplayer -I "$T/plant_frames.log"
# The last snapshot's answer, then stop listening (bounded wait).
want=$(wc -l <"$T/answers_recorded.txt")
i=0
while [ "$(answers "$T/replayed.log" | wc -l)" -lt "$want" ] && [ $i -lt 120 ]; do sleep 1; i=$((i + 1)); done
kill $dump; wait $dump
stop_fw 5
grep "^firmware node 5" "$T/fw5.txt"
answers "$T/replayed.log" >"$T/answers_replayed.txt"
echo "recorded $(wc -l <"$OUT/session.log") frames, $want answers; replay gave $(wc -l <"$T/answers_replayed.txt")"
[ $rc -eq 0 ] && [ "$want" -gt 10 ] && cmp -s "$T/answers_recorded.txt" "$T/answers_replayed.txt"
check $? "canplayer: replaying a recorded session into a fresh firmware reproduces its commands"

# 7. cangen floods random IDs and payloads, and garbage on the firmware's own
#    IDs: no motion commanded, periods kept; afterwards it still drives right.
start_fw 6
wait_fw 6
cangen "$IFACE" -g 0 -I r -L r -D r -n 20000
for id in 106 116 126 136 146 016; do cangen "$IFACE" -g 0 -I $id -L 8 -D r -n 1000; done
sleep 2
plant 6 3; rc=$?
stop_fw 6
cat "$T/fw6.txt"
tail -2 "$T/plant6.txt"
# All commands before the plant were zero (safe/idle); the garbage on its IDs was refused.
line=$(grep "^firmware node 6" "$T/fw6.txt")
answered=$(echo "$line" | sed -n 's/.* \([0-9]*\) snapshots answered.*/\1/p')
sent=$(echo "$line" | sed -n 's/.* \([0-9]*\) commands sent (\([0-9]*\) safe.*/\1 \2/p')
rejected=$(echo "$line" | sed -n 's/.*answered, \([0-9]*\) rejected.*/\1/p')
periods=$(echo "$line" | sed -n 's/.*; \([0-9]*\) periods$/\1/p')
steps=$(sed -n 's/.* \([0-9]*\) snapshots sent, .*/\1/p' "$T/plant6.txt")
echo "answered $answered of the plant's $steps snapshots; commands sent / safe: $sent; rejected $rejected; periods $periods"
policy=$(echo "$sent" | awk '{print $1 - $2}')
[ $rc -eq 0 ] && identical 6 3 && [ "$answered" = "$steps" ] && [ "$policy" = "$steps" ] && [ "${rejected:-0}" -gt 0 ] && [ "${periods:-0}" -ge 8 ]
check $? "cangen flood: only the plant's snapshots answered (garbage refused), the period kept, the next 3 cases identical"

# 7b, 8: a cangen flood during the run. Random 29-bit IDs and payloads in
# bursts of 20 frames every 2 ms (10,000 frames/s asked; busybox's clock and
# the emulator stretch the gaps). The nodes' kernel filters take exact 11-bit
# IDs, so the flood loads the bus, the guest kernel and the CPUs the programs
# share, not their queues (garbage on their own IDs is test 7).
# flood_stop sets FLOOD_RATE: frames/s on the bus while it ran (tx counter).
# cangen runs at a higher priority than our programs (nice -5), so a guest
# short of CPU slows them, not the flood.
# The periods are scaled to the emulator, where a decision takes 0.25-0.5 s
# (about 100 times the host's 3.7 ms) and a loaded host stretches a lockstep
# step past 1 s: 5 s in lockstep; in real time 2 s with the default's 80 %
# of the period as the decision budget.
FLOOD_LOCKSTEP_PERIOD_MS=5000; FLOOD_PERIOD_MS=2000; FLOOD_BUDGET_US=1600000
flood_start() {
  flood_tx0=$(cat "/sys/class/net/$IFACE/statistics/tx_packets"); flood_t0=$(date +%s)
  cangen "$IFACE" -e -g 2 -c 20 -I r -L r -D r >/dev/null 2>&1 &
  FLOOD_PID=$!
  renice -n -5 -p "$FLOOD_PID" >/dev/null  # busybox has renice, not nice
}
flood_stop() {
  kill "$FLOOD_PID"; wait "$FLOOD_PID" 2>/dev/null
  dt=$(($(date +%s) - flood_t0)); [ $dt -ge 1 ] || dt=1
  FLOOD_RATE=$((($(cat "/sys/class/net/$IFACE/statistics/tx_packets") - flood_tx0) / dt))
  echo "flood: $FLOOD_RATE frames/s on $IFACE for $dt s"
}
fw_count() {  # NODE COUNTER: a number from the firmware's summary line
  sed -n "s/^firmware node $1.* \([0-9][0-9]*\) $2.*/\1/p" "$T/fw$1.txt" | head -1
}

# 7b. Lockstep under the flood: no period missed (the firmware counts a
#     period in run or safe-stop without an answered snapshot), every
#     snapshot answered, no kernel drop, the same 3 cases identical to the
#     in-process run (computed on the host with REF_DIR, so the guest's CPUs
#     go to the programs and the flood).
start_fw 9 --period-ms $FLOOD_LOCKSTEP_PERIOD_MS
wait_fw 9
expect9=""; [ -n "${REF_DIR:-}" ] && expect9="--expect $REF_DIR/lockstep_node9.json"
flood_start
plant 9 3 $expect9; rc=$?
stop_fw 9
flood_stop
cat "$T/fw9.txt"; tail -2 "$T/plant9.txt"
steps=$(sed -n 's/.* \([0-9]*\) snapshots sent, .*/\1/p' "$T/plant9.txt")
answered=$(fw_count 9 'snapshots answered'); missed=$(fw_count 9 'missed periods')
periods=$(sed -n 's/.*; \([0-9]*\) periods$/\1/p' "$T/fw9.txt")
echo "lockstep under the flood: $FLOOD_RATE frames/s, $answered of $steps snapshots answered, $missed of $periods periods missed, $(fw_count 9 'kernel drops') kernel drops"
[ $rc -eq 0 ] && identical 9 3 && [ "${steps:-0}" -gt 0 ] && [ "$answered" = "$steps" ] && [ "$missed" = 0 ] &&
  [ "$(fw_count 9 'kernel drops')" = 0 ] && [ "$FLOOD_RATE" -ge 5000 ]
check $? "lockstep under a cangen flood of $FLOOD_RATE frames/s (>= 5,000): 0 missed periods, every snapshot answered, 3 cases identical"

# 8. Real-time mode under the flood: the plant on wall-clock periods until
#    SIGTERM, the firmware with its decision budget. Every snapshot is
#    answered within the budget (0 deadline misses), and SIGTERM stops both
#    cleanly.
FW_BUDGET_US=$FLOOD_BUDGET_US; start_fw 8 --period-ms $FLOOD_PERIOD_MS; unset FW_BUDGET_US
wait_fw 8
flood_start
"$PLANT" $BUS --node 8 $KERNEL --realtime --period-ms $FLOOD_PERIOD_MS --periods 100000 >"$T/plant8.txt" 2>&1 &
p8=$!
sleep 30  # a loaded host delays the plant's start by up to ~10 s
kill -TERM $p8; wait $p8; rc=$?
stop_fw 8; rf=$?
flood_stop
cat "$T/plant8.txt" "$T/fw8.txt"
sent=$(sed -n 's/.* \([0-9]*\) snapshots sent.*/\1/p' "$T/plant8.txt")
answered=$(sed -n 's/.* \([0-9]*\) answering their snapshot.*/\1/p' "$T/plant8.txt")
echo "real time under the flood: $FLOOD_RATE frames/s, $answered of $sent snapshots answered, $(fw_count 8 'deadline misses') deadline misses (budget $FLOOD_BUDGET_US us), $(fw_count 8 'missed periods') missed periods"
# The last snapshot may be cut off by the SIGTERM.
[ $rc -eq 130 ] && [ $rf -eq 0 ] && [ "${answered:-0}" -ge 5 ] && [ "$answered" -ge $((sent - 1)) ] &&
  [ "$(fw_count 8 'deadline misses')" = 0 ] && [ "$FLOOD_RATE" -ge 5000 ]
check $? "real time under a cangen flood of $FLOOD_RATE frames/s (>= 5,000): snapshots answered, 0 deadline misses; SIGTERM stops both cleanly (plant 130, firmware 0)"

rm -rf "$T"
echo "vcan suite: $passed passed, $failed failed"
[ $failed -eq 0 ]
