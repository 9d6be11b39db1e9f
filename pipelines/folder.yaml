# Recorded scans from a folder (image files + manifest.csv, docs/recordings.md) through the CHT
# detector; counts per tile. Point it at your recording:
#   combmap run pipelines/folder.yaml --set gantry.manifest=/data/2023-10-08/manifest.csv
version: 1
max_in_flight: 8
nodes:
  - id: gantry
    stage: gantry.folder
    params: {manifest: recording/manifest.csv}
  - id: detect
    stage: detect_cht.hough
    inputs: {tile: gantry/tile}
    concurrency: 2
  - id: counts
    stage: example.count_csv
    inputs: {detections: detect/detections}
    params: {file: open_cell_counts.csv}
