# A small simulated map run for the resume test: 2 days, 2 scans a day, a 3 x 3-tile region,
# CHT detections, spatial registration (no model files needed).
version: 1
max_in_flight: 4
nodes:
  - id: gantry
    stage: gantry.sim
    params: {side: 0, season_days: 2.5, scans_per_day: 2, bee_coverage: 0.05, seed: 5,
             scan_region_side0_mm: [100, 50, 230, 150], odometry_profile: fixed}
  - id: detect
    stage: detect_cht.hough
    inputs: {tile: gantry/tile}
    concurrency: 2
  - id: map
    stage: map.update
    inputs: {tile: gantry/tile, detections: detect/detections}
    params: {initial_scans: 2, initial_criterion: spatial, update_criterion: spatial}
  - id: counts
    stage: map.counts
    inputs: {map: map/map, forecast: map/forecast}
    params: {samples: 200, plot: false}
