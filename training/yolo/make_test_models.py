#!/usr/bin/python3
"""Writes the tiny ONNX files plugins/detect_yolo's tests load to check its errors (random
weights, 8 channels, 64 x 64 input; a few tens of kB each):

  tiny_nc2_64.onnx   the export layout [1, 252, 7]: loads at 64 x 64, and names the size otherwise
  tiny_nc3_64.onnx   [1, 252, 8]: three classes, the stage expects two
  tiny_raw_64.onnx   the training-mode heads ([1, 3, 8, 8, 7], ...): not the export layout

Usage: /usr/bin/python3 training/yolo/make_test_models.py plugins/detect_yolo/testdata
"""

import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from model import CellYolo  # noqa: E402
from train import inline_identities  # noqa: E402


def main():
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "plugins/detect_yolo/testdata")
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(0)
    dummy = torch.zeros(1, 3, 64, 64)
    for name, nc, export in (("tiny_nc2_64", 2, True), ("tiny_nc3_64", 3, True), ("tiny_raw_64", 2, False)):
        m = CellYolo(nc=nc, width=0.01, depth=0.01).eval()
        if export:
            m.detect.export_grid(64, 64)
        torch.onnx.export(m, dummy, str(out / f"{name}.onnx"), opset_version=12, do_constant_folding=True)
        inline_identities(out / f"{name}.onnx")
        print(out / f"{name}.onnx")


if __name__ == "__main__":
    main()
