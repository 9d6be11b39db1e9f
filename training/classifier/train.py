#!/usr/bin/python3
"""Train the cell content classifier (docs/method.md §4.6) on `combmap dataset export --kind classification`.

XResNet-18 (ResNet-18 with the bag-of-tricks stem of three 3x3 convolutions and average-pool
shortcuts, half-width: ~2.8 M parameters), grey 128 x 128 crops, cross-entropy, class-balanced
sampling (the simulated comb is mostly honey), augmentations drawn fresh for every use of a crop:
brightness, contrast, gamma, defocus, horizontal and vertical flips.

Writes into --out:
  cell_classifier.onnx            fp32, opset 12, input [N,1,128,128], output softmax [N,7]
  cell_classifier.yaml            what the C++ stage needs to use it (classes, normalisation, size)
  cell_classifier_confusion.csv   validation confusion matrix (counts), the filter's sensor model
  cell_classifier_metrics.json    validation/test macro P/R, schedule, wall time
Run with Debian's /usr/bin/python3 (torch, cv2). Deterministic for a seed on one thread count.

Nothing is selected: the schedule is fixed by --iters (or --max-minutes) and the last weights are
shipped; validation gives the filter's confusion matrix, and the test split is scored once, after
training, and only reported.

Real crops (--real DIR, a `combmap dataset from-real` folder: crops of real marked images cut as
classify.xresnet cuts them, each labelled only capped or open): every iteration adds --real-batch
real crops, half capped and half open, to the simulated batch. The simulated crops keep the 7-class
cross-entropy; a real crop has no 7-class label, so its loss is the binary cross-entropy of
P(capped_brood) + P(honey) (the classes `combmap eval real` counts as "called capped") against its
mark, weighted by --real-weight. Real crops get stronger augmentations than the simulated ones
(the real images vary in exposure, optics and resolution, and there are few of them): the same
gamma/contrast/brightness/defocus/flips, plus a resolution loss (down to 1/4 and back, half the
crops: the brood-counter frame is 3.8x coarser than the gantry's tiles) and sensor noise. Scale
errors are in the crops themselves (`from-real --scale-factors`). With --real, checkpoints are
followed: every --eval-every iterations the net is scored on the real val split (its capped and
open agreement) and on up to --eval-sim-crops simulated val crops; the weights exported are those
of the checkpoint with the highest min(capped agreement, open agreement) on real val among those
whose simulated val accuracy is at most --max-sim-drop points below the starting net's (the last
checkpoint if none is). The real test split, if any, is scored once at the end and only reported.
--real may be given more than once (e.g. two cameras' looks): the train splits are pooled, and each
folder's val split is scored on its own, the min then running over every folder's capped and open
agreement (a folder without val crops, e.g. one cut with --split 1,0,0, only trains).
--real-folder-weight W, given once per --real in the same order (or not at all: every folder 1),
scales the capped-vs-open loss of that folder's train crops (a look that should teach less, e.g.
gantry tiles whose open cells under wings and legs pull light textured crops toward open); the
folders are still sampled pooled, so a folder's share of the real batch is its share of the crops.

Fine-tuning (--init MODEL.onnx, e.g. models/cell_classifier_w16.onnx on `combmap dataset
from-review` crops): only ONNX files are shipped, and their export folded every BatchNorm into the
convolution before it. The folded weights and biases are put back into the torch net in graph
order, each shape checked (an error names the first that differs); a folded bias becomes its
BatchNorm's shift, with mean 0 and variance 1 - eps, so the BatchNorm is the identity plus the
bias. The BatchNorms stay in eval mode while fine-tuning (their statistics are not re-estimated on
a few corrected crops); their scale and shift train as the convolution's per-channel scale and
bias. The normalisation (mean, std) is the model's own, from its .yaml sidecar. Before the first
step the loaded net must give OpenCV DNN's softmax of the ONNX file on up to 32 crops of --data
within 1e-4 (max |diff| of a probability), or the script stops.
"""
import argparse
import csv
import json
import math
import os
import random
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

CLASSES = ["egg", "larva", "capped_brood", "pollen", "nectar", "honey", "other"]


