#!/usr/bin/env bash
# The main job: install what is missing, build (release), then run the
# pipeline that exists so far: the ORCA rows of the paper's Tables 1 and 2 over
# CrowdNav's 500 test cases, with CrowdNav's reward and the paper's, one
# trajectory figure, and the shipped DSARL model through the codegen: the
# generated q16 and q8w16 kernels with their reports, the fixed-point engine's
# agreement with the float policy, and its table row. Outputs go to out/.
set -euo pipefail
cd "$(dirname "$0")/.."

bash .ci/deps.sh
cmake --preset release >/dev/null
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
echo
echo "main: done; results in out/ (generated kernels and reports in out/generated/)"
