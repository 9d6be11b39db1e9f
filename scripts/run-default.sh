#!/usr/bin/env bash
# Installs what is missing, builds, and runs the default pipeline (simulated comb; no data needed).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
out=out/default
build/bin/combmap run pipelines/default.yaml --out "$out"
cat <<EOT

What the run produced ($out/):
  map/latest.cmap, map/scan_*.cmap   the semantic map after every scan  (build/bin/combmap map show $out/map)
  pictures/                          the spatial, semantic and debug views of the final map
  colony_counts.csv / .png           cells per class after every scan, with a 5-day forecast
  observations_per_cell.png          how often each cell was seen
  markers.bag                        RViz markers (scripts/view-in-rviz.sh $out)
  map_diagnostics.md                 tiles/detections registered and rejected, cells excluded
  map_metrics.txt                    the map scored against the simulator's truth:
EOT
sed 's/^/    /' "$out/map_metrics.txt"
