#!/usr/bin/python3
"""The numbers of a detector's model card, through the C++ stage (`combmap detect`):

1. the simulated test split: `combmap detect` on every test image at its own pixel size, then
   `combmap eval detection` (AP, AP50, P, R per class; docs/metrics.md);
2. real images with every cell marked (../shared/data/real/biorobotics-cells, README there):
   the precision of the detections against the marked lattice. A detection counts if its centre
   lies inside the marked region (within one cell spacing of a marked centre) and is right if it
   lies within half a marked radius of a marked centre (any cell, open or capped: a detection
   off the lattice is wrong); also the share of marked cells some detection hits.

Usage: evaluate.py --combmap build/bin/combmap --data DATASET/detection --out DIR
                   [--detector yolo] [--real ../shared/data/real/biorobotics-cells]
                   [--real-scale-um 97] [--set name=value ...]
The real images have no pixel size; 97 um/px is what their lattice spacing (~54.5 px) gives
for 5.3 mm worker cells.
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np


def detect(combmap, detector, scale_um, images, out, sets, cwd):
    cmd = [combmap, "detect", "--detector", detector, "--scale", str(scale_um), "--out", str(out)]
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd + [str(i) for i in images], check=True, cwd=cwd, stdout=subprocess.DEVNULL)
    return json.loads((Path(out) / "results.json").read_text())


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--combmap", required=True)
    ap.add_argument("--data", required=True, help="the detection/ folder of a dataset export")
    ap.add_argument("--out", required=True)
    ap.add_argument("--detector", default="yolo")
    ap.add_argument("--split", default="test")
    ap.add_argument("--real", default=str(Path(__file__).resolve().parents[3] / "shared/data/real/biorobotics-cells"))
    ap.add_argument("--real-scale-um", type=float, default=97)
    ap.add_argument("--set", action="append", default=[])
    a = ap.parse_args()
    combmap = str(Path(a.combmap).resolve())
    out = Path(a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    data = Path(a.data).resolve()

    gt_file = data / "annotations" / f"{a.split}.json"
    gt = json.loads(gt_file.read_text())
    scales = {round(img["scale_mm_per_px"] * 1000, 6) for img in gt["images"]}
    if len(scales) != 1:
        sys.exit(f"error: {gt_file}: images of several pixel sizes {sorted(scales)}")
    results = detect(combmap, a.detector, scales.pop(), [img["file_name"] for img in gt["images"]],
                     out / "sim", a.set, data)
    for r in results:  # `combmap detect` numbers images by argument; the ground truth by file name
        r.pop("image_id", None)
    (out / "sim_results.json").write_text(json.dumps(results))
    table = subprocess.run([combmap, "eval", "detection", "--gt", str(gt_file), "--results", str(out / "sim_results.json"),
                            "--class-agnostic"], check=True, capture_output=True, text=True).stdout
    print(f"simulated {a.split} split ({data}):\n{table}")

    real = Path(a.real)
    if not real.is_dir():
        print(f"real images: {real} is absent; skipped")
        return
    images = sorted(real.glob("*.png"))
    results = detect(combmap, a.detector, a.real_scale_um, images, out / "real", a.set, real)
    print(f"real images ({real}, {a.real_scale_um} um/px):")
    for i, image in enumerate(images):
        cells = json.loads(image.with_suffix(".json").read_text())
        centres = np.array([[c["center_x"], c["center_y"]] for c in cells], dtype=float)
        radius = float(np.median([c["radius"] for c in cells]))
        d2 = ((centres[:, None] - centres[None]) ** 2).sum(-1)
        np.fill_diagonal(d2, np.inf)
        spacing = float(np.median(np.sqrt(d2.min(1))))
        dets = [r for r in results if r["file_name"] == str(image) and r["score"] >= 0.5]
        inside = right = 0
        hit = np.zeros(len(centres), bool)
        for r in dets:
            dist = np.sqrt(((centres - np.array(r["centre_px"])) ** 2).sum(1))
            if dist.min() > spacing:
                continue
            inside += 1
            if dist.min() <= 0.5 * radius:
                right += 1
                hit[dist.argmin()] = True
        print(f"  {image.name}: {len(cells)} marked cells (spacing {spacing:.1f} px), {len(dets)} detections "
              f"(score >= 0.5), {inside} in the marked region: precision {100 * right / max(inside, 1):.1f} %, "
              f"marked cells hit {100 * hit.mean():.1f} %")


if __name__ == "__main__":
    main()
