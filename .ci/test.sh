#!/usr/bin/env bash
# Every test: install what is missing, check the C++ style, build with
# AddressSanitizer and UBSan, run the whole suite with CTest (it ends with a
# time summary per label: unit, integration, codegen, target, vcan, fuzz);
# then the libFuzzer targets (clang, preset fuzz), each for a short fixed
# number of executions on its seed corpus.
set -euo pipefail
cd "$(dirname "$0")/.."

bash .ci/deps.sh
bash .ci/format_check.sh
cmake --preset asan >/dev/null
cmake --build --preset asan
ctest --preset asan -j2
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
ctest --preset fuzz
echo "test: every step passed in ${SECONDS} s"