# ---------------------------------------------------------------- model
def conv_bn(c_in, c_out, stride=1, relu=True, zero_bn=False):
    bn = nn.BatchNorm2d(c_out)
    if zero_bn:  # bag of tricks: the last BN of each residual branch starts at zero
        nn.init.zeros_(bn.weight)
    layers = [nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False), bn]
    if relu:
        layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class BasicBlock(nn.Module):
    def __init__(self, c_in, c_out, stride):
        super().__init__()
        self.branch = nn.Sequential(conv_bn(c_in, c_out, stride), conv_bn(c_out, c_out, relu=False, zero_bn=True))
        shortcut = []
        if stride != 1:  # ResNet-D: average-pool, then a 1x1 conv, instead of a strided 1x1 conv
            shortcut.append(nn.AvgPool2d(2, stride, ceil_mode=True))
        if c_in != c_out:
            shortcut += [nn.Conv2d(c_in, c_out, 1, bias=False), nn.BatchNorm2d(c_out)]
        self.shortcut = nn.Sequential(*shortcut)

    def forward(self, x):
        return F.relu(self.branch(x) + self.shortcut(x))


class XResNet18(nn.Module):
    def __init__(self, num_classes=7, c_in=1, widths=(32, 64, 128, 256), stem=(32, 32, 32)):
        super().__init__()
        s = [c_in, *stem]
        self.stem = nn.Sequential(*[conv_bn(s[i], s[i + 1], 2 if i == 0 else 1) for i in range(3)],
                                  nn.MaxPool2d(3, 2, 1))
        blocks, c = [], stem[-1]
        for i, w in enumerate(widths):
            for j in range(2):
                blocks.append(BasicBlock(c, w, 2 if (j == 0 and i > 0) else 1))
                c = w
        self.blocks = nn.Sequential(*blocks)
        self.head = nn.Linear(c, num_classes)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, nonlinearity="relu")

    def forward(self, x):
        x = self.blocks(self.stem(x))
        return self.head(torch.flatten(F.adaptive_avg_pool2d(x, 1), 1))


class WithSoftmax(nn.Module):
    """What is exported: normalised input in, class probabilities out."""

    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, x):
        return F.softmax(self.net(x), dim=1)


# ---------------------------------------------------------------- starting from a shipped ONNX file
INIT_TOLERANCE = 1e-4  # max |softmax difference| between the loaded torch net and OpenCV DNN on the ONNX file


def read_sidecar(onnx_path):
    """mean, std and classes from the .yaml train.py wrote beside the ONNX file."""
    path = os.path.splitext(onnx_path)[0] + ".yaml"
    if not os.path.exists(path):
        sys.exit(f"error: --init {onnx_path}: its sidecar {path} is missing (mean, std, classes)")
    fields = {}
    for line in open(path):
        if ":" in line and not line.lstrip().startswith("#"):
            key, value = line.split(":", 1)
            fields[key.strip()] = value.strip()
    for key in ("mean", "std", "classes", "input_size_px"):
        if key not in fields:
            sys.exit(f"error: {path}: no '{key}'")
    classes = [c.strip() for c in fields["classes"].strip("[]").split(",")]
    if classes != CLASSES:
        sys.exit(f"error: {path}: classes {classes}, this script trains {CLASSES}")
    if int(fields["input_size_px"]) != 128:
        sys.exit(f"error: {path}: input_size_px {fields['input_size_px']}, this script trains 128")
    return float(fields["mean"]), float(fields["std"])


def folded_onnx_layers(onnx_path):
    """[(name, weight, bias)] of the ONNX file's Conv nodes in graph order, and the head's Gemm."""
    import onnx
    from onnx import numpy_helper
    graph = onnx.load(onnx_path).graph
    inits = {t.name: numpy_helper.to_array(t) for t in graph.initializer}
    convs, gemms = [], []
    for node in graph.node:
        if node.op_type not in ("Conv", "Gemm"):
            continue
        if len(node.input) < 3 or node.input[1] not in inits or node.input[2] not in inits:
            sys.exit(f"error: --init {onnx_path}: {node.op_type} node '{node.name}' has no weight and bias initialisers "
                     "(not a folded export of this script)")
        (convs if node.op_type == "Conv" else gemms).append((node.name or node.output[0], inits[node.input[1]], inits[node.input[2]]))
    if len(gemms) != 1:
        sys.exit(f"error: --init {onnx_path}: {len(gemms)} Gemm nodes, expected the one classification head")
    return convs, gemms[0]


def conv_bn_pairs(model):
    """Every Conv2d of the net with the BatchNorm2d right after it, in the order the net runs them."""
    modules = [m for m in model.modules() if isinstance(m, (nn.Conv2d, nn.BatchNorm2d))]
    pairs = []
    for a, b in zip(modules, modules[1:]):
        if isinstance(a, nn.Conv2d):
            if not isinstance(b, nn.BatchNorm2d):
                sys.exit("error: a convolution of the net has no BatchNorm after it")
            pairs.append((a, b))
    return pairs


def width_of(onnx_path):
    convs, _ = folded_onnx_layers(onnx_path)
    return int(convs[0][1].shape[0])  # the first stem convolution's output channels


