#!/usr/bin/python3
"""ctest review.browser: `combmap review` in Debian's headless Chromium, driven over the DevTools
protocol (cdp.py), on a copy of the run review.run made (review_test.yaml). Exit 0 passed, 1 failed,
77 skipped (no chromium).

Checked: the page loads with no console error; the mosaic and the cells render and the number of
cells drawn equals the number of cells in the map file (read with `combmap map export`), with the
ring pixels in each cell's class colour; moving the slider (a key press on it) shows a later map;
a click on a known cell shows its history; a relabel made on the page is in corrections.jsonl and
is shown again after the server restarted; a malformed request gets 400 with a message; a path
outside the run folder gets 404. Screenshots go to --screenshots (docs/review.md shows them)."""

import argparse
import csv
import http.client
import io
import json
import os
import subprocess
import sys
import tempfile
import urllib.parse

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cdp import Browser  # noqa: E402
from checks import check, finish  # noqa: E402
from review_server import ReviewServer, copy_run  # noqa: E402



def map_cells(cli, snapshot):
    out = subprocess.run([cli, "map", "export", str(snapshot), "--format", "csv"], check=True, capture_output=True, text=True).stdout
    return list(csv.DictReader(io.StringIO(out)))


def raw_get(url, path):
    """A GET with the path sent exactly as given (urllib would normalise '..')."""
    u = urllib.parse.urlparse(url)
    c = http.client.HTTPConnection(u.hostname, u.port, timeout=30)
    c.request("GET", path)
    r = c.getresponse()
    return r.status, r.read()


def check_http(server, run):
    status, body = server.json("/api/map?scan=abc")
    check(status == 400 and "scan" in body.get("error", ""), f"malformed query -> 400 with a message ({status}: {body})")
    status, body = server.json("/api/corrections", {"kind": "relabel", "scan": 1, "cell_id": 1, "class": "bee"})
    check(status == 400 and "'class' is 'bee'" in body.get("error", ""), f"malformed correction -> 400 ({status}: {body})")
    status, data, _ = server.request("/api/corrections", b"{not json")
    check(status == 400 and b"not JSON" in data, f"a body that is not JSON -> 400 ({status}: {data[:80]})")
    status, _, _ = server.get("/files/effective_pipeline.yaml")
    check(status == 200, f"a file inside the run folder -> 200 ({status})")
    for path in ("/files/../../../../etc/passwd", "/files/%2e%2e/%2e%2e/%2e%2e/etc/passwd", "/files//etc/passwd",
                 "/files/outside_link/passwd", "/files/map/../../" + os.path.basename(os.path.dirname(run)) + "/secret.txt"):
        status, data = raw_get(server.url, path)
        check(status == 404 and b"root:" not in data and b"TOKEN-OUTSIDE" not in data, f"{path} -> 404 ({status})")


def ring_colour_share(page, cells, colours, screenshot):
    """Share of confirmed cells whose ring, drawn at 0.85 r, has the cell's class colour in the screenshot."""
    import cv2
    image = cv2.imread(screenshot)
    good = total = 0
    confirmed = [c for c in cells if c["confirmed"] == "1"]
    positions = page.eval(f"{json.dumps([int(c['id']) for c in confirmed])}.map((id) => reviewCellScreenPosition(id))")
    for c, p in zip(confirmed, positions):
        if not p:
            continue
        total += 1
        want = colours[c["class"]]
        best = 1e9
        for a in range(0, 360, 45):  # the ring all round: some of it may be under a neighbour
            import math
            x = int(round(p["x"] + 0.85 * p["r"] * math.cos(math.radians(a))))
            y = int(round(p["y"] + 0.85 * p["r"] * math.sin(math.radians(a))))
            if 0 <= y < image.shape[0] and 0 <= x < image.shape[1]:
                b, g, r = (int(v) for v in image[y, x])
                best = min(best, abs(r - want[0]) + abs(g - want[1]) + abs(b - want[2]))
        good += best <= 60
    return good / max(1, total), total


