#!/usr/bin/env bash
# Configures and builds combmap into build/ (or $COMBMAP_BUILD_DIR). Extra arguments go to cmake,
# e.g. scripts/build.sh -DCOMBMAP_SANITIZE=ON.
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${COMBMAP_BUILD_DIR:-build}
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@"
cmake --build "$build_dir" --parallel "$(nproc)"
