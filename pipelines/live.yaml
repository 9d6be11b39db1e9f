# The live gantry: drives the XY table over serial along the snake path, grabs a frame per stop,
# records the scans as a folder (record_folder) and as a bag (the record node) while detecting.
# docs/live-gantry.md has the wiring; try it against the emulated table first.
version: 1
season_epoch: 2026-05-01T00:00:00Z   # the season's start (set yours): time_days counts from it, the bag's stamps are real
max_in_flight: 4
nodes:
  - id: gantry
    stage: gantry.live
    params: {device: /dev/ttyUSB0, capture: "0", scans: 1, record_folder: recording}
  - id: record
    stage: gantry.record_rosbag
    inputs: {tile: gantry/tile}
    params: {bag: scans.bag}
  - id: detect
    stage: detect_cht.hough
    inputs: {tile: gantry/tile}
  - id: counts
    stage: example.count_csv
    inputs: {detections: detect/detections}
