# The default pipeline on real comb texture (issue 15, docs/simulator.md "Real-texture comb"): the
# comb is a real bee-free photo, 20240613_cam-1 of ../shared/data/real/biorobotics-cells (Sturm
# 2025, MIT; held out: no shipped model saw it), whose 654 marked cells are the truth. The
# simulator scans it along its snake path with the 2023 odometry errors and draws bees over it;
# registration, detection, lattice, descriptors, classifier, map and scoring run as in
# default.yaml. Needs the shared data: without it the gantry refuses to start, naming the path
# ("surface_image = '...': no such file"). Outputs in out/real_texture/ (map_metrics.txt; the
# register node's registration errors in run_summary.json).
#   combmap run pipelines/real_texture.yaml
#   combmap compare pipelines/real_texture.yaml --variants base,no_bees,cam2,simulated
# The photo is 1701 x 1300 px at 0.0903 mm/px (its lattice's 58.7 px spacing taken as 5.3 mm), so
# 153.6 x 117.4 mm: a real gantry tile (1920 x 1080 px at 67 um/px, 129 x 72 mm) would nearly
# fill it. The tiles are 640 x 480 px at 0.09 mm/px (57.6 x 43.2 mm), 66 % overlap: 6 x 6 = 36 per
# scan, each point seen by about 3 x 3 tiles as on the simulated comb's 90-tile scans.
version: 1
season_epoch: 2026-05-01T00:00:00Z
description: real comb photo as the comb surface, 5 days, full method -> map scored against the photo's marks
max_in_flight: 8
nodes:
  - id: gantry
    stage: gantry.sim
    # Seed 102 draws the bees, odometry and lighting (the comb is the photo).
    params: {surface_image: ../../shared/data/real/biorobotics-cells/20240613_cam-1.png,
             num_sides: 1, side: 0, season_days: 5, scans_per_day: 2, bee_coverage: 0.3, seed: 102,
             image_width_px: 640, image_height_px: 480, scale_mm_per_px: 0.09, tile_overlap: 0.66,
             scan_region_side0_mm: [1, 1, 152, 116]}
  - id: register
    stage: register_ncc.scan
    inputs: {tile: gantry/tile}
    params: {search_window_mm: 1.3, global_least_squares: true}
  - id: detect
    stage: detect_yolo.onnx
    inputs: {tile: gantry/tile}
    concurrency: 2
    params: {model: cell_yolo.onnx, confidence_threshold: 0.4}
  - id: lattice
    stage: lattice.complete
    inputs: {tile: gantry/tile, detections: detect/detections}
  - id: describe
    stage: describe_cells.xresnet
    inputs: {tile: gantry/tile, detections: lattice/detections}
    concurrency: 2
    params: {model: cell_descriptor.onnx}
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
  - id: score
    stage: eval.map
    inputs: {tile: gantry/tile, map: map/map, forecast: map/forecast}
variants:
  gantry:
    # The same scans without bees: what occlusion costs on real texture.
    no_bees: {params: {surface_image: ../../shared/data/real/biorobotics-cells/20240613_cam-1.png,
                       num_sides: 1, side: 0, season_days: 5, scans_per_day: 2, bee_coverage: 0, seed: 102,
                       image_width_px: 640, image_height_px: 480, scale_mm_per_px: 0.09, tile_overlap: 0.66,
                       scan_region_side0_mm: [1, 1, 152, 116]}}
    # The other photo (0.100 mm/px, 797 cells): cell_yolo.onnx was fine-tuned on it, so its figures
    # are not held out (models/cell_yolo.md).
    cam2: {params: {surface_image: ../../shared/data/real/biorobotics-cells/20240603_cam-2.png,
                    num_sides: 1, side: 0, season_days: 5, scans_per_day: 2, bee_coverage: 0.3, seed: 102,
                    image_width_px: 640, image_height_px: 480, scale_mm_per_px: 0.09, tile_overlap: 0.66,
                    scan_region_side0_mm: [1, 1, 152, 116]}}
    # The same tiles, scans and bees over a simulated comb (world 102, a patch away from its frame):
    # the purely simulated figures these are compared with.
    simulated: {params: {num_sides: 1, side: 0, season_days: 5, scans_per_day: 2, bee_coverage: 0.3, seed: 102,
                         image_width_px: 640, image_height_px: 480, scale_mm_per_px: 0.09, tile_overlap: 0.66,
                         scan_region_side0_mm: [135, 50, 286, 165]}}
