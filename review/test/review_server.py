"""Starts and stops `combmap review` for the tests and the benchmark: on a free port (--port 0),
the URL read from its first lines of output."""

import json
import re
import shutil
import subprocess
import urllib.error
import urllib.request


class ReviewServer:
    def __init__(self, cli, run_dir, log_path=None, extra_args=()):
        self.log = open(log_path, "a") if log_path else subprocess.DEVNULL
        self.proc = subprocess.Popen([cli, "review", str(run_dir), "--port", "0", *extra_args], stdout=subprocess.PIPE,
                                     stderr=self.log, text=True)
        self.url = None
        lines = []
        for line in self.proc.stdout:
            lines.append(line)
            m = re.search(r"at (http://127\.0\.0\.1:\d+/)", line)
            if m:
                self.url = m.group(1)
                break
        if not self.url:
            self.proc.wait()
            raise RuntimeError(f"combmap review did not start (exit {self.proc.returncode}): {''.join(lines)}")
        self.banner = "".join(lines)

    def get(self, path):
        """(status, body bytes, content type) of a GET, errors included."""
        return self.request(path)

    def request(self, path, body=None):
        req = urllib.request.Request(self.url.rstrip("/") + path, data=body,
                                     headers={"Content-Type": "application/json"} if body is not None else {})
        try:
            with urllib.request.urlopen(req, timeout=30) as r:
                return r.status, r.read(), r.headers.get("Content-Type", "")
        except urllib.error.HTTPError as e:
            return e.code, e.read(), e.headers.get("Content-Type", "")

    def json(self, path, body=None):
        status, data, _ = self.request(path, None if body is None else json.dumps(body).encode())
        return status, json.loads(data)

    def stop(self):
        self.proc.terminate()
        out, _ = self.proc.communicate(timeout=30)
        return self.proc.returncode, out


def copy_run(run_dir, to):
    """A copy of a test run folder without its corrections, for a test to correct."""
    shutil.copytree(run_dir, to, ignore=shutil.ignore_patterns("corrections.jsonl"))
    return to


def detected_cells(server, scan, count, min_gap_mm):
    """`count` cells of map `scan` detected in that scan, centres more than min_gap_mm apart in x or
    y: [(cell id, x_mm, y_mm, that scan's detections of it)], in map order."""
    m = server.json(f"/api/map?scan={scan}")[1]
    found = []
    for i, cid in enumerate(m["id"]):
        cell = server.json(f"/api/cell?id={cid}&scan={scan}")[1]
        obs = [o for o in cell["observed"] if o["scan"] == scan]
        if obs and cell["confirmed"] and all(max(abs(m["x_mm"][i] - d[1]), abs(m["y_mm"][i] - d[2])) > min_gap_mm for d in found):
            found.append((cid, m["x_mm"][i], m["y_mm"][i], obs))
        if len(found) == count:
            break
    return found


def post_corrections(server, corrections, check):
    """POSTs each correction as the page does; returns the stored ones (with seq)."""
    stored = []
    for c in corrections:
        status, body = server.json("/api/corrections", c)
        check(status == 200 and body.get("seq", 0) >= 1, f"posted {c['kind']} ({status}, {body})")
        stored.append(body)
    return stored
