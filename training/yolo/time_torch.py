#!/usr/bin/python3
"""Times the YOLO cell detector in PyTorch eager, per tile, doing what the C++ stage does:
resample to the working scale (INTER_AREA), letterbox into the input, forward, decode, score
threshold, class-agnostic NMS. bench/detector_bench.cpp runs it on the same tiles in the same run
and prints the ratio. Prints one line: `median_ms <float> detections_per_tile <float>`.

Usage: time_torch.py --weights models/cell_yolo.pt [--threads 2] [--factor 0.4] TILE.png ...
"""

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from model import CellYolo  # noqa: E402


def nms(boxes, scores, iou):
    try:
        import torchvision
        return torchvision.ops.nms(boxes, scores, iou)
    except ImportError:  # greedy, as torchvision's
        order = scores.argsort(descending=True)
        keep = []
        while order.numel():
            i = order[0]
            keep.append(i)
            if order.numel() == 1:
                break
            rest = boxes[order[1:]]
            lt = torch.max(boxes[i, :2], rest[:, :2])
            rb = torch.min(boxes[i, 2:], rest[:, 2:])
            inter = (rb - lt).clamp(min=0).prod(1)
            area = lambda b: (b[..., 2] - b[..., 0]) * (b[..., 3] - b[..., 1])  # noqa: E731
            order = order[1:][inter / (area(boxes[i]) + area(rest) - inter) <= iou]
        return torch.stack(keep) if keep else torch.zeros(0, dtype=torch.long)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights", required=True)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--factor", type=float, default=0.4, help="tile px -> working px")
    ap.add_argument("--input", default="448x768", help="HxW")
    ap.add_argument("--conf", type=float, default=0.1)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("tiles", nargs="+")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    cv2.setNumThreads(a.threads)
    ck = torch.load(a.weights, map_location="cpu")
    model = CellYolo(nc=ck["nc"], width=ck["width"], depth=ck["depth"])
    model.load_state_dict(ck["state_dict"])
    model.eval()
    h, w = (int(v) for v in a.input.split("x"))
    model.detect.export_grid(h, w)
    tiles = [cv2.imread(t, cv2.IMREAD_GRAYSCALE) for t in a.tiles]
    times, counts = [], []
    with torch.inference_mode():
        for _ in range(a.repeat + 1):  # the first pass warms up
            for im in tiles:
                start = time.perf_counter()
                small = cv2.resize(im, None, fx=a.factor, fy=a.factor, interpolation=cv2.INTER_AREA)
                pad = np.full((h, w), 114, np.uint8)
                oy, ox = (h - small.shape[0]) // 2, (w - small.shape[1]) // 2
                pad[oy:oy + small.shape[0], ox:ox + small.shape[1]] = small
                x = torch.from_numpy(pad).float().div_(255).expand(1, 3, h, w)
                y = model(x)[0]
                cls_score, cls = y[:, 5:].max(1)
                score = y[:, 4] * cls_score
                y, score = y[score >= a.conf], score[score >= a.conf]
                boxes = torch.cat((y[:, :2] - y[:, 2:4] / 2, y[:, :2] + y[:, 2:4] / 2), 1)
                keep = nms(boxes, score, 0.3)
                times.append((time.perf_counter() - start) * 1000)
                counts.append(len(keep))
    times = times[len(tiles):]
    print(f"median_ms {float(np.median(times)):.2f} detections_per_tile {float(np.mean(counts)):.1f}")


if __name__ == "__main__":
    main()
