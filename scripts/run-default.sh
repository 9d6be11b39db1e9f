#!/usr/bin/env bash
# Installs what is missing, builds, and runs the default pipeline (simulated comb; no data needed).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
build/bin/combmap run pipelines/default.yaml --out out/default
