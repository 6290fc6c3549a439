#!/usr/bin/env bash
# Every test: install what is missing, build with AddressSanitizer and UBSan,
# run the whole suite with CTest.
set -euo pipefail
cd "$(dirname "$0")/.."

bash .ci/deps.sh
cmake --preset asan >/dev/null
cmake --build --preset asan
ctest --preset asan -j2
