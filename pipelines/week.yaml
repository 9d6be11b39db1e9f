# A simulated week of one full comb side (side 0: 90 tiles a scan, 2 scans a day, 2023 odometry,
# bees on 30 % of the comb): the run the map's targets are measured on (docs/map.md, issue 7).
# World seed 101 is held out: no shipped model was trained on it (docs/datasets.md, "Worlds").
# combmap_bench_map runs this file (without pictures, RViz and scoring).
# About 1,260 tiles; on a 2-core machine it takes a while — progress is shown, and
# `combmap run pipelines/week.yaml --resume` continues it after an interruption.
version: 1
season_epoch: 2026-05-01T00:00:00Z   # time_days 0 (combmap map export prints times as ISO-8601 UTC from it)
description: a simulated week of one full comb side, full method, scored against the truth
max_in_flight: 8
# The net stages run two calls at a time on the 2 cores: OpenCV's own parallel loops on top only
# cost CPU (3-4 % a scan, results byte for byte the same: docs/performance.md, "OpenCV's threads").
opencv_threads: 1
nodes:
  - id: gantry
    stage: gantry.sim
    params: {side: 0, season_days: 7, scans_per_day: 2, bee_coverage: 0.3, seed: 101}
  - id: detect
    stage: detect_yolo.onnx
    inputs: {tile: gantry/tile}
    concurrency: 2
    # The map wants precision: a false detection costs a tentative cell, a missed one is seen
    # by the next of the ~9 tiles that view each cell (AP is measured at the stage's 0.1).
    params: {model: cell_yolo.onnx, confidence_threshold: 0.4}
  # Cells no detector found (cappings with faint walls, holes under bees), proposed along the
  # comb's hexagonal lattice (docs/lattice.md); the open_only variant maps open cells only (the thesis).
  - id: lattice
    stage: lattice.complete
    inputs: {tile: gantry/tile, detections: detect/detections}
  - id: describe
    stage: describe_cells.xresnet
    inputs: {tile: gantry/tile, detections: lattice/detections}
    concurrency: 2
    params: {model: cell_descriptor.onnx}
  # The width-16 XResNet-18 (0.71 M parameters): 2.5x faster than the ~2.8 M net of docs/method.md §4.6
  # (cell_classifier.onnx), which keeps a 90-tile scan under a minute on 2 cores
  # (models/cell_classifier.md). For the full net: --set classify.model=cell_classifier.onnx
  # --set map.confusion_matrix_path=cell_classifier_confusion.csv
  - id: classify
    stage: classify.xresnet
    inputs: {tile: gantry/tile, detections: lattice/detections}
    concurrency: 2
    params: {model: cell_classifier_w16.onnx}
  - id: map
    stage: map.update
    inputs: {tile: gantry/tile, detections: lattice/detections,
             descriptors: describe/descriptors, classes: classify/classes}
    params: {initial_scans: 5, update_criterion: weighted_visual,
             confusion_matrix_path: cell_classifier_w16_confusion.csv}
  - id: counts
    stage: map.counts
    inputs: {map: map/map, forecast: map/forecast}
  - id: pictures
    stage: viewer.pictures
    inputs: {map: map/map, tile: gantry/tile, positions: map/positions}
    params: {write: end}
  # What `combmap review` shows under the map (docs/review.md): each mapped scan as a tile pyramid,
  # every detection with its cell and the classifier's output.
  - id: review
    stage: viewer.review
    inputs: {map: map/map, tile: gantry/tile, positions: map/positions, detections: lattice/detections, classes: classify/classes}
  - id: rviz
    stage: viewer.rviz
    inputs: {map: map/map}
    params: {bag: markers.bag, publish_live: false}
  - id: score
    stage: eval.map
    inputs: {tile: gantry/tile, map: map/map, forecast: map/forecast}
variants:
  lattice:
    open_only: {params: {enabled: false}}
  detect:
    # The thesis's open-cell detector, with the lattice off: the map of open cells only.
    open_only: {params: {model: cell_yolo_open.onnx, confidence_threshold: 0.4}}
    cht: {stage: detect_cht.hough, params: {contrast: clahe, denoise: bilateral}}
    frcnn: {stage: detect_frcnn.onnx, params: {model: cell_frcnn_r18.yaml}}
  classify:
    # The classifier's ceiling: the simulator's true class of every detected cell (one-hot), so
    # the filter's and the map's figures show what a perfect classifier would give them.
    true_class: {stage: classify.truth, params: {}}
    # docs/method.md's ~2.8 M net at a season's pace: each cell classified in the one view nearest
    # its tile's centre (the gantry's 10 x 9 grid, 73 % overlap), crops that look unchanged answered
    # from memory. A 90-tile update scan replayed from recorded tiles: 16.2 s on 2 idle cores
    # (docs/performance.md, "The quiet window and the season"), classifying as well as the base's
    # w16 on every view (+0.52 points on four dev worlds, +0.17 on a full side: "Class accuracy
    # with today's filter"). grid_cols x grid_rows must be the gantry's grid.
    method_net_central: {params: {model: cell_classifier.onnx, views: central, grid_cols: 10, grid_rows: 9,
                                  tile_overlap: 0.73, central_margin_mm: 1, reuse_unchanged: true}}
  map:
    # A detector of open cells never detects a cell capped later: confirmed cells stay for good.
    open_only: {params: {initial_scans: 5, update_criterion: weighted_visual,
                         confusion_matrix_path: cell_classifier_w16_confusion.csv, recheck_confirmed: false}}
    cht: {params: {initial_scans: 5, update_criterion: weighted_visual,
                   confusion_matrix_path: cell_classifier_w16_confusion.csv, recheck_confirmed: false}}
    frcnn: {params: {initial_scans: 5, update_criterion: weighted_visual,
                     confusion_matrix_path: cell_classifier_w16_confusion.csv, recheck_confirmed: false}}
    spatial: {params: {initial_criterion: spatial, update_criterion: spatial,
                       confusion_matrix_path: cell_classifier_w16_confusion.csv}}
    visual: {params: {update_criterion: visual, confusion_matrix_path: cell_classifier_w16_confusion.csv}}
    # The map of the classify variant of the same name: the ~2.8 M net's confusion matrix.
    method_net_central: {params: {initial_scans: 5, update_criterion: weighted_visual,
                                  confusion_matrix_path: cell_classifier_confusion.csv}}
    # The thesis's temporal filter (fixed stage lengths, slow stores, sensor noise 0.1) instead of
    # the variable model (docs/filter.md).
    thesis_filter: {params: {initial_scans: 5, update_criterion: weighted_visual,
                             confusion_matrix_path: cell_classifier_w16_confusion.csv,
                             model: thesis, sensor_noise: 0.1}}
