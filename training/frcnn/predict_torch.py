#!/usr/bin/python3
"""COCO results of a checkpoint run by torchvision (PyTorch eager) on a split of a detection
dataset, for `combmap eval detection` — the reference the C++ stage is compared with.

  /usr/bin/python3 training/frcnn/predict_torch.py --weights CKPT --settings models/X.yaml \
      --data DS/detection --split test --out results.json
"""
import argparse
import json
import sys
from pathlib import Path

import cv2
import torch
import torchvision
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from export import SETTING_KEYS  # noqa: E402
from model import load_model  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--weights", required=True)
    p.add_argument("--settings", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--out", required=True)
    p.add_argument("--nms-iou", type=float, default=0.3)
    args = p.parse_args()
    torch.set_num_threads(2)
    ckpt = torch.load(args.weights, map_location="cpu")
    sd = ckpt["state_dict"] if "state_dict" in ckpt else ckpt
    settings = {k: v for k, v in yaml.safe_load(open(args.settings)).items() if k in SETTING_KEYS}
    model, _ = load_model(sd, settings)
    coco = json.load(open(Path(args.data) / "annotations" / f"{args.split}.json"))
    results = []
    with torch.no_grad():
        for im in coco["images"]:
            grey = cv2.imread(str(Path(args.data) / im["file_name"]), cv2.IMREAD_GRAYSCALE)
            out = model([torch.from_numpy(grey).float().div(255)[None].expand(3, -1, -1)])[0]
            keep = torchvision.ops.nms(out["boxes"], out["scores"], args.nms_iou)
            for i in keep.tolist():
                x1, y1, x2, y2 = out["boxes"][i].tolist()
                results.append({"image_id": im["id"], "category_id": int(out["labels"][i]),
                                "bbox": [x1, y1, x2 - x1, y2 - y1], "score": float(out["scores"][i])})
    json.dump(results, open(args.out, "w"))
    print(f"{len(results)} detections on {len(coco['images'])} images -> {args.out}")


if __name__ == "__main__":
    main()