def first_server(args, browser, run, log, snapshots, first_cells, last_cells):
    """The HTTP errors, the page, the slider, a filter, a cell's panel and a relabel; returns the
    relabelled cell and its new class."""
    server = ReviewServer(args.cli, run, log)
    try:
        check_http(server, run)
        colours = {c["name"]: c["rgb"] for c in server.json("/api/run")[1]["classes"]}

        page = browser.new_page()
        page.goto(server.url)
        page.wait_for("window.reviewState.ready", what="the page to load the run")
        page.wait_for("document.querySelectorAll('#mosaic').length && window.reviewState.drawnCells > 0")
        check(page.eval("window.reviewState.mapCells") == len(last_cells),
              f"the page holds the latest map's {len(last_cells)} cells ({page.eval('window.reviewState.mapCells')})")
        check(page.eval("window.reviewState.drawnCells") == len(last_cells),
              f"drawn cells {page.eval('window.reviewState.drawnCells')} == cells in {snapshots[-1]} ({len(last_cells)})")
        # Every visible pyramid tile loaded and drawn: the mosaic canvas is not blank.
        page.wait_for("Array.from(document.images).length >= 0 && (() => { const c = document.getElementById('mosaic');"
                      " const d = c.getContext('2d').getImageData(c.width / 2 - 50, c.height / 2 - 50, 100, 100).data;"
                      " let s = 0; for (let i = 3; i < d.length; i += 4) s += d[i] > 0; return s > 9000; })()",
                      what="the scan mosaic under the cells")
        page.eval("new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))")
        page.screenshot(os.path.join(args.screenshots, "review-overview.png"))
        # Ring colours without the scan image under them.
        page.eval("document.getElementById('show-scan').click()")
        page.eval("new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))")
        shot = page.screenshot(os.path.join(os.path.dirname(run), "cells-only.png"))
        share, confirmed = ring_colour_share(page, last_cells, colours, shot)
        check(share >= 0.95, f"{share:.1%} of {confirmed} confirmed cells drawn in their class colour (>= 95 %)")
        page.eval("document.getElementById('show-scan').click()")

        # The slider: to the first map, then a key press on it shows a later one.
        page.eval("reviewShowSnapshot(0)")
        page.wait_for(f"window.reviewState.mapCells === {len(first_cells)} && window.reviewState.drawnCells === {len(first_cells)}",
                      what="the first map")
        first_scan = page.eval("window.reviewState.scan")
        page.eval("document.getElementById('time-slider').focus()")
        page.key("End", "End", 35)
        page.wait_for(f"window.reviewState.scan !== {first_scan}", what="a later map after the key press")
        check(page.eval("window.reviewState.mapCells") == len(last_cells) and page.eval("+document.getElementById('time-slider').value") == len(snapshots) - 1,
              f"the slider moved to the last map ({page.eval('window.reviewState.scan')}, {page.eval('window.reviewState.mapCells')} cells)")
        check(str(page.eval("window.reviewState.scan")) in page.eval("document.getElementById('time-label').textContent"),
              "the time label names the map's scan")

        # A filter: one class off leaves the others.
        cls_index = 2
        others = sum(1 for c in last_cells if c["class"] != list(colours)[cls_index])
        page.eval(f"document.querySelector('[data-class=\"{cls_index}\"]').click()")
        page.wait_for(f"window.reviewState.drawnCells === {others}", what=f"{others} cells with one class filtered out")
        page.eval(f"document.querySelector('[data-class=\"{cls_index}\"]').click()")
        page.wait_for(f"window.reviewState.drawnCells === {len(last_cells)}")

        # A click on a known cell: the confirmed cell with the most detections.
        known = max((c for c in last_cells if c["confirmed"] == "1"), key=lambda c: int(c["observations"]))
        held_by = sum(1 for s in snapshots if any(c["id"] == known["id"] for c in map_cells(args.cli, os.path.join(run, "map", s))))
        p = page.eval(f"reviewCellScreenPosition({known['id']})")
        page.click(p["x"], p["y"])
        page.wait_for(f"document.getElementById('cell-title').textContent.startsWith('Cell {known['id']}')", what="the cell's panel")
        page.wait_for("document.querySelectorAll('#observations tbody tr').length > 0", what="the cell's observations")
        rows = page.eval("document.querySelectorAll('#observations tbody tr').length")
        check(rows > 0, f"cell {known['id']} lists {rows} observations")
        page.wait_for("Array.from(document.querySelectorAll('#observations img')).every((i) => i.complete && i.naturalWidth === 96)",
                      what="the observations' crops")
        status, cell = server.json(f"/api/cell?id={known['id']}&scan={page.eval('window.reviewState.scan')}")
        check(len(cell["history"]) == held_by, f"its belief history has one entry per map holding it ({len(cell['history'])} == {held_by})")
        check(len(cell["forecast"]) > 1, f"and a forecast ({len(cell['forecast'])} days)")
        check(f"{float(known['x_mm']):.2f}" in page.eval("document.getElementById('cell-facts').textContent"), "the panel shows its position")
        page.eval("document.getElementById('cell-panel').scrollIntoView()")
        page.screenshot(os.path.join(args.screenshots, "review-cell.png"))

        # A relabel on the page: written to the corrections file.
        current = page.eval("document.querySelector('#observations tbody tr select').value")
        new_class = "honey" if current != "honey" else "pollen"
        page.eval(f"document.querySelector('#observations tbody tr select').value = '{new_class}'")
        page.click_element("#observations tbody tr button.relabel-observation")
        page.wait_for("document.getElementById('status').textContent.includes('saved')", what="the relabel to be saved")
        lines = open(os.path.join(run, "review", "corrections.jsonl")).read().splitlines()
        stored = json.loads(lines[-1]) if lines else {}
        check(len(lines) == 1 and stored.get("kind") == "relabel" and stored.get("cell_id") == int(known["id"])
              and stored.get("class") == new_class, f"corrections.jsonl holds the relabel ({lines})")
        check(not page.console_errors, f"no console errors ({page.console_errors})")
    finally:
        code, _ = server.stop()
    check(code == 0, f"the server stops cleanly on SIGTERM (exit {code})")
    return known, new_class


