#!/usr/bin/python3
"""ctest review.map_corrections: corrections posted to `combmap review` go into the map of the same
pipeline run again with `--set map.review_corrections=FILE` (docs/review.md), end to end through
`combmap run`. On a copy of review.run's run, through the real server: a cell added at the middle
map's scan, and at the last map's scan a cell relabelled and a cell marked not a cell. Checked in
the new run's maps (read with `combmap map export`): the added cell is in the middle map and the
last; the relabelled cell's belief at the last map is the corrected class with confidence 1; the
not-a-cell is gone; and a run stopped after the middle scan (gantry max_scans), then `--resume`d,
ends with the same last map, byte for byte, having applied each correction once (one added cell,
seq 3 applied)."""

import argparse
import csv
import io
import json
import math
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import check, finish  # noqa: E402
from review_server import ReviewServer, copy_run, detected_cells, post_corrections  # noqa: E402

PIPELINE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "review_test.yaml")


def map_cells(cli, snapshot):
    out = subprocess.run([cli, "map", "export", snapshot, "--format", "csv"], check=True, capture_output=True, text=True).stdout
    return {int(c["id"]): c for c in csv.DictReader(io.StringIO(out))}


def combmap_run(cli, out, corrections, *extra):
    r = subprocess.run([cli, "run", PIPELINE, "--out", out, "--quiet", "--set", f"map.review_corrections={corrections}", *extra],
                       capture_output=True, text=True, env={**os.environ, "COMBMAP_PLUGIN_PATH": ""})
    print(f"$ combmap run ... --out {out} {' '.join(extra)}\n{r.stdout[-2000:]}{r.stderr[-2000:]}", flush=True)
    check(r.returncode == 0, f"combmap run {' '.join(extra)} exits 0 ({r.returncode})")
    return r


def snapshot(run, scan):
    return os.path.join(run, "map", f"scan_{scan:06d}.cmap")


def near(cells, x, y, tolerance_mm):
    return [c for c in cells.values() if math.hypot(float(c["x_mm"]) - x, float(c["y_mm"]) - y) <= tolerance_mm]


def post_test_corrections(cli, reviewed):
    """The three corrections, through the server; returns what the checks need."""
    server = ReviewServer(cli, reviewed)
    try:
        snaps = server.json("/api/run")[1]["snapshots"]
        middle, last = snaps[-2]["scan"], snaps[-1]["scan"]
        in_middle = set(map_cells(cli, snapshot(reviewed, middle)))
        # Cells of the middle map (their ids do not move when a cell is added there) detected at the last scan.
        a, c = [d for d in detected_cells(server, last, 12, 12) if d[0] in in_middle][:2]
        cells = map_cells(cli, snapshot(reviewed, last))
        new_class = "nectar" if cells[a[0]]["class"] != "nectar" else "pollen"
        # The missed cell: 20 mm from both, where the map has no cell within 4 mm (a cell it does
        # not hold: its neighbours are 5.3 mm away; the detector finds nearly every cell, so a
        # lattice hole is searched for on a 0.5 mm grid).
        add = next((x / 2, y / 2) for x in range(240, 520) for y in range(120, 300)
                   if not near(cells, x / 2, y / 2, 4) and
                   min(math.hypot(x / 2 - a[1], y / 2 - a[2]), math.hypot(x / 2 - c[1], y / 2 - c[2])) > 20)
        post_corrections(server, [
            {"kind": "add_cell", "scan": middle, "x_mm": add[0], "y_mm": add[1], "r_mm": 2.6},
            {"kind": "relabel", "scan": last, "cell_id": a[0], "class": new_class},
            {"kind": "not_a_cell", "scan": last, "cell_id": c[0]},
        ], check)
    finally:
        server.stop()
    return middle, last, a[0], new_class, cells[a[0]]["class"], c[0], add


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", required=True)
    ap.add_argument("--run", required=True, help="the run review.run made")
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="combmap-review-map-")
    reviewed = copy_run(args.run, os.path.join(work, "reviewed"))
    middle, last, relabelled, new_class, old_class, removed, added = post_test_corrections(args.cli, reviewed)
    corrections = os.path.join(reviewed, "review", "corrections.jsonl")

    again = os.path.join(work, "again")
    combmap_run(args.cli, again, corrections)
    mid_cells, last_cells = map_cells(args.cli, snapshot(again, middle)), map_cells(args.cli, snapshot(again, last))
    check(len(near(mid_cells, *added, 0.5)) == 1, f"the cell added at scan {middle} is in that scan's map ({near(mid_cells, *added, 0.5)})")
    got = near(last_cells, *added, 1.5)
    check(len(got) == 1 and got[0]["confirmed"] == "1" and abs(float(got[0]["r_mm"]) - 2.6) < 0.5,
          f"and in the last map, once, confirmed ({got})")
    cell = last_cells.get(relabelled, {})
    check(cell.get("class") == new_class and float(cell.get("confidence", 0)) > 0.999,
          f"cell {relabelled}, {old_class} before, is {new_class} with confidence 1 ({cell.get('class')}, {cell.get('confidence')})")
    check(removed in map_cells(args.cli, snapshot(again, middle)) and removed not in last_cells,
          f"cell {removed} is in the middle map and not in the last (not a cell)")
    applied = json.load(open(os.path.join(again, "map", f"scan_{last:06d}.review.json")))
    check(applied["applied_through_seq"] == 3, f"all three applied ({applied})")

    # Stopped after the middle scan (side 0 numbers its scans 0, 2, ...), then resumed.
    resumed = os.path.join(work, "resumed")
    combmap_run(args.cli, resumed, corrections, "--set", f"gantry.max_scans={middle // 2 + 1}")
    check(os.path.exists(snapshot(resumed, middle)) and not os.path.exists(snapshot(resumed, last)),
          f"the first part stopped after scan {middle}")
    applied = json.load(open(os.path.join(resumed, "map", f"scan_{middle:06d}.review.json")))
    check(applied["applied_through_seq"] == 1, f"it applied the add only ({applied})")
    # The first part ran with another max_scans: a changed pipeline, which a resume takes only forced.
    r = combmap_run(args.cli, resumed, corrections, "--resume", "--force")
    check(f"resumed after scan {middle}" in r.stdout, "the second part resumed after it")
    final = map_cells(args.cli, snapshot(resumed, last))
    check(len(near(final, *added, 1.5)) == 1, "the resumed run holds the added cell once")
    check(final.get(relabelled, {}).get("class") == new_class and removed not in final, "and the relabel and the not-a-cell")
    with open(snapshot(again, last), "rb") as f1, open(snapshot(resumed, last), "rb") as f2:
        check(f1.read() == f2.read(), "its last map is the uninterrupted run's, byte for byte")
    return finish(work)


if __name__ == "__main__":
    sys.exit(main())
