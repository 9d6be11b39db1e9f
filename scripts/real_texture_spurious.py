#!/usr/bin/env python3
"""Where the spurious cells of a real-texture map run lie (docs/simulator.md, "A real comb face").

eval.map calls a confirmed map cell spurious when no true cell lies within 1.3 mm of it. On a
photo the truth is its marks, and the biorobotics marks cover "every cell of the marked region"
only: comb outside that region (the irregular strip along cam-1's top edge) holds real cells that
no mark names. This splits the spurious cells by their distance to the nearest mark, as
`combmap eval real` splits detections (region_spacing 0.75 of the 5.3 mm spacing):
  < 0.5 spacing  on a marked cell but more than 1.3 mm off it (a duplicate or a misplaced cell),
  < 0.75 spacing beside a marked cell,
  >= 0.75        beyond the marked region: unmarked comb, not scored by `combmap eval real`.

  combmap map export RUN/map/latest.cmap --format csv --out map.csv
  scripts/real_texture_spurious.py RUN map.csv PHOTO.json
(RUN: the run's output folder, with map_metrics.txt and true_cells.csv; PHOTO.json: the marks.)
Needs numpy (Debian's /usr/bin/python3 has it).
"""
import csv
import json
import re
import sys

import numpy as np

SPACING_MM = 5.3


def main(run, map_csv, marks_json):
    metrics = open(f"{run}/map_metrics.txt").read()
    offset = re.search(r"map offset ([-\d.]+), ([-\d.]+) mm", metrics)
    if not offset:
        sys.exit(f"error: {run}/map_metrics.txt has no 'map offset' line")
    offset = np.array([float(offset.group(1)), float(offset.group(2))])
    truth = np.array([[float(r["x_mm"]), float(r["y_mm"])] for r in csv.DictReader(open(f"{run}/true_cells.csv"))])
    marks_px = np.array([[c["center_x"], c["center_y"]] for c in json.load(open(marks_json))], float)
    # The photo's scale as the simulator measured it: the median nearest-mark spacing is 5.3 mm.
    d = np.sqrt(((marks_px[:, None] - marks_px[None]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    marks = marks_px * SPACING_MM / np.median(d.min(1))
    cells = [r for r in csv.DictReader(open(map_csv)) if r["confirmed"] == "1"]
    p = np.array([[float(r["x_mm"]), float(r["y_mm"])] for r in cells]) - offset
    to_truth = np.sqrt(((p[:, None] - truth[None]) ** 2).sum(-1)).min(1)
    spurious = p[to_truth > 1.3]
    to_mark = np.sqrt(((spurious[:, None] - marks[None]) ** 2).sum(-1)).min(1) / SPACING_MM
    on, beside = int((to_mark < 0.5).sum()), int(((to_mark >= 0.5) & (to_mark < 0.75)).sum())
    beyond = int((to_mark >= 0.75).sum())
    inside = len(p) - beyond
    print(f"confirmed cells {len(p)}, spurious {len(spurious)} ({100 * len(spurious) / len(p):.1f} %)")
    print(f"  on a marked cell but > 1.3 mm off it {on}, beside a marked cell {beside}, beyond the marked region {beyond}")
    print(f"  spurious in the marked region: {on + beside} of {inside} confirmed cells there ({100 * (on + beside) / inside:.1f} %)")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
