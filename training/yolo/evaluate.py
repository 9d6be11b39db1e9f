#!/usr/bin/python3
"""The numbers of a detector's model card, through the product's own commands:

1. the simulated test split: `combmap detect --gt` on every test image at its own pixel size, then
   `combmap eval detection --class-agnostic` (AP, AP50, P, R per class; docs/metrics.md);
2. real images with marked cells (../shared/data/real/biorobotics-cells, brood-counter, or a folder
   of the user's own marked images): `combmap eval real`, which measures each image's pixel size
   from its marks and scores precision and recall against them (docs/detectors.md).

Usage: evaluate.py --combmap build/bin/combmap --data DATASET/detection --out DIR
                   [--detector yolo] [--real FOLDER]... [--lattice] [--set name=value ...]
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path


def run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], check=True, capture_output=True, text=True, **kw).stdout


def score_simulated(combmap, a, data, out):
    gt_file = data / "annotations" / f"{a.split}.json"
    gt = json.loads(gt_file.read_text())
    scales = {round(img["scale_mm_per_px"] * 1000, 6) for img in gt["images"]}
    if len(scales) != 1:
        sys.exit(f"error: {gt_file}: images of several pixel sizes {sorted(scales)}")
    cmd = [combmap, "detect", "--detector", a.detector, "--scale", scales.pop(), "--gt", gt_file, "--out", out / "sim"]
    for s in a.set:
        cmd += ["--set", s]
    run(cmd + [img["file_name"] for img in gt["images"]], cwd=data)
    table = run([combmap, "eval", "detection", "--gt", gt_file, "--results", out / "sim" / "results.json", "--class-agnostic",
                 "--json", out / f"sim_{a.split}.json"])
    print(f"simulated {a.split} split ({data}):\n{table}")


def score_real(combmap, a, folder, out):
    if not folder.is_dir():
        print(f"real images: {folder} is absent; skipped")
        return
    cmd = [combmap, "eval", "real", folder, "--detector", a.detector, "--out", out / f"real_{folder.name}"]
    for s in a.set:
        cmd += ["--set", s]
    if a.lattice:
        cmd.append("--lattice")
    if a.no_classifier:
        cmd.append("--no-classifier")
    print(f"real images ({folder}):\n{run(cmd)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--combmap", required=True)
    ap.add_argument("--data", required=True, help="the detection/ folder of a dataset export")
    ap.add_argument("--out", required=True)
    ap.add_argument("--detector", default="yolo")
    ap.add_argument("--split", default="test")
    ap.add_argument("--real", action="append", default=[],
                    help="a folder of marked real images (repeatable; default ../shared/data/real/biorobotics-cells)")
    ap.add_argument("--lattice", action="store_true", help="also complete the real images' detections along the lattice")
    ap.add_argument("--no-classifier", action="store_true", help="score the detector only on the real images")
    ap.add_argument("--set", action="append", default=[])
    a = ap.parse_args()
    combmap = Path(a.combmap).resolve()
    out = Path(a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    score_simulated(combmap, a, Path(a.data).resolve(), out)
    default_real = Path(__file__).resolve().parents[3] / "shared/data/real/biorobotics-cells"
    for folder in a.real or [default_real]:
        score_real(combmap, a, Path(folder).resolve(), out)


if __name__ == "__main__":
    main()
