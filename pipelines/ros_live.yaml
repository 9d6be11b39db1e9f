# Live from ROS 1 topics (docs/ros-live.md): camera images and gantry poses from a running
# system (or `rosbag play` of a recording), paired by time, through the full method; the map's
# markers are published live on /combmap/markers for RViz. launch/live.launch starts it with RViz:
#   ROS_PACKAGE_PATH=$PWD:/usr/share roslaunch combmap live.launch
# or by hand, with a master at $ROS_MASTER_URI:
#   combmap run pipelines/ros_live.yaml --set gantry.image_topic=/camera/image_raw
version: 1
season_epoch: 2026-05-01T00:00:00Z   # the season's start (set yours): time_days = (header stamp - it) / 86400 s
description: live ROS 1 camera and pose topics -> semantic map, counts, RViz markers
max_in_flight: 8
nodes:
  - id: gantry
    stage: gantry.ros_live
    params:
      image_topic: /hive_2/xy_0/camera/image_mono/compressed
      position_topic: /hive_2/xy_0/xy_position
      position_units: m
      scan_start_topic: /combmap/scan_start
      scale_mm_per_px: 0.033
  - id: detect
    stage: detect_yolo.onnx
    inputs: {tile: gantry/tile}
    concurrency: 2
    params: {model: cell_yolo.onnx, confidence_threshold: 0.4}
  - id: describe
    stage: describe_cells.xresnet
    inputs: {tile: gantry/tile, detections: detect/detections}
    concurrency: 2
    params: {model: cell_descriptor.onnx}
  - id: classify
    stage: classify.xresnet
    inputs: {tile: gantry/tile, detections: detect/detections}
    concurrency: 2
    params: {model: cell_classifier_w16.onnx}
  - id: map
    stage: map.update
    inputs: {tile: gantry/tile, detections: detect/detections,
             descriptors: describe/descriptors, classes: classify/classes}
    params: {initial_scans: 1, update_criterion: weighted_visual,
             confusion_matrix_path: cell_classifier_w16_confusion.csv}
  - id: counts
    stage: map.counts
    inputs: {map: map/map, forecast: map/forecast}
  - id: rviz
    stage: viewer.rviz
    inputs: {map: map/map}
    params: {bag: markers.bag, topic: /combmap/markers, publish_live: true}