def load_folded_onnx(model, onnx_path):
    """Puts the ONNX file's folded weights into the net (see the module docstring); exits naming the
    first layer whose shape differs."""
    convs, (head_name, head_w, head_b) = folded_onnx_layers(onnx_path)
    pairs = conv_bn_pairs(model)
    if len(convs) != len(pairs):
        sys.exit(f"error: --init {onnx_path}: {len(convs)} convolutions, the net has {len(pairs)}")
    with torch.no_grad():
        for i, ((name, w, b), (conv, bn)) in enumerate(zip(convs, pairs)):
            if tuple(w.shape) != tuple(conv.weight.shape) or tuple(b.shape) != (conv.out_channels,):
                sys.exit(f"error: --init {onnx_path}: convolution {i} ('{name}') has weight {list(w.shape)} and bias "
                         f"{list(b.shape)}, the net's has {list(conv.weight.shape)} and [{conv.out_channels}]")
            conv.weight.copy_(torch.from_numpy(w.copy()))
            bn.weight.fill_(1.0)
            bn.bias.copy_(torch.from_numpy(b.copy()))
            bn.running_mean.zero_()
            bn.running_var.fill_(1.0 - bn.eps)  # sqrt(var + eps) = 1
        if tuple(head_w.shape) != tuple(model.head.weight.shape):
            sys.exit(f"error: --init {onnx_path}: the head ('{head_name}') is {list(head_w.shape)}, the net's "
                     f"{list(model.head.weight.shape)}")
        model.head.weight.copy_(torch.from_numpy(head_w.copy()))
        model.head.bias.copy_(torch.from_numpy(head_b.copy()))


def check_against_opencv(model, onnx_path, crops, mean, std):
    """max |softmax difference| of the net and OpenCV DNN on the ONNX file, on these crops."""
    import cv2
    net = cv2.dnn.readNetFromONNX(onnx_path)
    x = ((torch.from_numpy(crops).float().unsqueeze(1) / 255.0) - mean) / std
    model.eval()
    with torch.no_grad():
        ref = F.softmax(model(x), 1).numpy()
    net.setInput(x.numpy())
    return float(np.abs(net.forward() - ref).max())


def freeze_batchnorm_statistics(model):
    """Training mode for everything but the BatchNorms (see the module docstring)."""
    model.train()
    for m in model.modules():
        if isinstance(m, nn.BatchNorm2d):
            m.eval()


# ---------------------------------------------------------------- data
def load_split(root, split, limit=None):
    import cv2
    path = os.path.join(root, split, "labels.csv")
    if not os.path.exists(path):
        sys.exit(f"error: {path} not found (expected a `combmap dataset export --kind classification` folder)")
    rows = list(csv.DictReader(open(path)))
    if limit:
        rows = rows[:limit]
    images = np.zeros((len(rows), 128, 128), np.uint8)
    labels = np.zeros(len(rows), np.int64)
    for i, r in enumerate(rows):
        img = cv2.imread(os.path.join(root, r["file"]), cv2.IMREAD_GRAYSCALE)
        if img is None:
            sys.exit(f"error: cannot read {os.path.join(root, r['file'])}")
        if img.shape != (128, 128):
            sys.exit(f"error: {r['file']} is {img.shape}, expected 128 x 128 (crop_output_px 128)")
        images[i] = img
        if r["class"] not in CLASSES:
            sys.exit(f"error: {path}: unknown class '{r['class']}'")
        labels[i] = CLASSES.index(r["class"])
    return images, labels, rows


def augment(x, gen):
    """x: [B,1,H,W] in [0,1]. docs/method.md §4.6/§4.1 augmentations, drawn per sample."""
    b = x.shape[0]
    u = lambda lo, hi: torch.rand(b, 1, 1, 1, generator=gen) * (hi - lo) + lo
    gamma = torch.exp(u(math.log(0.7), math.log(1.4)))
    x = x.clamp(1e-4, 1) ** gamma
    mean = x.mean(dim=(2, 3), keepdim=True)
    x = (x - mean) * u(0.7, 1.3) + mean + u(-0.12, 0.12)
    # defocus: Gaussian blur with sigma in [0, 2] px for half of the samples
    sig = u(0.0, 2.0).view(b) * (torch.rand(b, generator=gen) < 0.5)
    if (sig > 0.3).any():
        r = 5
        t = torch.arange(-r, r + 1, dtype=torch.float32)
        k = torch.exp(-(t.view(1, -1) ** 2) / (2 * sig.clamp(min=0.3).view(-1, 1) ** 2))
        k = k / k.sum(1, keepdim=True)  # [B, 2r+1]
        xp = F.pad(x.transpose(0, 1), (r, r, r, r), mode="reflect")  # [1,B,H+2r,W+2r]
        xp = F.conv2d(xp, k.view(b, 1, 1, -1), groups=b)
        xp = F.conv2d(xp, k.view(b, 1, -1, 1), groups=b)
        blurred = xp.transpose(0, 1)
        keep = (sig > 0.3).view(b, 1, 1, 1)
        x = torch.where(keep, blurred, x)
    flip_h = (torch.rand(b, generator=gen) < 0.5).view(b, 1, 1, 1)
    x = torch.where(flip_h, x.flip(3), x)
    flip_v = (torch.rand(b, generator=gen) < 0.5).view(b, 1, 1, 1)
    x = torch.where(flip_v, x.flip(2), x)
    return x.clamp(0, 1)


