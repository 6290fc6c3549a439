#!/usr/bin/env bash
# Fails if any C++ file in the tree differs from .clang-format's style.
# Generated golden kernels (tests/codegen/golden/) are the emitter's output,
# compared byte for byte, and are not ours to reformat.
set -euo pipefail
cd "$(dirname "$0")/.."
git ls-files -z '*.cpp' '*.hpp' ':!:tests/codegen/golden/*' | xargs -0 clang-format --dry-run --Werror
echo "format: $(git ls-files '*.cpp' '*.hpp' ':!:tests/codegen/golden/*' | wc -l) C++ files match .clang-format"
