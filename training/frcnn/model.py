"""Faster R-CNN with a ResNet-FPN backbone, as torchvision builds it, with a width knob.

One builder serves training, the export tool and the golden generator, so the three agree on
the architecture. With the default widths (64, 128, 256, 512) and 256 FPN channels the module
names and shapes are torchvision's fasterrcnn_resnet50_fpn / resnet18-FPN ones, so any user's
state_dict loads; `config_from_state_dict` reads the widths back from a state_dict.
"""
import math
from collections import OrderedDict

import cv2
import numpy as np
import torch
from torch import nn
from torchvision.models import resnet
from torchvision.models.detection import FasterRCNN
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.backbone_utils import BackboneWithFPN
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor, TwoMLPHead
from torchvision.ops import misc as misc_nn_ops

# Settings of the C++ stage that are not weights; the sidecar YAML carries them.
DEFAULT_CONFIG = {
    "block": "basic",  # basic (ResNet-18/34) or bottleneck (ResNet-50/101)
    "layers": [2, 2, 2, 2],
    "widths": [64, 128, 256, 512],  # planes of layer1..4 (stem = widths[0])
    "fpn_channels": 256,
    "representation_size": 1024,
    "num_classes": 3,  # background, fully_visible, partially_occluded
    "min_size": 800,
    "max_size": 1333,
    "image_mean": [0.485, 0.456, 0.406],
    "image_std": [0.229, 0.224, 0.225],
    "anchor_sizes": [32, 64, 128, 256, 512],  # one per FPN level P2..P6
    "aspect_ratios": [0.5, 1.0, 2.0],
    "rpn_pre_nms_top_n": 1000,
    "rpn_post_nms_top_n": 1000,
    "rpn_nms_thresh": 0.7,
    "rpn_score_thresh": 0.0,
    "box_score_thresh": 0.05,
    "box_nms_thresh": 0.5,
    "box_detections_per_img": 1000,  # torchvision's 100 is too few for a comb tile
}


class ResNetBody(resnet.ResNet):
    """torchvision's ResNet with per-layer widths (torchvision hard-codes 64..512)."""

    def __init__(self, block, layers, widths, norm_layer):
        nn.Module.__init__(self)
        self._norm_layer = norm_layer
        self.inplanes = widths[0]
        self.dilation = 1
        self.groups = 1
        self.base_width = 64
        self.conv1 = nn.Conv2d(3, widths[0], kernel_size=7, stride=2, padding=3, bias=False)
        self.bn1 = norm_layer(widths[0])
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(kernel_size=3, stride=2, padding=1)
        self.layer1 = self._make_layer(block, widths[0], layers[0])
        self.layer2 = self._make_layer(block, widths[1], layers[1], stride=2)
        self.layer3 = self._make_layer(block, widths[2], layers[2], stride=2)
        self.layer4 = self._make_layer(block, widths[3], layers[3], stride=2)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
            elif isinstance(m, nn.BatchNorm2d):
                nn.init.constant_(m.weight, 1)
                nn.init.constant_(m.bias, 0)


def build_model(config, norm_layer=nn.BatchNorm2d):
    c = dict(DEFAULT_CONFIG, **config)
    block = resnet.BasicBlock if c["block"] == "basic" else resnet.Bottleneck
    body = ResNetBody(block, c["layers"], c["widths"], norm_layer)
    in_channels = [w * block.expansion for w in c["widths"]]
    backbone = BackboneWithFPN(
        body, {"layer1": "0", "layer2": "1", "layer3": "2", "layer4": "3"}, in_channels, c["fpn_channels"]
    )
    anchors = AnchorGenerator(
        sizes=tuple((s,) for s in c["anchor_sizes"]), aspect_ratios=(tuple(c["aspect_ratios"]),) * len(c["anchor_sizes"])
    )
    box_head = TwoMLPHead(c["fpn_channels"] * 7 * 7, c["representation_size"])
    model = FasterRCNN(
        backbone,
        num_classes=None,
        min_size=c["min_size"],
        max_size=c["max_size"],
        image_mean=c["image_mean"],
        image_std=c["image_std"],
        rpn_anchor_generator=anchors,
        box_head=box_head,
        box_predictor=FastRCNNPredictor(c["representation_size"], c["num_classes"]),
        rpn_pre_nms_top_n_test=c["rpn_pre_nms_top_n"],
        rpn_post_nms_top_n_test=c["rpn_post_nms_top_n"],
        rpn_nms_thresh=c["rpn_nms_thresh"],
        rpn_score_thresh=c["rpn_score_thresh"],
        box_score_thresh=c["box_score_thresh"],
        box_nms_thresh=c["box_nms_thresh"],
        box_detections_per_img=c["box_detections_per_img"],
    )
    return model, c


