#!/usr/bin/python3
"""Triplet accuracy of an exported descriptor model (ONNX + sidecar, through OpenCV DNN as the C++
stage runs it) on a split of a triplet export: share of triplets with d(A,P) < d(A,N).

    /usr/bin/python3 training/descriptor/evaluate.py --model models/cell_descriptor.onnx \
        --data ds/triplets --split test
"""

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from train import load_split  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True)
    ap.add_argument("--data", required=True, help="the triplets/ folder of a dataset export")
    ap.add_argument("--split", default="test")
    args = ap.parse_args()
    side = yaml.safe_load(Path(args.model).with_suffix(".yaml").read_text())
    crops, triplets = load_split(args.data, args.split, int(side["input_size_px"]))
    net = cv2.dnn.readNetFromONNX(args.model)
    emb = []
    for s in range(0, len(crops), 256):
        x = ((crops[s:s + 256].astype(np.float32) / 255.0 - side["mean"]) / side["std"])[:, None]
        net.setInput(x)
        e = net.forward()
        emb.append(e / np.linalg.norm(e, axis=1, keepdims=True))
    emb = np.concatenate(emb)
    t = np.array(triplets)
    dp = 1 - (emb[t[:, 0]] * emb[t[:, 1]]).sum(1)
    dn = 1 - (emb[t[:, 0]] * emb[t[:, 2]]).sum(1)
    hard = t[:, 3].astype(bool)
    ok = dp < dn
    print(json.dumps({"split": args.split, "triplets": int(len(ok)), "accuracy": float(ok.mean()),
                      "hard_accuracy": float(ok[hard].mean()), "other_accuracy": float(ok[~hard].mean()),
                      "mean_d_ap": float(dp.mean()), "mean_d_an": float(dn.mean()),
                      "share_d_ap_under_0.5": float((dp < 0.5).mean()), "share_d_an_over_0.5": float((dn > 0.5).mean())}))


if __name__ == "__main__":
    main()
