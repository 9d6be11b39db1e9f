# The run the review tests look at (ctest review.run makes it): the default pipeline's method on a
# smaller patch of comb side 0 (about 140 x 90 mm, 2 x 2 tiles a scan), scanned twice a day for two
# days; the first two scans build the initial map, so the history holds three maps. A viewer.review
# node saves each mapped scan's tile pyramid and its detections by cell.
version: 1
description: review tests - a small simulated patch with tile pyramids and observations
max_in_flight: 8
nodes:
  - id: gantry
    stage: gantry.sim
    params: {side: 0, season_days: 2, scans_per_day: 2, bee_coverage: 0.3, seed: 3,
             scan_region_side0_mm: [120, 60, 260, 150]}
  - id: detect
    stage: detect_yolo.onnx
    inputs: {tile: gantry/tile}
    params: {model: cell_yolo.onnx, confidence_threshold: 0.4}
  - id: describe
    stage: describe_cells.xresnet
    inputs: {tile: gantry/tile, detections: detect/detections}
    params: {model: cell_descriptor.onnx}
  - id: classify
    stage: classify.xresnet
    inputs: {tile: gantry/tile, detections: detect/detections}
    params: {model: cell_classifier_w16.onnx}
  - id: map
    stage: map.update
    inputs: {tile: gantry/tile, detections: detect/detections,
             descriptors: describe/descriptors, classes: classify/classes}
    params: {initial_scans: 2, update_criterion: weighted_visual,
             confusion_matrix_path: cell_classifier_w16_confusion.csv}
  - id: counts
    stage: map.counts
    inputs: {map: map/map, forecast: map/forecast}
    params: {comb_width_mm: 140, comb_height_mm: 90}
  - id: review
    stage: viewer.review
    inputs: {map: map/map, tile: gantry/tile, positions: map/positions, detections: detect/detections, classes: classify/classes}