def normalise_state_dict(sd):
    """Accepts torchvision's key spellings of several versions (FPN blocks with and without the
    Conv2dNormActivation wrapper) and FrozenBatchNorm checkpoints (no num_batches_tracked)."""
    out = OrderedDict()
    for k, v in sd.items():
        for old in ("fpn.inner_blocks.", "fpn.layer_blocks."):
            if old in k:
                head, tail = k.split(old)
                idx, rest = tail.split(".", 1)
                if not rest.startswith("0."):
                    k = f"{head}{old}{idx}.0.{rest}"
        if k.startswith("rpn.head.conv.") and not k.startswith("rpn.head.conv.0."):
            k = "rpn.head.conv.0.0." + k[len("rpn.head.conv."):]
        out[k] = v
    return out


def config_from_state_dict(sd):
    sd = normalise_state_dict(sd)
    bottleneck = "backbone.body.layer1.0.conv3.weight" in sd
    layers = []
    for i in range(1, 5):
        n = 0
        while f"backbone.body.layer{i}.{n}.conv1.weight" in sd:
            n += 1
        if n == 0:
            raise ValueError(f"state_dict has no backbone.body.layer{i}: not a torchvision ResNet-FPN Faster R-CNN")
        layers.append(n)
    widths = [int(sd[f"backbone.body.layer{i}.0.conv1.weight"].shape[0]) for i in range(1, 5)]
    num_anchors = int(sd["rpn.head.cls_logits.weight"].shape[0])
    return {
        "block": "bottleneck" if bottleneck else "basic",
        "layers": layers,
        "widths": widths,
        "fpn_channels": int(sd["backbone.fpn.inner_blocks.0.0.weight"].shape[0]),
        "representation_size": int(sd["roi_heads.box_head.fc6.weight"].shape[0]),
        "num_classes": int(sd["roi_heads.box_predictor.cls_score.weight"].shape[0]),
        "_num_anchors": num_anchors,
    }


def load_model(sd, settings):
    """Builds the eval-mode model for a state_dict; settings are the non-weight options."""
    sd = normalise_state_dict(sd)
    arch = config_from_state_dict(sd)
    num_anchors = arch.pop("_num_anchors")
    config = dict(settings, **arch)
    model, config = build_model(config)
    if len(config["aspect_ratios"]) != num_anchors:
        raise ValueError(
            f"the state_dict's RPN head has {num_anchors} anchors per location but aspect_ratios "
            f"{config['aspect_ratios']} gives {len(config['aspect_ratios'])}"
        )
    missing = model.state_dict().keys() - sd.keys()
    for k in list(missing):
        if k.endswith("num_batches_tracked"):
            sd[k] = torch.tensor(0)
    model.load_state_dict(sd, strict=True)
    return model.eval(), config


def resized_size(height, width, min_size, max_size):
    """Output size of GeneralizedRCNNTransform's resize (scale computed in float32, then floor)."""
    s = min(np.float32(min_size) / np.float32(min(height, width)), np.float32(max_size) / np.float32(max(height, width)))
    s = float(np.float32(s))
    return int(math.floor(height * s)), int(math.floor(width * s))


def resize_like_torchvision(grey_u8, min_size, max_size):
    """The resize the C++ stage does (cv::resize, INTER_LINEAR, float): the same as torchvision's
    bilinear interpolate with align_corners=False. Returns float32 in [0, 1] and the new size."""
    h, w = grey_u8.shape[:2]
    nh, nw = resized_size(h, w, min_size, max_size)
    img = grey_u8.astype(np.float32) / 255.0
    if (nh, nw) != (h, w):
        img = cv2.resize(img, (nw, nh), interpolation=cv2.INTER_LINEAR)
    return img, (nh, nw)
