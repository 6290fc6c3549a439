#!/usr/bin/env bash
# Every test: install what is missing, build with AddressSanitizer and UBSan,
# run the whole suite with CTest; then the libFuzzer targets (clang, preset
# fuzz), each for a short fixed number of executions on its seed corpus.
set -euo pipefail
cd "$(dirname "$0")/.."

bash .ci/deps.sh
cmake --preset asan >/dev/null
cmake --build --preset asan
ctest --preset asan -j2
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
ctest --preset fuzz