def restarted_server(args, browser, run, log, known, new_class):
    """After a restart the relabel is still there, on the page too; a taken port is named."""
    server = ReviewServer(args.cli, run, log)
    try:
        check("1 corrections" in server.banner, f"the restarted server read 1 correction ({server.banner.strip()})")
        page = browser.new_page()
        page.goto(server.url)
        page.wait_for("window.reviewState.ready")
        p = page.eval(f"reviewCellScreenPosition({known['id']})")
        page.click(p["x"], p["y"])
        page.wait_for(f"document.getElementById('cell-corrections').textContent.includes('relabel {new_class}')",
                      what="the relabel shown after the restart")
        check(True, "the relabel survives a server restart")
        # The port is taken: a clear message, not a crash.
        port = urllib.parse.urlparse(server.url).port
        taken = subprocess.run([args.cli, "review", run, "--port", str(port)], capture_output=True, text=True, timeout=60)
        check(taken.returncode != 0 and "port is taken" in taken.stderr, f"a taken port is named ({taken.stderr.strip()})")
        check(not page.console_errors, f"no console errors after the restart ({page.console_errors})")
    finally:
        server.stop()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", required=True)
    ap.add_argument("--run", required=True, help="a run folder with a viewer.review node (review.run makes one)")
    ap.add_argument("--screenshots", required=True)
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    args = ap.parse_args()
    if not os.path.exists(args.chromium):
        print(f"skipped: {args.chromium} is missing (scripts/install-deps.sh installs Debian's chromium)")
        return 77
    os.makedirs(args.screenshots, exist_ok=True)
    work = tempfile.mkdtemp(prefix="combmap-review-test-")
    run = copy_run(args.run, os.path.join(work, "run"))
    with open(os.path.join(work, "secret.txt"), "w") as f:
        f.write("TOKEN-OUTSIDE-THE-RUN")
    os.symlink("/etc", os.path.join(run, "outside_link"))
    log = os.path.join(work, "server.log")
    snapshots = sorted(f for f in os.listdir(os.path.join(run, "map")) if f.startswith("scan_") and f.endswith(".cmap"))
    first, last = os.path.join(run, "map", snapshots[0]), os.path.join(run, "map", snapshots[-1])
    last_cells, first_cells = map_cells(args.cli, last), map_cells(args.cli, first)
    browser = Browser(args.chromium, log_path=os.path.join(work, "chromium.log"))
    try:  # the browser is closed whatever fails
        known, new_class = first_server(args, browser, run, log, snapshots, first_cells, last_cells)
        restarted_server(args, browser, run, log, known, new_class)
    finally:
        browser.close()
    return finish(work, "; server log: " + log)


if __name__ == "__main__":
    sys.exit(main())
