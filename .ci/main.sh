#!/usr/bin/env bash
# The main job: install what is missing, build (release), then run the
# pipeline that exists so far: the ORCA rows of the paper's Tables 1 and 2 over
# CrowdNav's 500 test cases, with CrowdNav's reward and the paper's, plus one
# trajectory figure. Outputs go to out/.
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
echo
echo "main: done; results in out/"
