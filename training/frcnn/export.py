#!/usr/bin/python3
"""Exports a torchvision Faster R-CNN (ResNet-FPN) state_dict into the two ONNX graphs and the
settings YAML that the C++ stage detect_frcnn.onnx runs (docs/detectors.md, "Faster R-CNN").

  /usr/bin/python3 training/frcnn/export.py --weights model.pth --out models/cell_frcnn_r18 \
      [--settings settings.yaml] [--set min_size=378 --set max_size=672 ...]

--weights: a state_dict of torchvision's FasterRCNN (fasterrcnn_resnet50_fpn, a ResNet-18-FPN,
or the narrow ones train.py makes), or a train.py checkpoint ({"state_dict", "config"}).
Writes OUT_backbone.onnx (image -> FPN maps, RPN objectness and deltas per level),
OUT_box_head.onnx (RoI features -> class logits, box regression) and OUT.yaml.
"""
import argparse
import sys
from pathlib import Path

import numpy as np
import onnx
import torch
import yaml
from onnx import numpy_helper
from torch import nn
from torch.nn import functional as F

sys.path.insert(0, str(Path(__file__).resolve().parent))
from model import DEFAULT_CONFIG, load_model  # noqa: E402

OPSET = 12
SETTING_KEYS = [k for k in DEFAULT_CONFIG if k not in ("block", "layers", "widths", "fpn_channels", "representation_size", "num_classes")]


class BackboneRpn(nn.Module):
    """Graph (a): normalised, padded image -> FPN maps '0'..'3','pool' + RPN head outputs."""

    def __init__(self, model):
        super().__init__()
        self.backbone = model.backbone
        self.head = model.rpn.head

    def forward(self, x):
        features = self.fpn(list(self.backbone.body(x).values()))
        objectness, deltas = self.head(features)
        return tuple(features) + tuple(objectness) + tuple(deltas)

    def fpn(self, x):
        """torchvision's FeaturePyramidNetwork.forward, with the top-down upsampling written as
        a fixed factor 2: OpenCV DNN 4.6 imports no shape-dependent Resize, and with the input
        padded to a multiple of 32 every level is exactly twice the next (same numbers)."""
        fpn = self.backbone.fpn
        last_inner = fpn.get_result_from_inner_blocks(x[-1], -1)
        results = [fpn.get_result_from_layer_blocks(last_inner, -1)]
        for idx in range(len(x) - 2, -1, -1):
            inner_lateral = fpn.get_result_from_inner_blocks(x[idx], idx)
            last_inner = inner_lateral + F.interpolate(last_inner, scale_factor=2.0, mode="nearest")
            results.insert(0, fpn.get_result_from_layer_blocks(last_inner, idx))
        results, _ = fpn.extra_blocks(results, x, [str(i) for i in range(len(x))])
        return results


class BoxHead(nn.Module):
    """Graph (b): pooled RoI features [N, C, 7, 7] -> class logits [N, K], box deltas [N, 4K]."""

    def __init__(self, model):
        super().__init__()
        self.head = model.roi_heads.box_head
        self.predictor = model.roi_heads.box_predictor

    def forward(self, x):
        return self.predictor(self.head(x))


def inline_identities(path):
    """torch de-duplicates equal initialisers (e.g. zero FPN biases) into Identity nodes that
    OpenCV DNN 4.6 cannot import: give each Identity output its own copy of the initialiser."""
    m = onnx.load(path)
    g = m.graph
    inits = {i.name: i for i in g.initializer}
    keep = []
    for node in g.node:
        if node.op_type == "Identity" and node.input[0] in inits:
            t = numpy_helper.to_array(inits[node.input[0]])
            g.initializer.append(numpy_helper.from_array(t.copy(), node.output[0]))
        else:
            keep.append(node)
    del g.node[:]
    g.node.extend(keep)
    onnx.checker.check_model(m)
    onnx.save(m, path)


def export(model, config, out):
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    levels = ["0", "1", "2", "3", "pool"]
    a = BackboneRpn(model).eval()
    x = torch.zeros(1, 3, 64 * 5, 64 * 6)
    names = [f"feature_{l}" for l in levels] + [f"objectness_{l}" for l in levels] + [f"deltas_{l}" for l in levels]
    dyn = {"image": {2: "height", 3: "width"}}
    for n in names:
        dyn[n] = {2: f"{n}_h", 3: f"{n}_w"}
    backbone_path = str(out) + "_backbone.onnx"
    torch.onnx.export(a, x, backbone_path, opset_version=OPSET, input_names=["image"], output_names=names,
                      dynamic_axes=dyn, do_constant_folding=True)
    a.eval()  # export restores the training flag it found; be explicit (notes: BN pitfall)
    inline_identities(backbone_path)

    b = BoxHead(model).eval()
    r = torch.zeros(4, config["fpn_channels"], 7, 7)
    head_path = str(out) + "_box_head.onnx"
    torch.onnx.export(b, r, head_path, opset_version=OPSET, input_names=["roi_features"],
                      output_names=["class_logits", "box_regression"],
                      dynamic_axes={"roi_features": {0: "n"}, "class_logits": {0: "n"}, "box_regression": {0: "n"}},
                      do_constant_folding=True)
    b.eval()
    inline_identities(head_path)

    settings = {
        "format": "combmap-frcnn-1",
        "backbone_onnx": Path(backbone_path).name,
        "box_head_onnx": Path(head_path).name,
        "num_classes": int(config["num_classes"]),
        "fpn_channels": int(config["fpn_channels"]),
        "size_divisible": 32,
        "roi_output_size": 7,
        "roi_sampling_ratio": 2,
    }
    for k in SETTING_KEYS:
        v = config[k]
        settings[k] = [float(e) if isinstance(e, float) else e for e in v] if isinstance(v, (list, tuple)) else v
    with open(str(out) + ".yaml", "w") as f:
        f.write("# Settings of the two Faster R-CNN graphs beside this file (training/frcnn/export.py).\n")
        yaml.safe_dump(settings, f, sort_keys=False, default_flow_style=None)
    return backbone_path, head_path, str(out) + ".yaml"


def parse_value(text):
    return yaml.safe_load(text)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--weights", required=True, help="state_dict (.pth) or train.py checkpoint")
    p.add_argument("--out", required=True, help="output prefix, e.g. models/cell_frcnn_r18")
    p.add_argument("--settings", help="YAML with non-weight settings (min_size, anchor_sizes, ...)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override one setting")
    args = p.parse_args(argv)

    ckpt = torch.load(args.weights, map_location="cpu")
    settings = {}
    if isinstance(ckpt, dict) and "state_dict" in ckpt:
        settings.update(ckpt.get("config", {}))
        ckpt = ckpt["state_dict"]
    if not isinstance(ckpt, dict) or not any(k.startswith("backbone.body.") for k in ckpt):
        sys.exit(f"error: {args.weights} is not a torchvision Faster R-CNN state_dict (no backbone.body.* keys)")
    if args.settings:
        settings.update(yaml.safe_load(open(args.settings)) or {})
    for kv in args.set:
        if "=" not in kv:
            sys.exit(f"error: --set {kv}: expected KEY=VALUE")
        k, v = kv.split("=", 1)
        if k not in SETTING_KEYS:
            sys.exit(f"error: --set {k}: unknown setting; known: {', '.join(SETTING_KEYS)}")
        settings[k] = parse_value(v)
    settings = {k: v for k, v in settings.items() if k in SETTING_KEYS}
    torch.set_num_threads(2)
    model, config = load_model(ckpt, settings)
    for path in export(model, config, args.out):
        print("wrote", path)


if __name__ == "__main__":
    main()