def augment_real(x, gen):
    """The simulated crops' augmentations, then a resolution loss and sensor noise (see above)."""
    x = augment(x, gen)
    b, _, h, w = x.shape
    low = torch.rand(b, generator=gen) < 0.5
    if low.any():
        side = int(torch.randint(h // 4, h, (1,), generator=gen))  # one size per batch: a coarser camera
        small = F.interpolate(x[low], size=(side, side), mode="area")
        x = x.clone()
        x[low] = F.interpolate(small, size=(h, w), mode="bilinear", align_corners=False)
    sigma = torch.rand(b, 1, 1, 1, generator=gen) * 0.04
    x = x + sigma * torch.randn(x.shape, generator=gen)
    return x.clamp(0, 1)


CAPPED_CLASSES = [CLASSES.index("capped_brood"), CLASSES.index("honey")]
OPEN_CLASSES = [i for i in range(len(CLASSES)) if i not in CAPPED_CLASSES]


def capped_loss(logits, capped, weight):
    """Binary cross-entropy of P(capped_brood) + P(honey) against the marks (1 capped, 0 open), from
    the logits without forming the probabilities (log-sum-exp over each group); each crop's term
    times its folder's weight, averaged over the batch (all weights 1: the plain mean)."""
    total = torch.logsumexp(logits, 1)
    log_capped = torch.logsumexp(logits[:, CAPPED_CLASSES], 1) - total
    log_open = torch.logsumexp(logits[:, OPEN_CLASSES], 1) - total
    return -(weight * (capped * log_capped + (1 - capped) * log_open)).mean()


def load_real_split(root, split):
    """Crops and capped labels of a `combmap dataset from-real` split (empty arrays when it has none)."""
    import cv2
    path = os.path.join(root, split, "labels.csv")
    if not os.path.exists(path):
        sys.exit(f"error: {path} not found (expected a `combmap dataset from-real` folder)")
    rows = list(csv.DictReader(open(path)))
    images = np.zeros((len(rows), 128, 128), np.uint8)
    capped = np.zeros(len(rows), np.float32)
    for i, r in enumerate(rows):
        for key in ("file", "capped", "scale_factor"):
            if key not in r:
                sys.exit(f"error: {path}: no '{key}' column (not a `combmap dataset from-real` folder)")
        img = cv2.imread(os.path.join(root, r["file"]), cv2.IMREAD_GRAYSCALE)
        if img is None or img.shape != (128, 128):
            sys.exit(f"error: {os.path.join(root, r['file'])}: missing or not 128 x 128")
        images[i] = img
        capped[i] = float(r["capped"])
    return images, capped, rows


def capped_agreement(model, images, capped, mean, std):
    """(capped called capped_brood or honey, open called neither), by argmax as `combmap eval real`
    counts them; None where the split has no such crop."""
    if len(images) == 0:
        return None, None
    best = predict(model, images, mean, std).argmax(1)
    called = np.isin(best, CAPPED_CLASSES)
    c, o = capped > 0.5, capped < 0.5
    return (float(called[c].mean()) if c.any() else None, float((~called[o]).mean()) if o.any() else None)


# ---------------------------------------------------------------- evaluation
def predict(model, images, mean, std, batch=256):
    model.eval()
    out = []
    with torch.no_grad():
        for i in range(0, len(images), batch):
            x = torch.from_numpy(images[i:i + batch]).float().unsqueeze(1) / 255.0
            out.append(F.softmax(model((x - mean) / std), 1))
    return torch.cat(out).numpy() if out else np.zeros((0, len(CLASSES)), np.float32)


def confusion(labels, pred):
    cm = np.zeros((len(CLASSES), len(CLASSES)), np.int64)
    for t, p in zip(labels, pred):
        cm[t, p] += 1
    return cm


def macro_pr(cm):
    """Macro precision and recall in %, over the classes present in the ground truth (None: no crops)."""
    present = cm.sum(1) > 0
    if not present.any():
        return None, None
    tp = np.diag(cm).astype(float)
    prec = np.divide(tp, cm.sum(0), out=np.zeros_like(tp), where=cm.sum(0) > 0)
    rec = np.divide(tp, cm.sum(1), out=np.zeros_like(tp), where=present)
    return 100 * prec[present].mean(), 100 * rec[present].mean()


def write_confusion_csv(path, cm):
    with open(path, "w") as f:
        f.write("true\\predicted," + ",".join(CLASSES) + "\n")
        for i, c in enumerate(CLASSES):
            row = cm[i].copy()
            if row.sum() == 0:  # the filter rejects all-zero rows: an unseen class counts as perfect
                row[i] = 1
            f.write(c + "," + ",".join(str(int(v)) for v in row) + "\n")


# ---------------------------------------------------------------- real crops and checkpoints
class RealCrops:
    """The real crops of one or more --real folders: train pooled (sampled half capped, half open),
    val per folder (checkpoints), test per folder (reported)."""

    def __init__(self, roots, folder_weights=None):
        self.roots = roots
        self.folder_weights = list(folder_weights) if folder_weights else [1.0] * len(roots)
        if len(self.folder_weights) != len(roots) or min(self.folder_weights) < 0:
            sys.exit(f"error: --real-folder-weight {self.folder_weights}: give one weight >= 0 per --real "
                     f"({len(roots)} folders), or none")
        train = [load_real_split(r, "train")[:2] for r in roots]
        self.train = (np.concatenate([t[0] for t in train]), np.concatenate([t[1] for t in train]))
        # each train crop's loss weight: its folder's
        self.weight = np.concatenate([np.full(len(t[1]), w, np.float32) for t, w in zip(train, self.folder_weights)])
        # val and test at the true scale only (scale_factor 1): the crops `combmap eval real` classifies
        self.val = {r: self.true_scale(load_real_split(r, "val")) for r in roots}
        self.test = {r: self.true_scale(load_real_split(r, "test")) for r in roots}
        cap = self.train[1] > 0.5
        self.capped_idx, self.open_idx = np.flatnonzero(cap), np.flatnonzero(~cap)
        if not len(self.capped_idx) or not len(self.open_idx):
            sys.exit(f"error: --real {', '.join(roots)}: the train splits need capped and open crops "
                     f"({len(self.capped_idx)} capped, {len(self.open_idx)} open)")

    @staticmethod
    def true_scale(split):
        images, capped, rows = split
        keep = np.array([abs(float(r["scale_factor"]) - 1.0) < 1e-6 for r in rows], bool)
        return images[keep], capped[keep]

    @staticmethod
    def pooled(sets):
        return (np.concatenate([x for x, _ in sets.values()]), np.concatenate([c for _, c in sets.values()]))

    def val_crops(self):
        return sum(len(c) for _, c in self.val.values())

    def batch(self, n, rng):
        half = n // 2
        idx = np.concatenate([rng.choice(self.capped_idx, n - half), rng.choice(self.open_idx, half)])
        return (torch.from_numpy(self.train[0][idx]).float().unsqueeze(1) / 255.0, torch.from_numpy(self.train[1][idx]),
                torch.from_numpy(self.weight[idx]))

    def report(self, model, mean, std, args):
        """Agreement on train, val and test pooled over the folders, and per folder for val and test."""
        out = {"folders": self.roots, "folder_weights": self.folder_weights, "real_batch": args.real_batch,
               "real_weight": args.real_weight}
        for name, sets in (("train", {"all": self.train}), ("val", self.val), ("test", self.test)):
            for key, (x, c) in [("", self.pooled(sets))] + ([(r, xc) for r, xc in sets.items()] if name != "train" else []):
                cc, oo = capped_agreement(model, x, c, mean, std)
                entry = {"crops": int(len(c)), "capped": int((c > 0.5).sum()), "capped_called_capped": cc, "open_called_open": oo}
                if key:
                    out.setdefault(name + "_per_folder", {})[key] = entry
                else:
                    out[name] = entry
        print("real crops (argmax capped_brood/honey):", json.dumps({k: out[k] for k in ("train", "val", "test")}), flush=True)
        return out


def load_real(args):
    real = RealCrops(args.real, args.real_folder_weight)
    print(f"real crops from {', '.join(args.real)}: train {len(real.train[1])} ({len(real.capped_idx)} capped), "
          f"val {real.val_crops()} ({', '.join(str(len(c)) for _, c in real.val.values())}), "
          f"test {sum(len(c) for _, c in real.test.values())}; folder weights {real.folder_weights}", flush=True)
    if not real.val_crops():
        print("warning: --real has no val crops: no checkpoint can be told from another; the last is exported", flush=True)
    return real


class CheckpointTracker:
    """Scores checkpoints on real val and a fixed sample of simulated val, keeps the best weights (see above)."""

    def __init__(self, args, real, va_x, va_y, mean, std, rng):
        self.real, self.mean, self.std, self.max_drop = real, mean, std, args.max_sim_drop
        pick = np.sort(rng.permutation(len(va_y))[:args.eval_sim_crops]) if len(va_y) else np.zeros(0, np.int64)
        self.sim_x, self.sim_y = va_x[pick], va_y[pick]
        self.history, self.best_iter, self.best_key, self.best_state, self.start_sim = [], None, None, None, None

    def score(self, model, it):
        # Each val folder's capped and open agreement: the checkpoint's real score is the lowest of
        # them, so that no folder's look (nor class) is bought with another's.
        per_folder = {r: capped_agreement(model, x, c, self.mean, self.std) for r, (x, c) in self.real.val.items() if len(c)}
        agreements = [v for pair in per_folder.values() for v in pair if v is not None]
        cc, oo = capped_agreement(model, *self.real.pooled(self.real.val), self.mean, self.std)
        sim = float((predict(model, self.sim_x, self.mean, self.std).argmax(1) == self.sim_y).mean() * 100) if len(self.sim_y) else None
        if self.start_sim is None:
            self.start_sim = sim
        eligible = sim is None or self.start_sim is None or sim >= self.start_sim - self.max_drop
        real_score = min(agreements) if agreements else 0.0
        self.history.append({"iter": it, "real_val_capped_called_capped": cc, "real_val_open_called_open": oo,
                             "real_val_per_folder": {r: {"capped_called_capped": a, "open_called_open": b} for r, (a, b) in per_folder.items()},
                             "sim_val_accuracy": sim, "eligible": eligible})
        fmt_pct = lambda v: "-" if v is None else f"{100 * v:.1f}"
        folders = "; ".join(f"{os.path.basename(os.path.normpath(r))} {fmt_pct(a)} / {fmt_pct(b)}" for r, (a, b) in per_folder.items())
        print(f"checkpoint {it}: real val capped->capped {fmt_pct(cc)} open->open {fmt_pct(oo)} ({folders}); "
              f"sim val {'-' if sim is None else f'{sim:.2f}'} % ({len(self.sim_y)} crops){'' if eligible else ' (not eligible)'}",
              flush=True)
        key = (eligible, real_score, it)  # eligible first, then the real score, then the later
        if it > 0 and (self.best_key is None or key > self.best_key):
            self.best_key, self.best_iter = key, it
            self.best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}

    def restore_best(self, model):
        if self.best_state is not None:
            model.load_state_dict(self.best_state)
            print(f"exporting checkpoint {self.best_iter} (eligible {self.best_key[0]}, min real val agreement "
                  f"{100 * self.best_key[1]:.1f} %)", flush=True)


# ---------------------------------------------------------------- main
def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="the classification/ folder of a dataset export")
    ap.add_argument("--out", required=True)
    ap.add_argument("--iters", type=int, default=2000)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--lr", type=float, default=3e-3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--max-minutes", type=float, default=25.0, help="stop training early after this wall time")
    ap.add_argument("--width", type=int, default=0, help="stem and first-stage width (32, the default: the ~2.8 M-parameter net; 16: a quarter of the compute); with --init, that model's")
    ap.add_argument("--init", default="", help="fine-tune from this ONNX file this script wrote (e.g. models/cell_classifier_w16.onnx), "
                                               "with its .yaml sidecar's normalisation (see above)")
    ap.add_argument("--real", action="append", default=[],
                    help="a `combmap dataset from-real` folder: real crops labelled capped/open (see above); "
                         "give it again for more folders (train pooled, val and test per folder)")
    ap.add_argument("--real-batch", type=int, default=16, help="real crops per iteration (half capped, half open)")
    ap.add_argument("--real-weight", type=float, default=1.0, help="weight of the real crops' capped-vs-open loss")
    ap.add_argument("--real-folder-weight", type=float, action="append", default=[],
                    help="once per --real, in its order: that folder's train crops' loss weight (times --real-weight; default 1 each)")
    ap.add_argument("--eval-every", type=int, default=100, help="with --real: iterations between checkpoints")
    ap.add_argument("--eval-sim-crops", type=int, default=2000, help="with --real: simulated val crops scored at a checkpoint")
    ap.add_argument("--max-sim-drop", type=float, default=0.5,
                    help="with --real: a checkpoint is eligible if its simulated val accuracy is within this many points of the start's")
    ap.add_argument("--limit", type=int, default=0, help="use only the first n crops of each split (smoke test)")
    ap.add_argument("--log-every", type=int, default=25)
    args = ap.parse_args()

    t0 = time.time()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)
    random.seed(args.seed)
    gen = torch.Generator().manual_seed(args.seed)
    os.makedirs(args.out, exist_ok=True)

    limit = args.limit or None
    tr_x, tr_y, _ = load_split(args.data, "train", limit)
    va_x, va_y, _ = load_split(args.data, "val", limit)
    te_x, te_y, _ = load_split(args.data, "test", limit)
    counts = np.bincount(tr_y, minlength=len(CLASSES))
    print("train crops per class:", dict(zip(CLASSES, counts.tolist())), flush=True)
    if len(tr_y) == 0:
        sys.exit(f"error: {args.data}: the train split has no crops")
    if args.init:
        mean, std = read_sidecar(args.init)
    else:
        mean = float(tr_x.mean() / 255.0)
        std = float(tr_x.std() / 255.0)
    real = load_real(args) if args.real else None
    by_class = [np.flatnonzero(tr_y == c) for c in range(len(CLASSES))]
    present = [c for c in range(len(CLASSES)) if len(by_class[c])]

    w = args.width or (width_of(args.init) if args.init else 32)
    model = XResNet18(len(CLASSES), widths=(w, 2 * w, 4 * w, 8 * w), stem=(w, w, w))
    n_params = sum(p.numel() for p in model.parameters())
    print(f"XResNet-18: {n_params / 1e6:.2f} M parameters", flush=True)
    init_max_diff = None
    if args.init:
        load_folded_onnx(model, args.init)
        check_crops = np.concatenate([tr_x, va_x])[:32]
        init_max_diff = check_against_opencv(model, args.init, check_crops, mean, std)
        print(f"initialised from {args.init}: torch vs OpenCV DNN on {len(check_crops)} crops of {args.data}: "
              f"max |diff| {init_max_diff:.2e} (tolerance {INIT_TOLERANCE:g})", flush=True)
        if init_max_diff > INIT_TOLERANCE:
            sys.exit(f"error: --init {args.init}: the loaded net differs from OpenCV DNN by {init_max_diff:.3g} "
                     f"(> {INIT_TOLERANCE:g}): not the net this script trains")
    opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=1e-4)
    max_s = args.max_minutes * 60

    def lr_at(progress):  # linear warm-up over 5 %, then cosine to 0
        return args.lr * (progress / 0.05 if progress < 0.05 else 0.5 * (1 + math.cos(math.pi * (progress - 0.05) / 0.95)))
    rng = np.random.default_rng(args.seed)
    it, loss_avg = 0, None
    tracker = CheckpointTracker(args, real, va_x, va_y, mean, std, rng) if real else None
    if tracker:
        tracker.score(model, 0)
    t_train = time.time()
    for it in range(1, args.iters + 1):
        # progress by iterations or by the wall-time budget, whichever is further, so the schedule
        # always anneals before --max-minutes on a loaded machine
        progress = min(1.0, max((it - 1) / args.iters, (time.time() - t_train) / max_s))
        for g in opt.param_groups:
            g["lr"] = lr_at(progress)
        if args.init:
            freeze_batchnorm_statistics(model)
        else:
            model.train()
        # class-balanced: a class uniformly, then a crop of it
        cls = rng.choice(present, args.batch)
        idx = np.array([by_class[c][rng.integers(len(by_class[c]))] for c in cls])
        x = torch.from_numpy(tr_x[idx]).float().unsqueeze(1) / 255.0
        x = (augment(x, gen) - mean) / std
        y = torch.from_numpy(tr_y[idx])
        if real:
            rx, rc, rw = real.batch(args.real_batch, rng)
            logits = model(torch.cat([x, (augment_real(rx, gen) - mean) / std]))
            loss = F.cross_entropy(logits[:len(y)], y) + args.real_weight * capped_loss(logits[len(y):], rc, rw)
        else:
            loss = F.cross_entropy(model(x), y)
        opt.zero_grad()
        loss.backward()
        opt.step()
        loss_avg = loss.item() if loss_avg is None else 0.95 * loss_avg + 0.05 * loss.item()
        if it % args.log_every == 0 or it == 1:
            print(f"iter {it}/{args.iters} loss {loss_avg:.4f} lr {opt.param_groups[0]['lr']:.2e} "
                  f"{time.time() - t0:.0f} s", flush=True)
        last = progress >= 1.0 or it == args.iters
        if tracker and (it % args.eval_every == 0 or last):
            tracker.score(model, it)
        if progress >= 1.0:
            print(f"stopping at iter {it}: --max-minutes {args.max_minutes} reached", flush=True)
            break
    train_s = time.time() - t0
    if tracker:
        tracker.restore_best(model)

    va_p = predict(model, va_x, mean, std).argmax(1)
    te_p = predict(model, te_x, mean, std).argmax(1)
    va_cm, te_cm = confusion(va_y, va_p), confusion(te_y, te_p)
    vp, vr = macro_pr(va_cm)
    tp, tr = macro_pr(te_cm)
    pct = lambda v: "-" if v is None else f"{v:.1f}"
    print(f"val macro P {pct(vp)} R {pct(vr)} ({len(va_y)} crops); test macro P {pct(tp)} R {pct(tr)} ({len(te_y)} crops)", flush=True)
    if len(va_y) == 0:
        print("warning: no validation crops: the confusion matrix written is the identity, not a measurement "
              "(keep the confusion matrix of the model you started from, or make a set with a val share)", flush=True)
    print("val confusion (rows true, cols predicted):\n", va_cm, flush=True)

    # ---- export and check OpenCV DNN against torch
    onnx_path = os.path.join(args.out, "cell_classifier.onnx")
    wrapper = WithSoftmax(model).eval()
    dummy = torch.zeros(2, 1, 128, 128)
    torch.onnx.export(wrapper, dummy, onnx_path, opset_version=12, input_names=["input"],
                      output_names=["probabilities"],
                      dynamic_axes={"input": {0: "batch"}, "probabilities": {0: "batch"}})
    wrapper.eval()
    import cv2
    net = cv2.dnn.readNetFromONNX(onnx_path)
    check = va_x[:16] if len(va_x) else tr_x[:16]
    xc = ((torch.from_numpy(check).float().unsqueeze(1) / 255.0) - mean) / std
    with torch.no_grad():
        ref = wrapper(xc).numpy()
    net.setInput(xc.numpy())
    got = net.forward()
    max_diff = float(np.abs(got - ref).max())
    print(f"OpenCV DNN vs torch on {len(check)} crops: max |diff| {max_diff:.2e}", flush=True)
    if max_diff > 1e-4:
        sys.exit(f"error: OpenCV DNN output differs from torch by {max_diff}")

    crop_mm = 10.6
    opts = os.path.join(args.data, "options.yaml")
    if os.path.exists(opts):
        for line in open(opts):
            if line.strip().startswith("classification_crop_mm:"):
                crop_mm = float(line.split(":", 1)[1])
    with open(os.path.join(args.out, "cell_classifier.yaml"), "w") as f:
        f.write("# Written by training/classifier/train.py: how to feed cell_classifier.onnx.\n")
        f.write("# pixel value v in [0,255] -> (v / 255 - mean) / std; input [N,1,size,size]; output softmax.\n")
        f.write("format: combmap_cell_classifier_v1\n")
        f.write(f"input_size_px: 128\n")
        f.write(f"crop_mm: {crop_mm}\n")
        f.write(f"mean: {mean:.9g}\n")
        f.write(f"std: {std:.9g}\n")
        f.write("classes: [" + ", ".join(CLASSES) + "]\n")
        f.write("output: probabilities\n")
    write_confusion_csv(os.path.join(args.out, "cell_classifier_confusion.csv"), va_cm)
    metrics = {
        "parameters": n_params, "width": w, "iterations": it, "batch": args.batch, "lr": args.lr, "seed": args.seed,
        "threads": args.threads, "train_wall_s": round(train_s, 1), "total_wall_s": round(time.time() - t0, 1),
        "train_counts": dict(zip(CLASSES, counts.tolist())),
        "val": {"macro_precision": vp, "macro_recall": vr, "confusion": va_cm.tolist(), "crops": len(va_y)},
        "test": {"macro_precision": tp, "macro_recall": tr, "confusion": te_cm.tolist(), "crops": len(te_y)},
        "opencv_max_abs_diff": max_diff, "normalisation": {"mean": mean, "std": std},
        "init": args.init or None, "init_opencv_max_abs_diff": init_max_diff,
    }
    if real:
        metrics["real"] = real.report(model, mean, std, args)
        metrics["checkpoints"] = tracker.history
        metrics["selected_checkpoint"] = tracker.best_iter
    json.dump(metrics, open(os.path.join(args.out, "cell_classifier_metrics.json"), "w"), indent=1)
    print(f"done in {time.time() - t0:.0f} s -> {args.out}", flush=True)


if __name__ == "__main__":
    main()
