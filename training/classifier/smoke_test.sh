#!/bin/sh
# CI smoke test of train.py: exports a tiny classification dataset with the simulator, runs one
# training iteration, the ONNX export, the OpenCV DNN check and the confusion-matrix CSV, and
# reads that CSV back with the filter (`combmap filter matrix --set confusion_matrix_path=...`);
# then fine-tunes that net with real crops (--real) cut by `combmap dataset from-real` from a
# marked comb it draws.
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

# --real: a marked comb drawn here (biorobotics format: open cells dark discs, capped ones light),
# cut by `combmap dataset from-real`, then fine-tuning from the net above with checkpoints.
mkdir -p "$work/real"
/usr/bin/python3 - "$work/real" <<'PY'
import json, sys, cv2, numpy as np
img = np.full((420, 560), 150, np.uint8)
cells = []
for row in range(6):
    for col in range(8):
        x, y = 50 + 64 * col + (32 if row % 2 else 0), 45 + 55.4 * row
        capped = col >= 4
        cv2.circle(img, (round(x), round(y)), 27, 200 if capped else 50, -1)
        cells.append({"center_x": x, "center_y": y, "radius": 27, "label": "unlabeled"})
cv2.imwrite(sys.argv[1] + "/comb.png", img)
json.dump(cells, open(sys.argv[1] + "/comb.json", "w"))
PY
"$combmap" dataset from-real "$work/real" --out "$work/realcrops" --split 0.5,0.5,0 --split-region-mm 8 --scale-factors 0.9,1
test "$(tail -n +2 "$work/realcrops/train/labels.csv" | wc -l)" -gt 0
test "$(tail -n +2 "$work/realcrops/val/labels.csv" | wc -l)" -gt 0
/usr/bin/python3 "$here/train.py" --data "$work/data/classification" --out "$work/out_real" --batch 4 --iters 2 \
  --threads 1 --limit 40 --init "$work/out/cell_classifier.onnx" --lr 1e-4 --real "$work/realcrops" --real-batch 4 \
  --eval-every 1 --eval-sim-crops 20 > "$work/out_real.log"
grep -q "checkpoint 2: real val capped->capped" "$work/out_real.log"
grep -q "exporting checkpoint" "$work/out_real.log"
/usr/bin/python3 -c "import json, sys; m = json.load(open(sys.argv[1])); assert m['real']['val']['crops'] > 0 and len(m['checkpoints']) == 3" \
  "$work/out_real/cell_classifier_metrics.json"
test -s "$work/out_real/cell_classifier.onnx"
echo "smoke test passed"
