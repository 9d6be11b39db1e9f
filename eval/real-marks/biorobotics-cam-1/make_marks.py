#!/usr/bin/python3
"""Builds marked_cells.json for 20240613_cam-1 (biorobotics-cells, Sturm 2025) from the shared marks
and the labels decided by eye (README.md):

  make_marks.py ../../../../shared/data/real/biorobotics-cells/20240613_cam-1.json labels/20240613_cam-1.txt marked_cells.json

Each mark keeps the shared file's centre and radius (bbox = centre +- radius); its category is the
label file's: open -> 1 open_cell, capped -> 2 capped_cell, unclear -> 4 unclear_cell. The scale is
5.3 mm over the marks' median nearest-neighbour distance, as `combmap eval real` measures it.
Needs Debian's python3 (no other package).
"""
import json
import math
import sys

CATEGORIES = {"open": 1, "capped": 2, "unclear": 4}


def read_labels(path, n):
    label = {}
    for line in open(path):
        line = line.split("#")[0].strip()
        if not line:
            continue
        name, _, ids = line.partition(":")
        if name not in CATEGORIES:
            sys.exit(f"{path}: unknown label '{name}' (open, capped, unclear)")
        for i in map(int, ids.split()):
            if i in label:
                sys.exit(f"{path}: mark {i} labelled twice")
            label[i] = name
    missing = [i for i in range(n) if i not in label]
    if missing or len(label) != n:
        sys.exit(f"{path}: marks without a label {missing[:10]} or beyond the {n} marks")
    return label


def median_spacing_px(points):
    d = sorted(min(math.dist(p, q) for j, q in enumerate(points) if j != i) for i, p in enumerate(points))
    return d[len(d) // 2]


def main(shared_json, labels, out):
    marks = json.load(open(shared_json))
    label = read_labels(labels, len(marks))
    centres = [(m["center_x"], m["center_y"]) for m in marks]
    scale_um = 5300.0 / median_spacing_px(centres)
    lines = []
    for i, m in enumerate(marks):
        r = m["radius"]
        lines.append(f'  {{"id": {i + 1}, "image_id": 1, "category_id": {CATEGORIES[label[i]]}, '
                     f'"bbox": [{m["center_x"] - r}, {m["center_y"] - r}, {2 * r}, {2 * r}], "area": {4 * r * r}, "iscrowd": 0}}')
    with open(out, "w") as f:
        f.write('{"info": {"description": "20240613_cam-1 (biorobotics-cells, MIT, Sturm 2025): the shared marks, '
                'open / capped / unclear by eye, see README.md"},\n'
                f' "images": [{{"id": 1, "file_name": "20240613_cam-1.png", "width": 1701, "height": 1300, '
                f'"scale_um_per_px": {scale_um:.3f}, "every_cell_marked": true}}],\n'
                ' "categories": [{"id": 1, "name": "open_cell"}, {"id": 2, "name": "capped_cell"}, '
                '{"id": 3, "name": "cell_under_bee"}, {"id": 4, "name": "unclear_cell"}],\n'
                ' "annotations": [\n' + ",\n".join(lines) + "]}\n")
    counts = {k: sum(1 for v in label.values() if v == k) for k in CATEGORIES}
    print(f"{out}: {len(marks)} marks, {counts}, {scale_um:.2f} um/px")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
