# The default pipeline (the README's first command): the whole method on simulated scans, no
# data needed. A 3 x 2-tile patch of comb side 0 (about 200 x 110 mm, ~700 cells) is scanned
# twice a day for 5 days with realistic bad odometry (the 2023 profile, offsets up to ~8 mm) and
# bees on 30 % of the comb. Every tile: YOLO detection, cell descriptors and content classes;
# the first 5 scans build the initial map, every later tile is registered to it (weighted
# visual criterion) and merged, with the Bayes filter on every cell. Outputs in out/default/:
# the map after every scan (map/), colony counts (colony_counts.csv/.png), pictures of the map
# (pictures/), RViz markers (markers.bag) and the map's score against the simulator's truth
# (map_metrics.txt). `combmap compare pipelines/default.yaml --variants base,open_only,cht,spatial`
# swaps the detector or the registration criterion on the same scans.
version: 1
season_epoch: 2026-05-01T00:00:00Z   # time_days 0 (combmap map export prints times as ISO-8601 UTC from it)
description: simulated comb patch, 5 days, full method -> semantic map, counts, pictures
max_in_flight: 8
nodes:
  - id: gantry
    stage: gantry.sim
    # World seed 102: held out, no shipped model saw it (docs/datasets.md, "Worlds").
    params: {side: 0, season_days: 5, scans_per_day: 2, bee_coverage: 0.3, seed: 102,
             scan_region_side0_mm: [110, 55, 310, 165]}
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
    # The phantom rule (docs/map.md, "Phantoms by source") is off on this 5-day patch: measured
    # 2026-12-25 it costs 97.6 -> 92.9 % of all cells mapped for 9 -> 6 spurious cells here (few
    # views per cell); the week (week.yaml) keeps it on. Variant phantom_rule turns it on.
    params: {initial_scans: 5, update_criterion: weighted_visual,
             confusion_matrix_path: cell_classifier_w16_confusion.csv,
             lattice_min_detection_rate: 0, recheck_confirmed: false}
  - id: counts
    stage: map.counts
    inputs: {map: map/map, forecast: map/forecast}
    params: {comb_width_mm: 200, comb_height_mm: 110}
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
  map:
    # A detector of open cells never detects a cell capped later: confirmed cells stay for good.
    open_only: {params: {initial_scans: 5, update_criterion: weighted_visual,
                         confusion_matrix_path: cell_classifier_w16_confusion.csv, recheck_confirmed: false}}
    cht: {params: {initial_scans: 5, update_criterion: weighted_visual,
                   confusion_matrix_path: cell_classifier_w16_confusion.csv, recheck_confirmed: false}}
    frcnn: {params: {initial_scans: 5, update_criterion: weighted_visual,
                     confusion_matrix_path: cell_classifier_w16_confusion.csv, recheck_confirmed: false}}
    phantom_rule: {params: {initial_scans: 5, update_criterion: weighted_visual,
                            confusion_matrix_path: cell_classifier_w16_confusion.csv}}
    spatial: {params: {initial_criterion: spatial, update_criterion: spatial,
                       confusion_matrix_path: cell_classifier_w16_confusion.csv,
                       lattice_min_detection_rate: 0, recheck_confirmed: false}}
    visual: {params: {update_criterion: visual, confusion_matrix_path: cell_classifier_w16_confusion.csv,
                      lattice_min_detection_rate: 0, recheck_confirmed: false}}
    # The thesis's temporal filter (fixed stage lengths, slow stores, sensor noise 0.1) instead of
    # the variable model (docs/filter.md).
    thesis_filter: {params: {initial_scans: 5, update_criterion: weighted_visual,
                             confusion_matrix_path: cell_classifier_w16_confusion.csv,
                             model: thesis, sensor_noise: 0.1, lattice_min_detection_rate: 0,
                             recheck_confirmed: false}}
