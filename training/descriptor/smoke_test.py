#!/usr/bin/python3
"""ctest `training.descriptor`: exports a tiny triplet set with the simulator and runs one
training iteration plus the ONNX export and its OpenCV check. Exit 77 (skipped) without torch."""

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

try:
    import torch  # noqa: F401
except ImportError:
    print("skipped: /usr/bin/python3 has no torch (apt-get install python3-torch)")
    sys.exit(77)

ap = argparse.ArgumentParser()
ap.add_argument("--combmap", required=True, help="the combmap CLI")
args = ap.parse_args()
here = Path(__file__).resolve().parent
with tempfile.TemporaryDirectory() as tmp:
    subprocess.run([args.combmap, "dataset", "export", "--kind", "triplets", "--out", tmp, "--seed", "3",
                    "--set", "season_days=5", "--set", "image_width_px=320", "--set", "image_height_px=240",
                    "--set", "tile_overlap=0.2", "--set", "scan_region_side0_mm=[150,80,230,130]",
                    "--set", "max_tiles_per_scan=12", "--set", "split_region_mm=8"], check=True)
    out = Path(tmp) / "model" / "smoke.onnx"
    subprocess.run([sys.executable, str(here / "train.py"), "--data", str(Path(tmp) / "triplets"), "--out", str(out),
                    "--iterations", "1", "--batch", "4", "--limit", "16", "--eval-every", "1"], check=True)
    for f in (out, out.with_suffix(".yaml"), out.with_suffix(".json")):
        if not f.exists():
            sys.exit(f"error: {f} was not written")
print("ok")
