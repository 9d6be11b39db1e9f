# Recorded scans from a ROS 1 bag, topics as the Scanning Bee recordings name them
# (docs/recordings.md), with the camera's strong barrel distortion undone from its
# CameraInfo. Point it at your bag:
#   combmap run pipelines/rosbag.yaml --set gantry.bag=/data/scan.bag
version: 1
season_epoch: 2026-05-01T00:00:00Z   # the season's start (set yours): time_days = (stamp - it) / 86400 s
max_in_flight: 8
nodes:
  - id: gantry
    stage: gantry.rosbag
    params:
      bag: scans.bag
      image_topic: /hive_2/xy_0/camera/image_mono/compressed
      position_topic: /hive_2/xy_0/xy_position
      position_units: m
      camera_info_topic: /hive_2/xy_0/camera/camera_info
  - id: detect
    stage: detect_cht.hough
    inputs: {tile: gantry/tile}
    concurrency: 2
  - id: counts
    stage: example.count_csv
    inputs: {detections: detect/detections}
    params: {file: open_cell_counts.csv}
