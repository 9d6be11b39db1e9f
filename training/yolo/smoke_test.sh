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

# --real-marks: a marks file in the format `combmap eval real` reads (docs/coco.md), written here
# from the first training tile's cells, the first two made cells under a bee (no box), read back
# by the loader (boxes at the working scale, padded image) and trained on for one iteration.
mkdir -p "$work/marks"
/usr/bin/python3 - "$here" "$work" <<'PY'
import json, sys
from pathlib import Path
import numpy as np
here, work = sys.argv[1], Path(sys.argv[2])
sys.path.insert(0, here)
import train
coco = json.loads((work / "data/detection/annotations/train.json").read_text())
img = coco["images"][0]
cells = [a["bbox"] for a in coco["annotations"] if a["image_id"] == img["id"]]
assert len(cells) >= 4, "the smoke tile has too few cells"
um_per_px = 1000 * img["scale_mm_per_px"]
marks = {"images": [{"id": 7, "file_name": Path(img["file_name"]).name, "scale_um_per_px": um_per_px}],
         "annotations": [{"id": k + 1, "image_id": 7, "bbox": b, "category_id": 3 if k < 2 else 1 + k % 2}
                         for k, b in enumerate(cells)],
         "categories": [{"id": 1, "name": "open_cell"}, {"id": 2, "name": "capped_cell"}, {"id": 3, "name": "cell_under_bee"}]}
(work / "marks/marked_cells.json").write_text(json.dumps(marks))
crop, jitter, working_mm = 96, 0.15, 0.1675
min_side = int(np.ceil(crop / (1 - jitter))) + 1
[(im, t, mask)] = train.load_real_marks(work / "marks/marked_cells.json", work / "data/detection" / Path(img["file_name"]).parent,
                                        working_mm, min_side, print)
f = um_per_px / 1000 / working_mm
h, w = round(img["height"] * f), round(img["width"] * f)
assert im.shape == (max(h, min_side), max(w, min_side)), (im.shape, h, w)  # padded to a crop's source window
assert mask.min() == 255, "every cell is marked: the mask is the whole image"
assert len(t) == len(cells) - 2, "cell_under_bee sites get no box"
top, left = (im.shape[0] - h) // 2, (im.shape[1] - w) // 2
centres = np.array([[b[0] + b[2] / 2, b[1] + b[3] / 2] for b in cells[2:]]) * f + [left, top]
got = np.c_[(t[:, 1] + t[:, 3]) / 2, (t[:, 2] + t[:, 4]) / 2]
whole = t[:, 0] == 0  # clipped boxes of border cells move their centre
assert np.abs(got[whole] - centres[whole]).max() < 0.01, "box centres are the marks at the working scale"
assert np.allclose(t[whole, 3] - t[whole, 1], 2 * 2.4 / working_mm, atol=0.01), "boxes are centre +- 2.4 mm"
print(f"real marks loader: {len(t)} boxes ({int((t[:, 0] == 1).sum())} cut by the border), image {im.shape[1]}x{im.shape[0]}")
PY
/usr/bin/python3 "$here/train.py" --data "$work/data/detection" --out "$work/out-marks" --image-scale 0.5 \
  --crop-px 96 --batch 4 --iterations 1 --export-size 128x160 --threads 1 --val-every 1 --save-checkpoints \
  --real-marks "$work/marks/marked_cells.json" --real-images "$work/data/detection/$(dirname "$(/usr/bin/python3 -c \
  'import json,sys; print(json.load(open(sys.argv[1]))["images"][0]["file_name"])' "$work/data/detection/annotations/train.json")")" \
  --real-marks-share 0.5
grep -q "real marks: .* under bees" "$work/out-marks/cell_yolo_train.log"
test -s "$work/out-marks/checkpoints/cell_yolo_1.onnx"

# --data twice (two simulator looks, docs/simulator.md "A measured look"): the train splits are
# pooled, the val split is the first folder's only (the second has more val tiles, so the count tells).
"$combmap" dataset export --kind detection --out "$work/data-look" --seed 4 --split 0.4,0.6,0 --params "$here/../../config/sim_look_scanning_bee.yaml" \
  --set season_days=1 --set days=1 --set image_width_px=320 --set image_height_px=240 --set tile_overlap=0.2 \
  --set 'scan_region_side0_mm=[150,80,230,130]' --set max_tiles_per_scan=6
/usr/bin/python3 "$here/train.py" --data "$work/data/detection" --data "$work/data-look/detection" --out "$work/out-two" \
  --image-scale 0.5 --crop-px 96 --batch 4 --iterations 1 --export-size 128x160 --threads 1 --val-every 1
count() { /usr/bin/python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["images"]))' "$1"; }
train_a=$(count "$work/data/detection/annotations/train.json")
train_b=$(count "$work/data-look/detection/annotations/train.json")
val_a=$(count "$work/data/detection/annotations/val.json")
grep -q "train: $((train_a + train_b)) images, .* from 2 folders" "$work/out-two/cell_yolo_train.log"
grep -q "val: $val_a images" "$work/out-two/cell_yolo_train.log"
test -s "$work/out-two/cell_yolo.onnx"
echo "smoke test passed"
