#!/usr/bin/python3
"""PyTorch-eager side of combmap_bench_frcnn: the same checkpoint and settings as the C++ stage,
torchvision's FasterRCNN.eval() on the same images, 2 threads, median ms per image (including
torchvision's resize and normalisation) and detections after class-agnostic NMS at 0.3."""
import argparse
import statistics
import sys
import time
from pathlib import Path

import cv2
import torch
import torchvision
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from export import SETTING_KEYS  # noqa: E402
from model import load_model  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--weights", required=True)
    p.add_argument("--settings", required=True, help="the YAML export.py wrote (same thresholds as C++)")
    p.add_argument("--images", nargs="+", required=True)
    args = p.parse_args()
    torch.set_num_threads(2)
    ckpt = torch.load(args.weights, map_location="cpu")
    sd = ckpt["state_dict"] if "state_dict" in ckpt else ckpt
    settings = {k: v for k, v in yaml.safe_load(open(args.settings)).items() if k in SETTING_KEYS}
    model, _ = load_model(sd, settings)
    xs = [torch.from_numpy(cv2.imread(f, cv2.IMREAD_GRAYSCALE)).float().div(255)[None].expand(3, -1, -1) for f in args.images]
    ms, cells = [], 0
    with torch.no_grad():
        model([xs[0]])  # warm-up
        for x in xs:
            t = time.perf_counter()
            out = model([x])[0]
            ms.append((time.perf_counter() - t) * 1000)
            cells += len(torchvision.ops.nms(out["boxes"], out["scores"], 0.3))
    print(f"median_ms {statistics.median(ms):.1f} detections {cells // len(xs)}")


if __name__ == "__main__":
    main()
