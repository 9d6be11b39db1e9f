# The default pipeline: runs with no data at hand. Two simulated days of side 0 (two scans a
# day, 90 tiles a scan) through the example dark-spot detector, counting open cells per tile.
# Detectors, registration and the map replace the example stages as their issues land.
version: 1
description: simulated comb, open-cell counts per tile
max_in_flight: 8
nodes:
  - id: gantry
    stage: gantry.sim
    params: {side: 0, season_days: 2, scans_per_day: 2, bee_coverage: 0.3, seed: 1}
  - id: spots
    stage: example.dark_spots
    inputs: {tile: gantry/tile}
    concurrency: 2
    params: {threshold: 60, min_radius_mm: 1.2, max_radius_mm: 3.5}
  - id: counts
    stage: example.count_csv
    inputs: {detections: spots/detections}
    params: {file: open_cell_counts.csv}
variants:
  spots:
    strict: {params: {threshold: 45, min_radius_mm: 1.6, max_radius_mm: 3.2}}
