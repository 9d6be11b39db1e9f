#!/bin/sh
# CI smoke test of train.py: exports a tiny classification dataset with the simulator, runs one
# training iteration, the ONNX export, the OpenCV DNN check and the confusion-matrix CSV, and
# reads that CSV back with the filter (`combmap filter matrix --set confusion_matrix_path=...`);
# then fine-tunes that net with real crops (--real) cut by `combmap dataset from-real` from a
# marked comb it draws, and from a second drawn comb marked in marked_cells.json with its image
# kept apart (`from-real --images`, as the shared gantry tiles are): two --real folders, the second
# weighted 0.25 (--real-folder-weight; a count that does not match the folders is refused).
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

# --real: two marked combs drawn here (open cells dark discs, capped ones light): one in the
# biorobotics format, one in marked_cells.json (open_cell / capped_cell / cell_under_bee, one site
# under a "bee", left out of the crops) with its image kept apart, as the shared gantry tiles are.
# Both are cut by `combmap dataset from-real`, then the net above is fine-tuned on the two.
mkdir -p "$work/real" "$work/real2/marks" "$work/real2/images"
/usr/bin/python3 - "$work" <<'PY'
import json, sys, cv2, numpy as np
work = sys.argv[1]

def comb(shape, rows, cols, background, grey_at):
    """A drawn comb: discs of grey_at(row, col) on a lattice of 5.3 mm at 64 px; their centres."""
    img, centres = np.full(shape, background, np.uint8), []
    for row in range(rows):
        for col in range(cols):
            x, y = 50 + 64 * col + (32 if row % 2 else 0), 45 + 55.4 * row
            cv2.circle(img, (round(x), round(y)), 27, grey_at(row, col), -1)
            centres.append((row, col, x, y))
    return img, centres

img, centres = comb((420, 560), 6, 8, 150, lambda row, col: 200 if col >= 4 else 50)
cv2.imwrite(work + "/real/comb.png", img)
json.dump([{"center_x": x, "center_y": y, "radius": 27, "label": "unlabeled"} for _, _, x, y in centres],
          open(work + "/real/comb.json", "w"))

category = lambda row, col: 3 if (row, col) == (0, 0) else 2 if row >= 2 else 1
img, centres = comb((300, 400), 4, 5, 120, lambda row, col: {1: 40, 2: 210, 3: 90}[category(row, col)])
cv2.imwrite(work + "/real2/images/comb2.png", img)
anns = [{"id": i + 1, "image_id": 1, "category_id": category(row, col), "bbox": [x - 29, y - 29, 58, 58]}
        for i, (row, col, x, y) in enumerate(centres)]
json.dump({"images": [{"id": 1, "file_name": "comb2.png", "scale_um_per_px": 82.8}], "annotations": anns,
           "categories": [{"id": 1, "name": "open_cell"}, {"id": 2, "name": "capped_cell"}, {"id": 3, "name": "cell_under_bee"}]},
          open(work + "/real2/marks/marked_cells.json", "w"))
PY
"$combmap" dataset from-real "$work/real" --out "$work/realcrops" --split 0.5,0.5,0 --split-region-mm 8 --scale-factors 0.9,1
test "$(tail -n +2 "$work/realcrops/train/labels.csv" | wc -l)" -gt 0
test "$(tail -n +2 "$work/realcrops/val/labels.csv" | wc -l)" -gt 0
"$combmap" dataset from-real "$work/real2/marks" --images "$work/real2/images" --out "$work/realcrops2" --split 1,0,0
# 19 cells in view (the one under the bee is not cut): 10 capped (rows 2-3), 9 open
test "$(tail -n +2 "$work/realcrops2/train/labels.csv" | wc -l)" -eq 19
test "$(tail -n +2 "$work/realcrops2/train/labels.csv" | grep -c ',1$')" -eq 10
/usr/bin/python3 "$here/train.py" --data "$work/data/classification" --out "$work/out_real" --batch 4 --iters 2 \
  --threads 1 --limit 40 --init "$work/out/cell_classifier.onnx" --lr 1e-4 --real "$work/realcrops" \
  --real "$work/realcrops2" --real-folder-weight 1 --real-folder-weight 0.25 --real-batch 4 --eval-every 1 \
  --eval-sim-crops 20 > "$work/out_real.log"
# the two train splits pooled; only the first folder has val crops
n_train=$(( $(tail -n +2 "$work/realcrops/train/labels.csv" | wc -l) + 19 ))
grep -q "realcrops2: train $n_train (" "$work/out_real.log"
grep -q "checkpoint 2: real val capped->capped .* (realcrops [0-9.-]* / [0-9.-]*);" "$work/out_real.log"
grep -q "exporting checkpoint" "$work/out_real.log"
grep -q "folder weights \[1.0, 0.25\]" "$work/out_real.log"
# the weight scales each crop's loss term: weights 1 give the plain mean, a folder at 0 adds nothing
/usr/bin/python3 - "$here" <<'PY'
import sys, torch
sys.path.insert(0, sys.argv[1])
from train import capped_loss
logits, capped = torch.randn(6, 7, generator=torch.Generator().manual_seed(1)), torch.tensor([1., 1., 1., 0., 0., 0.])
ones, half_off = torch.ones(6), torch.tensor([1., 0., 1., 1., 0., 1.])
per_crop = torch.stack([capped_loss(logits[i:i + 1], capped[i:i + 1], ones[i:i + 1]) for i in range(6)])
assert torch.allclose(capped_loss(logits, capped, ones), per_crop.mean())
assert torch.allclose(capped_loss(logits, capped, half_off), (per_crop * half_off).mean())
assert torch.allclose(capped_loss(logits, capped, 0.3 * ones), 0.3 * per_crop.mean())
PY
# a weight per folder or none: two folders with one weight is refused, naming the flag
if /usr/bin/python3 "$here/train.py" --data "$work/data/classification" --out "$work/out_bad" --iters 1 --batch 4 \
    --threads 1 --limit 40 --init "$work/out/cell_classifier.onnx" --real "$work/realcrops" --real "$work/realcrops2" \
    --real-folder-weight 0.5 > "$work/out_bad.log" 2>&1; then
  echo "train.py accepted one --real-folder-weight for two --real folders"; exit 1
fi
grep -q "error: --real-folder-weight" "$work/out_bad.log"
/usr/bin/python3 -c "import json, sys; m = json.load(open(sys.argv[1])); assert m['real']['val']['crops'] > 0 and len(m['checkpoints']) == 3 and m['real']['folder_weights'] == [1.0, 0.25]" \
  "$work/out_real/cell_classifier_metrics.json"
test -s "$work/out_real/cell_classifier.onnx"
echo "smoke test passed"
