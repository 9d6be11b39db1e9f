#!/bin/sh
# CI smoke test of train.py: exports a tiny classification dataset with the simulator, runs one
# training iteration, the ONNX export, the OpenCV DNN check and the confusion-matrix CSV, and
# reads that CSV back with the filter (`combmap filter matrix --set confusion_matrix_path=...`).
# Usage: smoke_test.sh PATH/TO/combmap WORK_DIR        (exit 77 = skipped: no torch)
set -eu
combmap=$1
work=$2
here=$(cd "$(dirname "$0")" && pwd)
if ! /usr/bin/python3 -c "import torch, cv2, onnx" 2>/dev/null; then
  echo "SKIP: /usr/bin/python3 lacks torch, cv2 or onnx (apt-get install python3-torch python3-opencv python3-onnx)"
  exit 77
fi
rm -rf "$work"
"$combmap" dataset export --kind classification --out "$work/data" --seed 3 \
  --set season_days=2 --set days=2 --set image_width_px=320 --set image_height_px=240 --set tile_overlap=0.2 \
  --set 'scan_region_side0_mm=[150,80,230,130]' --set max_tiles_per_scan=6 --set split_region_mm=8
/usr/bin/python3 "$here/train.py" --data "$work/data/classification" --out "$work/out" --batch 4 --iters 1 \
  --width 8 --threads 1 --limit 40
test -s "$work/out/cell_classifier.onnx"
test -s "$work/out/cell_classifier.yaml"
test -s "$work/out/cell_classifier_confusion.csv"
"$combmap" filter matrix --set "confusion_matrix_path=$work/out/cell_classifier_confusion.csv" --out "$work/filter" >/dev/null
echo "smoke test passed"
