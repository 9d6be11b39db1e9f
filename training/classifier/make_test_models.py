#!/usr/bin/python3
"""Tiny ONNX nets for plugins/classify's tests (a few KB each, random weights, seeded):

  tiny7.onnx (+ .yaml)        takes [N,1,128,128], gives a softmax over 7 classes: loads
  tiny5.onnx (+ .yaml)        gives 5 classes: the classifier must refuse it
  tiny7_size64.onnx (+ .yaml) the net takes 128 x 128 but its sidecar claims 64: refused
  tiny7_order.onnx (+ .yaml)  sidecar lists the classes in another order: refused

The input is flattened after a strided convolution, so the nets only take their own size.
Usage: /usr/bin/python3 training/classifier/make_test_models.py plugins/classify/testdata
"""
import os
import sys

import torch
import torch.nn as nn

CLASSES = ["egg", "larva", "capped_brood", "pollen", "nectar", "honey", "other"]


class Tiny(nn.Module):
    def __init__(self, n, size=128):
        super().__init__()
        self.conv = nn.Conv2d(1, 2, 8, stride=8)
        self.fc = nn.Linear(2 * (size // 8) ** 2, n)

    def forward(self, x):
        return torch.softmax(self.fc(torch.flatten(torch.relu(self.conv(x)), 1)), 1)


def write(out, name, n, size_claim, classes):
    torch.manual_seed(0)
    net = Tiny(n).eval()
    torch.onnx.export(net, torch.zeros(2, 1, 128, 128), os.path.join(out, name + ".onnx"), opset_version=12,
                      input_names=["input"], output_names=["probabilities"],
                      dynamic_axes={"input": {0: "batch"}, "probabilities": {0: "batch"}})
    with open(os.path.join(out, name + ".yaml"), "w") as f:
        f.write(f"# test model ({make_note(name)}), made by training/classifier/make_test_models.py\n")
        f.write("format: combmap_cell_classifier_v1\n")
        f.write(f"input_size_px: {size_claim}\ncrop_mm: 10.6\nmean: 0.5\nstd: 0.25\n")
        f.write("classes: [" + ", ".join(classes) + "]\noutput: probabilities\n")


def make_note(name):
    return {"tiny7": "valid", "tiny5": "5 classes", "tiny7_size64": "wrong input size",
            "tiny7_order": "wrong class order"}[name]


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "plugins/classify/testdata"
    os.makedirs(out, exist_ok=True)
    write(out, "tiny7", 7, 128, CLASSES)
    write(out, "tiny5", 5, 128, CLASSES)
    write(out, "tiny7_size64", 7, 64, CLASSES)
    write(out, "tiny7_order", 7, 128, CLASSES[1:] + CLASSES[:1])


if __name__ == "__main__":
    main()
