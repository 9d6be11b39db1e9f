#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh "$@"
# Only read by sanitizer builds (-DCOMBMAP_SANITIZE=ON): leaks in third-party camera libraries.
export LSAN_OPTIONS="suppressions=$PWD/tests/lsan.supp:print_suppressions=0"
ctest --test-dir "${COMBMAP_BUILD_DIR:-build}" --output-on-failure --timeout 900
