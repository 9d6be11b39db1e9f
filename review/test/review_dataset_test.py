#!/usr/bin/python3
"""ctest review.dataset: corrections posted to `combmap review` (a relabel of one observation, a
relabel of a cell's whole scan, a cell marked as not a cell, an added cell) become, through
`combmap dataset from-review`, classification crops with the corrected classes and COCO boxes in
which the not-a-cell is gone and the added cell is present, in the layouts the training scripts read."""

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile

import cv2

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import check, finish  # noqa: E402
from review_server import ReviewServer, copy_run, detected_cells, post_corrections  # noqa: E402



def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", required=True)
    ap.add_argument("--run", required=True)
    ap.add_argument("--keep-corrected-run", help="leave the corrected run here (training.review_finetune reads it)")
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="combmap-review-dataset-")
    run = copy_run(args.run, os.path.join(work, "run"))
    server = ReviewServer(args.cli, run)
    try:
        scan = server.json("/api/run")[1]["snapshots"][-1]["scan"]
        # Three cells detected in the last scan, more than half a window (30 mm) apart: three windows.
        detected = detected_cells(server, scan, 3, 31)
        check(len(detected) == 3, f"three detected cells to correct ({len(detected)})")
        (a, ax, ay, aobs), (b, _, _, bobs), (c, cx, cy, _) = detected
        post_corrections(server, [
            {"kind": "relabel", "scan": scan, "cell_id": a, "tile": aobs[0]["tile"], "class": "pollen"},
            {"kind": "relabel", "scan": scan, "cell_id": b, "class": "egg"},
            {"kind": "not_a_cell", "scan": scan, "cell_id": c},
            {"kind": "add_cell", "scan": scan, "x_mm": ax + 8.0, "y_mm": ay, "r_mm": 2.6},
        ], check)
    finally:
        server.stop()
    if args.keep_corrected_run:
        shutil.rmtree(args.keep_corrected_run, ignore_errors=True)
        shutil.copytree(run, args.keep_corrected_run)

    out = os.path.join(work, "dataset")
    r = subprocess.run([args.cli, "dataset", "from-review", run, "--out", out], capture_output=True, text=True)
    print(r.stdout, r.stderr)
    check(r.returncode == 0, f"from-review exits 0 ({r.returncode})")
    rows = []
    for split in ("train", "val", "test"):
        with open(os.path.join(out, "classification", split, "labels.csv")) as f:
            rows += list(csv.DictReader(f))
    by_cell = {}
    for row in rows:
        by_cell.setdefault(int(row["cell_id"]), []).append(row)
    check([r["class"] for r in by_cell.get(a, [])] == ["pollen"], f"one crop of cell {a}, labelled pollen ({by_cell.get(a)})")
    check(len(by_cell.get(b, [])) == len(bobs) and all(r["class"] == "egg" for r in by_cell[b]),
          f"every detection of cell {b} in scan {scan} labelled egg ({len(by_cell.get(b, []))} of {len(bobs)})")
    check(c not in by_cell, "no crop of the cell marked not a cell")
    for row in rows:
        crop = cv2.imread(os.path.join(out, "classification", row["file"]), cv2.IMREAD_GRAYSCALE)
        check(crop is not None and crop.shape == (128, 128) and crop.std() > 3, f"{row['file']} is a 128 x 128 crop of the comb")
    boxes, images = [], []
    for split in ("train", "val", "test"):
        with open(os.path.join(out, "detection", "annotations", f"{split}.json")) as f:
            coco = json.load(f)
        images += coco["images"]
        boxes += coco["annotations"]
    check(len(images) == 3, f"detection windows around the corrections ({len(images)})")
    for image in images:
        im = cv2.imread(os.path.join(out, "detection", image["file_name"]), cv2.IMREAD_GRAYSCALE)
        check(im is not None and im.shape == (image["height"], image["width"]), f"{image['file_name']} as announced")
    ids = [bx["cell_id"] for bx in boxes]
    check(c not in ids, "the not-a-cell has no box")
    check(a in ids and b in ids, "the relabelled cells have boxes")
    added = [bx for bx in boxes if bx["cell_id"] < 0]
    check(len(added) == 1 and abs(added[0]["bbox"][2] - 2 * 2.6 / 0.067) < 1, f"the added cell has a box of its radius ({added})")
    return finish(work)


if __name__ == "__main__":
    sys.exit(main())
