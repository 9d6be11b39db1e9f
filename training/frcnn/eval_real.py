#!/usr/bin/python3
"""Precision of a detector on the real bee-free comb images with every cell marked
(../shared/data/real/biorobotics-cells, MIT, Sturm 2025; read its README): a detection is right
when its centre lies within one marked radius of a marked cell centre ("on the lattice"), and
right-and-open when that cell is open (dark interior; open/capped from the marked cells' mean
interior grey, split by Otsu). Recall of the open cells is printed too.

The images (~54 px cell spacing) are scaled to the simulated tiles' 67 um/px (~79 px spacing)
and cut into overlapping 1920 x 1080 windows, so the detector sees what it saw in training;
each window goes through `combmap detect` (the C++ stage).

  /usr/bin/python3 training/frcnn/eval_real.py --combmap build/bin/combmap --detector frcnn \
      --data ../shared/data/real/biorobotics-cells --out /tmp/real-eval [--set model=...] [--plugin-path DIR]
"""
import argparse
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np

SIM_SPACING_PX = 5.3 / 0.067  # the simulator's worker-cell spacing (5.3 mm) at 67 um/px


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--combmap", required=True)
    p.add_argument("--detector", default="frcnn")
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--plugin-path", action="append", default=[])
    p.add_argument("--min-score", type=float, default=0.5)
    args = p.parse_args()
    data, out = Path(args.data), Path(args.out)
    labels = sorted(data.glob("*.json"))
    if not labels:
        sys.exit(f"error: {data}: no marked images (*.json beside *.png) — is ../shared/data/real/biorobotics-cells there?")
    out.mkdir(parents=True, exist_ok=True)
    windows = []  # (file, image name, factor, x0, y0)
    cells = {}
    for lab in labels:
        img = cv2.imread(str(lab.with_suffix(".png")), cv2.IMREAD_GRAYSCALE)
        marked = json.load(open(lab))
        c = np.array([[m["center_x"], m["center_y"], m["radius"]] for m in marked], dtype=np.float64)
        d = np.sqrt(((c[:, None, :2] - c[None, :, :2]) ** 2).sum(-1))
        np.fill_diagonal(d, np.inf)
        spacing = float(np.median(d.min(1)))
        grey = []
        for x, y, r in c:
            mask = np.zeros(img.shape, np.uint8)
            cv2.circle(mask, (int(round(x)), int(round(y))), max(1, int(0.6 * r)), 255, -1)
            grey.append(cv2.mean(img, mask)[0])
        grey = np.array(grey)
        thr, _ = cv2.threshold(grey.astype(np.uint8)[:, None], 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        cells[lab.stem] = (c, grey <= thr)
        f = SIM_SPACING_PX / spacing
        big = cv2.resize(img, None, fx=f, fy=f, interpolation=cv2.INTER_LINEAR)
        H, W = big.shape
        xs = sorted({0, max(0, W - 1920)})
        ys = sorted({0, max(0, H - 1080)})
        for y0 in ys:
            for x0 in xs:
                name = out / f"{lab.stem}_x{x0}_y{y0}.png"
                cv2.imwrite(str(name), big[y0:y0 + 1080, x0:x0 + 1920])
                windows.append((str(name), lab.stem, f, x0, y0))
        print(f"{lab.stem}: {len(c)} marked cells, spacing {spacing:.1f} px, {int((grey <= thr).sum())} open; scaled x{f:.2f}")
    cmd = [args.combmap, "detect", "--detector", args.detector, "--scale", "67", "--out", str(out / "detect")]
    for s in args.set:
        cmd += ["--set", s]
    for pp in args.plugin_path:
        cmd += ["--plugin-path", pp]
    subprocess.run(cmd + [w[0] for w in windows], check=True, stdout=subprocess.DEVNULL)
    results = json.load(open(out / "detect" / "results.json"))
    by_file = {w[0]: w for w in windows}
    n = on = on_open = 0
    found_open = {k: set() for k in cells}
    for r in results:
        if r["score"] < args.min_score:
            continue
        _, stem, f, x0, y0 = by_file[r["file_name"]]
        x, y, w, h = r["bbox"]
        cx, cy = (x + w / 2 + x0) / f, (y + h / 2 + y0) / f
        c, is_open = cells[stem]
        d = np.hypot(c[:, 0] - cx, c[:, 1] - cy)
        i = int(d.argmin())
        n += 1
        if d[i] <= c[i, 2]:
            on += 1
            if is_open[i]:
                on_open += 1
                found_open[stem].add(i)
    total_open = sum(int(v[1].sum()) for v in cells.values())
    recall = sum(len(v) for v in found_open.values()) / max(1, total_open)
    summary = {"detector": args.detector, "min_score": args.min_score, "detections": n,
               "precision_on_lattice": on / max(1, n), "precision_open_cell": on_open / max(1, n),
               "recall_open_cells": recall, "open_cells": total_open}
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
