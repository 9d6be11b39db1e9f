#!/usr/bin/python3
"""Makes the golden files of the detect_frcnn C++ test (plugins/detect_frcnn/testdata/): a
fixed image, a small fixed-seed Faster R-CNN exported by export.py, and what torchvision's
FasterRCNN.eval() returns on that image. Run by hand (not in CI) with Debian's torchvision:

  /usr/bin/python3 training/frcnn/make_golden.py --image SOME_TILE.png

The weights are random (seed 0) with the RPN objectness and class-score layers scaled up, so
scores are spread out and the comparison does not hinge on near-ties; the backbone is narrow
(widths 8..64, 32 FPN channels) so the committed graphs stay small.
"""
import argparse
import json
import sys
from pathlib import Path

import cv2
import torch
import torchvision

sys.path.insert(0, str(Path(__file__).resolve().parent))
from export import export  # noqa: E402
from model import build_model  # noqa: E402

OUT = Path(__file__).resolve().parents[2] / "plugins" / "detect_frcnn" / "testdata"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--image", required=True, help="a grey tile; cropped and resized to 400 x 300")
    args = p.parse_args()
    torch.set_num_threads(2)
    torch.manual_seed(0)
    OUT.mkdir(parents=True, exist_ok=True)
    grey = cv2.imread(args.image, cv2.IMREAD_GRAYSCALE)
    if grey is None:
        sys.exit(f"error: cannot read {args.image}")
    h, w = grey.shape
    crop = grey[: h // 2, : w // 2] if h >= 600 else grey
    img = cv2.resize(crop, (400, 300), interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(OUT / "golden.png"), img)

    config = {
        "widths": [8, 16, 32, 64], "fpn_channels": 32, "representation_size": 64,
        "min_size": 240, "max_size": 400,  # 400 x 300 -> 320 x 240: the resize is exercised
        "image_mean": [0.45, 0.45, 0.45], "image_std": [0.25, 0.25, 0.25],
        "anchor_sizes": [16, 32, 64, 128, 256],
        "rpn_pre_nms_top_n": 1000, "rpn_post_nms_top_n": 500, "box_score_thresh": 0.05,
    }
    model, config = build_model(config)
    with torch.no_grad():
        model.rpn.head.cls_logits.weight.mul_(40)
        model.rpn.head.bbox_pred.weight.mul_(20)
        model.roi_heads.box_predictor.cls_score.weight.mul_(15)
        model.roi_heads.box_predictor.bbox_pred.weight.mul_(20)
    model.eval()
    export(model, config, OUT / "golden_frcnn")
    model.eval()

    x = torch.from_numpy(img).float().div(255)[None].expand(3, -1, -1)
    with torch.no_grad():
        out = model([x])[0]
    boxes, scores, labels = out["boxes"], out["scores"], out["labels"]
    keep = torchvision.ops.nms(boxes, scores, 0.3)  # the stage's class-agnostic NMS
    golden = {
        "image": "golden.png",
        "settings": "golden_frcnn.yaml",
        "torchvision": torchvision.__version__,
        "detections": [{"box": [round(float(v), 4) for v in b], "label": int(l), "score": round(float(s), 6)}
                       for b, l, s in zip(boxes, labels, scores)],
        "after_agnostic_nms_0.3": [int(i) for i in keep],
    }
    (OUT / "golden_expected.json").write_text(json.dumps(golden, indent=0))
    print(f"{len(boxes)} detections ({int((labels == 1).sum())} class 1), {len(keep)} after NMS 0.3; "
          f"scores {float(scores.min()) if len(scores) else 0:.3f}..{float(scores.max()) if len(scores) else 0:.3f}")


if __name__ == "__main__":
    main()
