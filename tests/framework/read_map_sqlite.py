#!/usr/bin/python3
"""Reads a `combmap map export --format sqlite` file with nothing but Python's sqlite3 and prints
what map_export_test.cpp compares with the map: every table's rows, and the docs' example queries.

usage: read_map_sqlite.py MAP.sqlite OUT.json
"""
import json
import sqlite3
import sys

db = sqlite3.connect(sys.argv[1])
db.row_factory = sqlite3.Row


def rows(sql, *args):
    return [dict(r) for r in db.execute(sql, args)]


out = {
    "info": {r["key"]: r["value"] for r in rows("SELECT key, value FROM map_info")},
    "classes": [r["class"] for r in rows("SELECT class FROM classes ORDER BY class_index")],
    "scans": rows("SELECT * FROM scans ORDER BY scan_id"),
    "cells": rows("SELECT * FROM cells ORDER BY cell_id"),
    "edges": [[r["cell_a"], r["cell_b"]] for r in rows("SELECT cell_a, cell_b FROM edges ORDER BY cell_a, cell_b")],
    "observations": rows("SELECT * FROM observations ORDER BY scan_id, cell_id"),
    # The belief per class after every scan, as {scan: {cell: [p per class in class order]}}.
    "beliefs": {},
    "belief_states": rows("SELECT cell_id, state, probability FROM belief_states ORDER BY cell_id, rowid"),
}
for r in rows("SELECT b.scan_id, b.cell_id, b.probability FROM beliefs b JOIN classes c ON c.class = b.class "
              "ORDER BY b.scan_id, b.cell_id, c.class_index"):
    out["beliefs"].setdefault(str(r["scan_id"]), {}).setdefault(str(r["cell_id"]), []).append(r["probability"])
# docs/map-data.md's example queries, run as written there.
out["capped_per_scan"] = rows(
    "SELECT scan_id, time_utc, COUNT(*) AS capped FROM beliefs JOIN scans USING (scan_id) "
    "WHERE class = 'capped_brood' AND probability > 0.5 GROUP BY scan_id ORDER BY scan_id")
out["neighbours_of_first"] = rows(
    "SELECT cell_b AS neighbour FROM edges WHERE cell_a = (SELECT MIN(cell_id) FROM cells) "
    "UNION SELECT cell_a FROM edges WHERE cell_b = (SELECT MIN(cell_id) FROM cells)")
json.dump(out, open(sys.argv[2], "w"))
