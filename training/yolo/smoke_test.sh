#!/bin/sh
# CI smoke test of train.py: exports a tiny detection dataset with the simulator, runs one
# training iteration, the ONNX export and the OpenCV DNN check.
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
"$combmap" dataset export --kind detection --out "$work/data" --seed 3 \
  --set season_days=1 --set days=1 --set image_width_px=320 --set image_height_px=240 --set tile_overlap=0.2 \
  --set 'scan_region_side0_mm=[150,80,230,130]' --set max_tiles_per_scan=6
# Training selects on val and never reads test (issue 19): without the test split it must still run.
test -s "$work/data/detection/annotations/test.json"
rm -rf "$work/data/detection/annotations/test.json" "$work/data/detection/images/test"
/usr/bin/python3 "$here/train.py" --data "$work/data/detection" --out "$work/out" --image-scale 0.5 \
  --crop-px 96 --batch 4 --iterations 1 --export-size 128x160 --threads 1
test -s "$work/out/cell_yolo.onnx"
test -s "$work/out/cell_yolo.pt"
grep -q "selected on val" "$work/out/cell_yolo_train.log"  # chosen on the val split, never test
echo "smoke test passed"
