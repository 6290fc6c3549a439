#!/usr/bin/env bash
# The main job: install what is missing, build (release), then run the
# pipeline: the ORCA rows of the paper's Tables 1 and 2 over CrowdNav's 500
# test cases, with CrowdNav's reward and the paper's, one trajectory figure,
# the shipped DSARL model through the codegen (q16 and q8w16 kernels with
# their reports, the fixed-point engine's agreement with the float policy,
# its table rows), then the distilled student the board runs
# (weights/dsarl_student_invisible.json): its q16 kernel for 16 humans, its
# table rows, and the firmware built with that kernel in the loop over the
# CAN protocol (bus log, decoded log, figure). Outputs go to out/.
set -euo pipefail
cd "$(dirname "$0")/.."

bash .ci/deps.sh
# dsarl-fil is built later, around the kernel this run generates.
cmake --preset release -DDSARL_FIL_KERNEL= >/dev/null
cmake --build --preset release

dsarl=build/release/host_tools/dsarl
mkdir -p out
for setting in invisible visible; do
  for reward in crowdnav paper; do
    echo
    "$dsarl" eval --policy orca --setting "$setting" --reward "$reward" --cases 500 \
      --json "out/orca_${setting}_${reward}.json"
  done
done
echo
"$dsarl" sim --policy orca --setting invisible --case 0 \
  --trajectory out/orca_invisible_case0.csv --figure out/orca_invisible_case0.svg

model=weights/dsarl_invisible.json
for precision in q16 q8w16; do
  echo
  "$dsarl" codegen "$model" --out out/generated --precision "$precision"
done
echo
"$dsarl" compare --policy "$model" --cases 50 --json out/compare_dsarl_invisible.json
for engine in float q16; do
  echo
  "$dsarl" eval --policy "$model" --engine "$engine" --cases 500 --json "out/dsarl_invisible_${engine}.json"
done
# The distilled student (docs/training.md), the network that fits a Cortex-M4's
# period: its q16 kernel for 16 humans and its rows.
student=weights/dsarl_student_invisible.json
echo
"$dsarl" codegen "$student" --out out/generated --precision q16 --max-humans 16
echo
"$dsarl" eval --policy "$student" --engine float --cases 500 --json out/dsarl_student_invisible_float.json
echo
"$dsarl" eval --policy "$student" --engine q16 --max-humans 16 --cases 500 --json out/dsarl_student_invisible_q16.json
# Firmware in the loop: the firmware built with the student's generated q16
# kernel (out/generated/dsarl_student_invisible_q16.cpp), fed by the plant
# over the in-process CAN bus (lockstep), compared case by case with the
# in-process run of the same weights quantized in memory, at the frames'
# quantization; every frame logged.
kernel="$PWD/out/generated/dsarl_student_invisible_q16"
echo
echo "building the firmware (dsarl-fil) with the generated kernel $kernel.cpp"
cmake --preset release -DDSARL_FIL_KERNEL="$kernel" >/dev/null
cmake --build --preset release --target dsarl-fil
build/release/host_tools/dsarl-fil --policy "$student" --cases 500 --log out/fil_bus.log --figure out/fil_case0.svg \
  --json out/fil_dsarl_student_invisible.json
"$dsarl" decode out/fil_bus.log > out/fil_bus_decoded.txt
echo "decoded bus log: out/fil_bus_decoded.txt; summary:"
tail -n 13 out/fil_bus_decoded.txt
echo
echo "main: done; results in out/ (generated kernels and reports in out/generated/, bus log out/fil_bus.log)"
