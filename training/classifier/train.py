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
        loss = F.cross_entropy(model(x), y)
        opt.zero_grad()
        loss.backward()
        opt.step()
        loss_avg = loss.item() if loss_avg is None else 0.95 * loss_avg + 0.05 * loss.item()
        if it % args.log_every == 0 or it == 1:
            print(f"iter {it}/{args.iters} loss {loss_avg:.4f} lr {opt.param_groups[0]['lr']:.2e} "
                  f"{time.time() - t0:.0f} s", flush=True)
        if progress >= 1.0:
            print(f"stopping at iter {it}: --max-minutes {args.max_minutes} reached", flush=True)
            break
    train_s = time.time() - t0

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
    json.dump(metrics, open(os.path.join(args.out, "cell_classifier_metrics.json"), "w"), indent=1)
    print(f"done in {time.time() - t0:.0f} s -> {args.out}", flush=True)


if __name__ == "__main__":
    main()
