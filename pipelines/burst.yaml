# Bursts at a stop (docs/recordings.md, "Bursts at a stop"): the simulated gantry takes 5 frames
# at each stop, 1.07 s apart, while bees walk on; gantry.sim makes each stop's tile with burst_fuse
# (first frame, sharpest frame, per-pixel median, the frames' consensus) as gantry.folder and
# gantry.rosbag do. YOLO
# (the default pipeline's detector) on a 6 x 6-tile patch of side 0, held-out world 102.
#   combmap compare pipelines/burst.yaml --variants base,sharpest,median,consensus
version: 1
description: simulated bursts of 5 frames per stop, fused four ways, YOLO detection counted and scored
max_in_flight: 8
nodes:
  - id: gantry
    stage: gantry.sim
    params: {side: 0, max_scans: 1, season_days: 1, bee_coverage: 0.35, seed: 102,
             scan_region_side0_mm: [60, 30, 360, 190], missing_tile_probability: 0,
             frames_per_stop: 5, seconds_per_tile: 6, burst_fuse: first}
  - id: detect
    stage: detect_yolo.onnx
    inputs: {tile: gantry/tile}
    concurrency: 1
    params: {model: cell_yolo.onnx, confidence_threshold: 0.4}
  - id: counts
    stage: example.count_csv
    inputs: {detections: detect/detections}
    params: {file: cell_counts.csv}
  - id: score
    stage: eval.detection
    inputs: {tile: gantry/tile, detections: detect/detections}
# A variant's params replace the node's: each repeats the gantry's.
variants:
  gantry:
    sharpest:
      params: {side: 0, max_scans: 1, season_days: 1, bee_coverage: 0.35, seed: 102,
               scan_region_side0_mm: [60, 30, 360, 190], missing_tile_probability: 0,
               frames_per_stop: 5, seconds_per_tile: 6, burst_fuse: sharpest}
    median:
      params: {side: 0, max_scans: 1, season_days: 1, bee_coverage: 0.35, seed: 102,
               scan_region_side0_mm: [60, 30, 360, 190], missing_tile_probability: 0,
               frames_per_stop: 5, seconds_per_tile: 6, burst_fuse: median}
    consensus:
      params: {side: 0, max_scans: 1, season_days: 1, bee_coverage: 0.35, seed: 102,
               scan_region_side0_mm: [60, 30, 360, 190], missing_tile_probability: 0,
               frames_per_stop: 5, seconds_per_tile: 6, burst_fuse: consensus}
