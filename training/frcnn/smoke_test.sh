#!/bin/sh
# ctest training.frcnn_smoke: one training iteration of train.py on a tiny simulated detection
# dataset, then export.py on its checkpoint. Usage: smoke_test.sh COMBMAP_BINARY WORK_DIR
# (exit 77 = skipped: no torch; ctest reports it as skipped)
set -e
combmap="$1"
work="$2"
here="$(cd "$(dirname "$0")" && pwd)"
if ! /usr/bin/python3 -c "import torch, torchvision, onnx, cv2" 2>/dev/null; then
  echo "SKIPPED: /usr/bin/python3 lacks torch, torchvision, onnx or cv2 (Debian python3-torch, python3-torchvision, python3-onnx, python3-opencv)"
  exit 77
fi
rm -rf "$work"
"$combmap" dataset export --kind detection --out "$work/ds" --seed 3 \
  --set season_days=2 --set days=1 --set image_width_px=320 --set image_height_px=240 --set tile_overlap=0.2 \
  --set 'scan_region_side0_mm=[150,80,230,130]' --set max_tiles_per_scan=6 --set split=[0.5,0.25,0.25]
# Training selects on val and never reads test (issue 19): without the test split it must still run.
test -s "$work/ds/detection/annotations/test.json"
rm -rf "$work/ds/detection/annotations/test.json" "$work/ds/detection/images/test"
/usr/bin/python3 "$here/train.py" --data "$work/ds/detection" --out "$work/run" --iterations 1 --batch 1 \
  --max-images 2 --min-size 240 --max-size 320
test -s "$work/run/selected.pth"  # the val split was scored and the best kept
grep -q "selected on val" "$work/run/log.txt"
/usr/bin/python3 "$here/export.py" --weights "$work/run/selected.pth" --out "$work/model/smoke"
test -s "$work/model/smoke_backbone.onnx"
test -s "$work/model/smoke_box_head.onnx"
grep -q "min_size: 240" "$work/model/smoke.yaml"
echo "frcnn training smoke test passed"
