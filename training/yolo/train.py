#!/usr/bin/python3
"""Trains the reduced YOLOv5-style cell detector (model.py) from scratch on the simulator's COCO
detection dataset (`combmap dataset export --kind detection`, docs/datasets.md), then exports it
to ONNX in ultralytics' YOLOv5 export layout (opset 12, fp32, cached grid) and checks that
OpenCV DNN gives what torch gives. See README.md beside this file for the commands.

Images are resampled by --image-scale (INTER_AREA, as the C++ stage does), so a 1920 x 1080 tile
at 67 um/px becomes 768 x 432 and a cell ~32 px across. Training samples are random crops
(--crop-px) with scale jitter; every time a sample is drawn it gets fresh docs/method.md §4.1
augmentations: brightness, contrast, gamma, defocus (Gaussian blur), horizontal and vertical
flips. The loss is YOLOv5's: CIoU box loss, objectness BCE with the IoU as target, class BCE,
targets assigned to anchors by width/height ratio (< --anchor-t) in the cell of the centre and
its two nearest neighbours.

Selection on validation only: every --val-every iterations the EMA weights detect the val split
(whole images, score >= 0.1 and class-agnostic NMS at 0.3 as the C++ stage), AP50 per class is
computed (training/detection_ap.py) and the checkpoint with the best mean of the two classes is
the one exported (<name>.pt/.onnx; the history is <name>_val.json). The test split is never
read here: evaluate.py reports it once, on the selected model.
"""

import argparse
import copy
import json
import math
import os
import random
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from model import CellYolo  # noqa: E402
from detection_ap import ap50_per_class  # noqa: E402


# ------------------------------------------------------------------------------------- data
def load_split(dataset_dir, split, image_scale):
    """Images (uint8, resampled) and per-image targets [class 0/1, x1, y1, x2, y2] in their px."""
    path = Path(dataset_dir) / "annotations" / f"{split}.json"
    if not path.exists():
        raise SystemExit(f"error: {path}: no such file (export with: combmap dataset export --kind detection)")
    coco = json.loads(path.read_text())
    boxes = {img["id"]: [] for img in coco["images"]}
    for a in coco["annotations"]:
        x, y, w, h = a["bbox"]
        boxes[a["image_id"]].append([a["category_id"] - 1, x, y, x + w, y + h])
    images, targets = [], []
    for img in coco["images"]:
        file = Path(dataset_dir) / img["file_name"]
        im = cv2.imread(str(file), cv2.IMREAD_GRAYSCALE)
        if im is None:
            raise SystemExit(f"error: {file}: cannot read the image")
        if image_scale != 1:
            im = cv2.resize(im, None, fx=image_scale, fy=image_scale,
                            interpolation=cv2.INTER_AREA if image_scale < 1 else cv2.INTER_LINEAR)
        t = np.array(boxes[img["id"]], dtype=np.float32).reshape(-1, 5)
        t[:, 1:] *= image_scale
        images.append(im)
        targets.append(t)
    return images, targets


WORKER_SPACING_MM = 5.3
CELL_RADIUS_MM = 2.4  # the simulator's boxes: centre +- the opening's inner radius
LETTERBOX_GREY = 114  # what the stage pads an image with (detect_yolo.onnx)


def median_spacing_px(centres):
    """Median nearest-neighbour distance of marked cell centres (N x 2 px): one lattice spacing."""
    d2 = ((centres[:, None] - centres[None]) ** 2).sum(-1)
    np.fill_diagonal(d2, np.inf)
    return float(np.median(np.sqrt(d2.min(1))))


def marked_training_image(im, centres, boxed, scale_mm, working_scale_mm, mask_spacing_px=0.0, min_side_px=0):
    """A real image with marked cells as a training image at the working scale (what the stage
    resamples to). `centres` (N x 2, image px) are every marked site; `boxed` (N bools) says which
    get a box, centre +- 2.4 mm: a cell in view, 'fully visible' unless the image border cuts it
    ('partially occluded', as the simulator labels cells the border cuts). With `mask_spacing_px`
    > 0 only the marked region (a disc of 0.8 spacing around each site) is used, because the
    image's other cells are unmarked; else every cell is marked and the mask is the whole image.
    An image smaller than `min_side_px` at the working scale is padded with letterbox grey, as the
    stage pads it, so crops keep the working scale. Returns (image, targets, mask, factor)."""
    f = scale_mm / working_scale_mm
    im = cv2.resize(im, None, fx=f, fy=f, interpolation=cv2.INTER_AREA if f < 1 else cv2.INTER_LINEAR)
    c = centres[boxed] * f
    r = CELL_RADIUS_MM / working_scale_mm
    t = np.concatenate([np.zeros((len(c), 1), np.float32), c - r, c + r], axis=1).astype(np.float32)
    h, w = im.shape
    tolerance = 0.5
    cut = (t[:, 1] < -tolerance) | (t[:, 2] < -tolerance) | (t[:, 3] > w + tolerance) | (t[:, 4] > h + tolerance)
    t[cut, 0] = 1
    t[:, [1, 3]] = np.clip(t[:, [1, 3]], 0, w)
    t[:, [2, 4]] = np.clip(t[:, [2, 4]], 0, h)
    if mask_spacing_px > 0:
        mask = np.zeros(im.shape, np.uint8)
        for x, y in centres * f:
            cv2.circle(mask, (int(round(x)), int(round(y))), int(round(0.8 * mask_spacing_px * f)), 255, -1)
    else:
        mask = np.full(im.shape, 255, np.uint8)
    pad_y, pad_x = max(0, min_side_px - h), max(0, min_side_px - w)
    if pad_y or pad_x:
        top, left = pad_y // 2, pad_x // 2
        im = cv2.copyMakeBorder(im, top, pad_y - top, left, pad_x - left, cv2.BORDER_CONSTANT, value=LETTERBOX_GREY)
        mask = cv2.copyMakeBorder(mask, top, pad_y - top, left, pad_x - left, cv2.BORDER_CONSTANT, value=255)
        t[:, [1, 3]] += left
        t[:, [2, 4]] += top
    return im, t, mask, f


def read_grey(path):
    im = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if im is None:
        raise SystemExit(f"error: {path}: cannot read the image")
    return im


def load_real(spec, working_scale_mm, log):
    """A real image with every cell marked (biorobotics format: IMAGE.png + IMAGE.json) as a
    training image at the working scale: its pixel size from the marked lattice (median
    nearest-neighbour spacing = 5.3 mm), boxes centre +- 2.4 mm, and a mask of the marked region
    (crops are drawn inside it; unmarked comb would teach 'no cell')."""
    image = Path(spec)
    marks = json.loads(image.with_suffix(".json").read_text())
    centres = np.array([[c["center_x"], c["center_y"]] for c in marks], dtype=np.float32)
    spacing = median_spacing_px(centres)
    scale_mm = WORKER_SPACING_MM / spacing
    im, t, mask, f = marked_training_image(read_grey(image), centres, np.ones(len(centres), bool), scale_mm,
                                           working_scale_mm, mask_spacing_px=spacing)
    log(f"real: {image.name}: {len(centres)} marked cells, spacing {spacing:.1f} px = {1000 * scale_mm:.1f} um/px, "
        f"resampled x{f:.3f} to {im.shape[1]}x{im.shape[0]}")
    return im, t, mask


MARK_IN_VIEW = {1: "open_cell", 2: "capped_cell"}  # boxed; 3 cell_under_bee: a site, no box
MARK_UNDER_BEE = 3


def load_real_marks(marks_file, images_dir, working_scale_mm, min_side_px, log):
    """The images of a COCO-like marks file (`marked_cells.json`, docs/coco.md "Marked real images",
    what `combmap eval real` reads) as training images: every open_cell / capped_cell mark a box,
    no box on a cell_under_bee site (the net learns "no cell on a bee"); pixel size from the
    image's scale_um_per_px, else from the marks' lattice; with every_cell_marked (the default) the
    whole image is used, else only the marked region. `images_dir` is where the images are (the
    marks file's folder when empty). Returns [(image, targets, mask)]."""
    marks_file = Path(marks_file)
    if not marks_file.exists():
        raise SystemExit(f"error: --real-marks {marks_file}: no such file")
    coco = json.loads(marks_file.read_text())
    folder = Path(images_dir) if images_dir else marks_file.parent
    if not folder.is_dir():
        raise SystemExit(f"error: --real-images {folder}: no such folder")
    sites = {img["id"]: [] for img in coco["images"]}
    for a in coco["annotations"]:
        if a["category_id"] not in MARK_IN_VIEW and a["category_id"] != MARK_UNDER_BEE:
            raise SystemExit(f"error: {marks_file}: annotation {a.get('id')}: category_id {a['category_id']} "
                             "is none of 1 open_cell, 2 capped_cell, 3 cell_under_bee")
        if a["image_id"] not in sites:
            raise SystemExit(f"error: {marks_file}: annotation {a.get('id')}: image_id {a['image_id']} is no image")
        x, y, w, h = a["bbox"]
        sites[a["image_id"]].append((x + w / 2, y + h / 2, a["category_id"] in MARK_IN_VIEW))
    loaded = []
    for img in coco["images"]:
        marks = sites[img["id"]]
        if len(marks) < 2:
            raise SystemExit(f"error: {marks_file}: {img['file_name']}: fewer than 2 marks")
        centres = np.array([m[:2] for m in marks], dtype=np.float32)
        boxed = np.array([m[2] for m in marks], bool)
        spacing = median_spacing_px(centres)
        scale_mm = img["scale_um_per_px"] / 1000 if img.get("scale_um_per_px") else WORKER_SPACING_MM / spacing
        every = img.get("every_cell_marked", True)
        im, t, mask, f = marked_training_image(read_grey(folder / img["file_name"]), centres, boxed, scale_mm,
                                               working_scale_mm, mask_spacing_px=0 if every else spacing,
                                               min_side_px=min_side_px)
        log(f"real marks: {img['file_name']}: {int(boxed.sum())} cells in view ({int((t[:, 0] == 1).sum())} cut by "
            f"the border), {int((~boxed).sum())} under bees, {1000 * scale_mm:.1f} um/px, resampled x{f:.3f} "
            f"to {im.shape[1]}x{im.shape[0]}{' (padded)' if min(im.shape) < min_side_px + 1 and min_side_px else ''}, "
            f"{'every cell marked' if every else 'marked region only'}")
        loaded.append((im, t, mask))
    return loaded


def augment(im, rng, randomise=False):
    """docs/method.md §4.1 photometric augmentations, drawn afresh for every use of an image;
    `randomise` widens them into domain randomisation for real images (exposure, contrast, gamma,
    blur, sensor noise, JPEG)."""
    im = im.astype(np.float32) / 255.0
    if rng.random() < 0.8:  # defocus
        sigma = rng.uniform(0.3, 2.2 if randomise else 1.6)
        im = cv2.GaussianBlur(im, (0, 0), sigma)
    g = 0.7 if randomise else 0.4
    gamma = math.exp(rng.uniform(-g, g))
    im = np.clip(im, 0, 1) ** gamma
    contrast = rng.uniform(0.45, 1.6) if randomise else rng.uniform(0.6, 1.4)
    brightness = rng.uniform(-0.25, 0.25) if randomise else rng.uniform(-0.15, 0.15)
    im = (im - im.mean()) * contrast + im.mean() + brightness
    if randomise:
        if rng.random() < 0.5:
            im = im + np.random.default_rng(rng.randrange(1 << 30)).normal(0, rng.uniform(0.005, 0.04), im.shape).astype(np.float32)
        if rng.random() < 0.3:
            ok, buf = cv2.imencode(".jpg", (np.clip(im, 0, 1) * 255).astype(np.uint8), [cv2.IMWRITE_JPEG_QUALITY, rng.randrange(40, 95)])
            im = cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE).astype(np.float32) / 255.0
    return np.clip(im, 0, 1)


def sample(images, targets, crop, rng, jitter=0.15, partial_tolerance_px=0.5, masks=None, randomise=False):
    """A random crop (crop x crop after scale jitter) with its boxes; cells the crop edge cuts
    become 'partially occluded', as the simulator labels cells the image border cuts. With
    `masks` (real images) the crop lies mostly in the marked region and what is outside it is
    painted over with the crop's median grey."""
    i = rng.randrange(len(images))
    im, t = images[i], targets[i]
    s = rng.uniform(1 - jitter, 1 + jitter)  # output px per source px
    src = min(int(round(crop / s)), im.shape[0], im.shape[1])
    s = crop / src
    for _ in range(50):
        x0 = rng.randrange(im.shape[1] - src + 1)
        y0 = rng.randrange(im.shape[0] - src + 1)
        if masks is None or masks[i][y0:y0 + src, x0:x0 + src].mean() > 0.85 * 255:
            break
    if masks is not None:
        region = im[y0:y0 + src, x0:x0 + src].copy()
        m = masks[i][y0:y0 + src, x0:x0 + src]
        region[m == 0] = int(np.median(region))
        im = np.zeros_like(im)
        im[y0:y0 + src, x0:x0 + src] = region
    patch = cv2.resize(im[y0:y0 + src, x0:x0 + src], (crop, crop),
                       interpolation=cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR)
    b = t.copy()
    b[:, [1, 3]] = (b[:, [1, 3]] - x0) * s
    b[:, [2, 4]] = (b[:, [2, 4]] - y0) * s
    cx, cy = (b[:, 1] + b[:, 3]) / 2, (b[:, 2] + b[:, 4]) / 2
    b = b[(cx >= 0) & (cy >= 0) & (cx < crop) & (cy < crop)]
    cut = ((b[:, 1] < -partial_tolerance_px) | (b[:, 2] < -partial_tolerance_px) |
           (b[:, 3] > crop + partial_tolerance_px) | (b[:, 4] > crop + partial_tolerance_px))
    b[cut, 0] = 1
    b[:, 1:] = np.clip(b[:, 1:], 0, crop)
    patch = augment(patch, rng, randomise)
    if rng.random() < 0.5:
        patch = patch[:, ::-1]
        b[:, [1, 3]] = crop - b[:, [3, 1]]
    if rng.random() < 0.5:
        patch = patch[::-1, :]
        b[:, [2, 4]] = crop - b[:, [4, 2]]
    return np.ascontiguousarray(patch), b


def make_batch(images, targets, crop, batch, rng, pools=(), randomise=False, jitter=0.15):
    """`batch` crops with their targets; each crop comes from the first of `pools` ((share,
    (images, targets, masks)): real images, always domain-randomised) whose cumulative share the
    draw falls below, else from the simulated images."""
    ims, rows = [], []
    for k in range(batch):
        pool = None
        if pools:
            u, acc = rng.random(), 0.0
            for share, p in pools:
                acc += share
                if u < acc:
                    pool = p
                    break
        if pool is not None:
            p, b = sample(pool[0], pool[1], crop, rng, jitter=jitter, masks=pool[2], randomise=True)
        else:
            p, b = sample(images, targets, crop, rng, jitter=jitter, randomise=randomise)
        ims.append(p)
        for r in b:  # [image, class, cx, cy, w, h] normalised, as ultralytics' loss takes them
            rows.append([k, r[0], (r[1] + r[3]) / 2 / crop, (r[2] + r[4]) / 2 / crop, (r[3] - r[1]) / crop,
                         (r[4] - r[2]) / crop])
    x = torch.from_numpy(np.stack(ims)).unsqueeze(1).expand(-1, 3, -1, -1).contiguous()
    return x, torch.tensor(rows, dtype=torch.float32).reshape(-1, 6)


# ------------------------------------------------------------------------------------- loss
def bbox_ciou(b1, b2, eps=1e-7):
    """CIoU of boxes given as (cx, cy, w, h), row by row."""
    b1_x1, b1_x2 = b1[:, 0] - b1[:, 2] / 2, b1[:, 0] + b1[:, 2] / 2
    b1_y1, b1_y2 = b1[:, 1] - b1[:, 3] / 2, b1[:, 1] + b1[:, 3] / 2
    b2_x1, b2_x2 = b2[:, 0] - b2[:, 2] / 2, b2[:, 0] + b2[:, 2] / 2
    b2_y1, b2_y2 = b2[:, 1] - b2[:, 3] / 2, b2[:, 1] + b2[:, 3] / 2
    w1, h1, w2, h2 = b1[:, 2], b1[:, 3] + eps, b2[:, 2], b2[:, 3] + eps
    inter = (torch.min(b1_x2, b2_x2) - torch.max(b1_x1, b2_x1)).clamp(0) * \
            (torch.min(b1_y2, b2_y2) - torch.max(b1_y1, b2_y1)).clamp(0)
    union = w1 * h1 + w2 * h2 - inter + eps
    iou = inter / union
    cw = torch.max(b1_x2, b2_x2) - torch.min(b1_x1, b2_x1)
    ch = torch.max(b1_y2, b2_y2) - torch.min(b1_y1, b2_y1)
    c2 = cw ** 2 + ch ** 2 + eps
    rho2 = ((b2[:, 0] - b1[:, 0]) ** 2 + (b2[:, 1] - b1[:, 1]) ** 2)
    v = (4 / math.pi ** 2) * torch.pow(torch.atan(w2 / h2) - torch.atan(w1 / h1), 2)
    with torch.no_grad():
        alpha = v / (v - iou + (1 + eps))
    return iou - (rho2 / c2 + v * alpha)


class YoloLoss:
    def __init__(self, detect, image_px, anchor_t=4.0, box=0.05, obj=1.0, cls=0.3):
        self.det = detect
        self.anchor_t = anchor_t
        nl = detect.nl
        self.box, self.cls = box * 3 / nl, cls * 3 / nl
        self.obj = obj * (image_px / 640) ** 2 * 3 / nl
        self.balance = [4.0, 1.0, 0.4]
        self.bce = nn.BCEWithLogitsLoss()

    def build_targets(self, p, targets):
        det = self.det
        na, nt = det.na, targets.shape[0]
        tcls, tbox, indices, anch = [], [], [], []
        gain = torch.ones(7)
        ai = torch.arange(na, dtype=torch.float32).view(na, 1).repeat(1, nt)
        targets = torch.cat((targets.repeat(na, 1, 1), ai[..., None]), 2)
        g = 0.5
        off = torch.tensor([[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]], dtype=torch.float32) * g
        for i in range(det.nl):
            anchors, shape = det.anchors[i], p[i].shape
            gain[2:6] = torch.tensor(shape, dtype=torch.float32)[[3, 2, 3, 2]]
            t = targets * gain
            if nt:
                r = t[..., 4:6] / anchors[:, None]
                t = t[torch.max(r, 1 / r).max(2)[0] < self.anchor_t]
                gxy = t[:, 2:4]
                gxi = gain[[2, 3]] - gxy
                j, k = ((gxy % 1 < g) & (gxy > 1)).T
                l, m = ((gxi % 1 < g) & (gxi > 1)).T
                j = torch.stack((torch.ones_like(j), j, k, l, m))
                t = t.repeat((5, 1, 1))[j]
                offsets = (torch.zeros_like(gxy)[None] + off[:, None])[j]
            else:
                t = targets[0]
                offsets = 0
            bc, gxy, gwh, a = t[:, 0:2], t[:, 2:4], t[:, 4:6], t[:, 6]
            a, (b, c) = a.long(), bc.long().T
            gij = (gxy - offsets).long()
            gi, gj = gij.T
            gi, gj = gi.clamp(0, shape[3] - 1), gj.clamp(0, shape[2] - 1)
            indices.append((b, a, gj, gi))
            tbox.append(torch.cat((gxy - torch.stack((gi, gj), 1), gwh), 1))
            anch.append(anchors[a])
            tcls.append(c)
        return tcls, tbox, indices, anch

    def __call__(self, p, targets):
        lcls, lbox, lobj = torch.zeros(1), torch.zeros(1), torch.zeros(1)
        tcls, tbox, indices, anchors = self.build_targets(p, targets)
        for i, pi in enumerate(p):
            b, a, gj, gi = indices[i]
            tobj = torch.zeros(pi.shape[:4])
            n = b.shape[0]
            if n:
                ps = pi[b, a, gj, gi]
                pxy = ps[:, 0:2].sigmoid() * 2 - 0.5
                pwh = (ps[:, 2:4].sigmoid() * 2) ** 2 * anchors[i]
                iou = bbox_ciou(torch.cat((pxy, pwh), 1), tbox[i])
                lbox += (1.0 - iou).mean()
                tobj[b, a, gj, gi] = iou.detach().clamp(0).to(tobj.dtype)
                t = torch.zeros_like(ps[:, 5:])
                t[range(n), tcls[i]] = 1.0
                lcls += self.bce(ps[:, 5:], t)
            lobj += self.bce(pi[..., 4], tobj) * self.balance[i]
        bs = p[0].shape[0]
        loss = lbox * self.box + lobj * self.obj + lcls * self.cls
        return loss * bs, torch.cat((lbox, lobj, lcls)).detach()


# ------------------------------------------------------------------------------------- validation
def detect_for_validation(model, im, score_threshold=0.1, nms_iou=0.3):
    """{class: boxes, (class, "scores"): scores} of one resampled image, decoded as the C++
    stage does (letterboxed to a multiple of 32 with grey 114, score = objectness x class,
    class-agnostic NMS)."""
    h, w = im.shape
    ph, pw = (h + 31) // 32 * 32, (w + 31) // 32 * 32
    pad = np.full((ph, pw), 114, np.uint8)
    pad[:h, :w] = im
    x = torch.from_numpy(np.repeat(pad[None, None].astype(np.float32) / 255.0, 3, axis=1))
    with torch.no_grad():
        y = model.detect.decode(model(x))[0].numpy()
    cls = y[:, 5:].argmax(1)
    score = y[:, 4] * y[np.arange(len(y)), 5 + cls]
    keep = score >= score_threshold
    y, cls, score = y[keep], cls[keep], score[keep]
    boxes = np.stack([y[:, 0] - y[:, 2] / 2, y[:, 1] - y[:, 3] / 2, y[:, 0] + y[:, 2] / 2, y[:, 1] + y[:, 3] / 2], 1)
    idx = cv2.dnn.NMSBoxes([[float(b[0]), float(b[1]), float(b[2] - b[0]), float(b[3] - b[1])] for b in boxes],
                           [float(s) for s in score], score_threshold, nms_iou)
    idx = np.array(idx, dtype=np.int64).reshape(-1)
    out = {}
    for c in (0, 1):
        sel = idx[cls[idx] == c]
        out[c], out[(c, "scores")] = boxes[sel], score[sel]
    return out


def validate(model, images, targets):
    """AP50 (%) per class on the validation images: {0: fully visible, 1: partially occluded}."""
    model.eval()
    dets = [detect_for_validation(model, im) for im in images]
    truths = [{c: t[t[:, 0] == c, 1:] for c in (0, 1)} for t in targets]
    return ap50_per_class(dets, truths, (0, 1))


# ------------------------------------------------------------------------------------- export
def export_onnx(model, path, height_px, width_px):
    model = model.eval()
    model.detect.export_grid(height_px, width_px)
    dummy = torch.zeros(1, 3, height_px, width_px)
    torch.onnx.export(model, dummy, str(path), opset_version=12, input_names=["images"], output_names=["output0"],
                      do_constant_folding=True)
    model.eval()  # export restores the module's mode; keep eval
    model.detect.export = False
    inline_identities(path)


def write_sidecar(onnx_path, height_px, width_px):
    """The model's sidecar (combmap/model_sidecar.hpp): detect_yolo.onnx checks its parameters against it."""
    onnx_path.with_suffix(".yaml").write_text(
        f"# Written by training/yolo/train.py: the input {onnx_path.name} was exported at and its classes.\n"
        "format: combmap_yolo_v1\n"
        f"input_width_px: {width_px}\n"
        f"input_height_px: {height_px}\n"
        "classes: [fully_visible, partially_occluded]\n")


def inline_identities(path):
    """torch de-duplicates equal initialisers into Identity nodes, which OpenCV 4.6 cannot read:
    give each Identity's output a copy of its initialiser instead."""
    import onnx
    m = onnx.load(str(path))
    inits = {t.name: t for t in m.graph.initializer}
    keep = []
    for node in m.graph.node:
        if node.op_type == "Identity" and node.input[0] in inits:
            t = onnx.TensorProto()
            t.CopyFrom(inits[node.input[0]])
            t.name = node.output[0]
            m.graph.initializer.append(t)
        else:
            keep.append(node)
    del m.graph.node[:]
    m.graph.node.extend(keep)
    onnx.save(m, str(path))


def check_opencv(model, onnx_path, height_px, width_px, images, log):
    """Runs OpenCV DNN and torch on real tiles; returns the largest difference of the outputs."""
    net = cv2.dnn.readNetFromONNX(str(onnx_path))
    worst = 0.0
    model.eval()
    for im in images[:3]:
        pad = np.full((height_px, width_px), 114, np.uint8)
        h, w = min(im.shape[0], height_px), min(im.shape[1], width_px)
        pad[:h, :w] = im[:h, :w]
        x = np.repeat(pad[None, None].astype(np.float32) / 255.0, 3, axis=1)
        net.setInput(x)
        ocv = net.forward()
        with torch.no_grad():
            ref = model.detect.decode(model(torch.from_numpy(x))).numpy()
        if ocv.shape != ref.shape:
            raise SystemExit(f"error: OpenCV output {ocv.shape} != torch {ref.shape}")
        worst = max(worst, float(np.abs(ocv - ref).max()))
    log(f"OpenCV DNN vs torch on {min(3, len(images))} tiles: max |diff| {worst:.2e} (boxes px, scores)")
    return worst


# ------------------------------------------------------------------------------------- main
def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", action="append", required=True,
                    help="the detection/ folder of a dataset export, repeatable (e.g. two simulator looks): the "
                         "train splits are pooled, the val split is the first folder's (the others' val and test "
                         "are never read)")
    ap.add_argument("--out", required=True, help="where the ONNX, the weights and the log go")
    ap.add_argument("--name", default="cell_yolo")
    ap.add_argument("--image-scale", type=float, default=0.4, help="resample the dataset images by this factor")
    ap.add_argument("--crop-px", type=int, default=256)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--iterations", type=int, default=1500)
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--width", type=float, default=0.125)
    ap.add_argument("--depth", type=float, default=0.33)
    ap.add_argument("--export-size", default="448x768", help="ONNX input HxW (multiples of 32)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--init", default="", help="start from these weights (a .pt train.py wrote) instead of from scratch")
    ap.add_argument("--export-from", default="",
                    help="skip training: export these weights (a .pt train.py wrote) at --export-size and check them")
    ap.add_argument("--max-minutes", type=float, default=0,
                    help="wall-time budget (0 = none): the schedule anneals by it and training stops when it is spent")
    ap.add_argument("--val-every", type=int, default=500,
                    help="score the EMA weights on the val split every N iterations and at the end; the best "
                         "(mean AP50 of both classes) is exported (0 = export the last weights, no validation)")
    ap.add_argument("--val-images", type=int, default=0, help="use only the first n val images (0 = all)")
    ap.add_argument("--real", action="append", default=[],
                    help="a real image with every cell marked (biorobotics: IMAGE.png beside IMAGE.json), repeatable; "
                         "never one you report figures on")
    ap.add_argument("--working-scale-mm", type=float, default=0.1675,
                    help="mm per px the model works at (the stage's working_scale_mm_per_px): real images are resampled to it")
    ap.add_argument("--real-share", type=float, default=0.25, help="share of the crops drawn from the --real images")
    ap.add_argument("--real-marks", action="append", default=[],
                    help="a COCO-like marks file (marked_cells.json, docs/coco.md 'Marked real images', what "
                         "`combmap eval real` reads), repeatable: open_cell / capped_cell marks become boxes, "
                         "cell_under_bee sites none; never one you report figures on")
    ap.add_argument("--real-images", action="append", default=[],
                    help="the folder of the --real-marks images: once for all, or once per --real-marks in order "
                         "(default: the marks file's folder)")
    ap.add_argument("--real-marks-share", type=float, default=0.2,
                    help="share of the crops drawn from the --real-marks images (besides --real-share)")
    ap.add_argument("--save-checkpoints", action="store_true",
                    help="at every validation also write the EMA weights as checkpoints/<name>_<iteration>.pt/.onnx "
                         "(for a selection outside train.py, e.g. on a real validation image)")
    ap.add_argument("--randomise", action="store_true",
                    help="domain randomisation on the simulated crops too (wider exposure, contrast, gamma, blur; noise, JPEG)")
    ap.add_argument("--scale-jitter", type=float, default=0.15, help="relative scale jitter of the crops")
    args = ap.parse_args()

    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log_file = open(out / f"{args.name}_train.log", "a")

    def log(msg):
        line = f"[{time.strftime('%H:%M:%S')}] {msg}"
        print(line, flush=True)
        log_file.write(line + "\n")
        log_file.flush()

    log(f"args: {vars(args)}")
    images, targets = [], []
    for data in args.data:
        more_images, more_targets = load_split(data, "train", args.image_scale)
        log(f"train: {data}: {len(more_images)} images {more_images[0].shape[1]}x{more_images[0].shape[0]}, "
            f"{sum(len(t) for t in more_targets)} boxes" if more_images else f"train: {data}: no images")
        images += more_images
        targets += more_targets
    if not images:
        raise SystemExit(f"error: {', '.join(args.data)}: no train split has images")
    if len(args.data) > 1:
        log(f"train: {len(images)} images, {sum(len(t) for t in targets)} boxes from {len(args.data)} folders")
    val_images, val_targets = [], []
    if args.val_every > 0:
        # One val set whatever --data adds, so the val AP50 of runs with and without more folders compare.
        val_images, val_targets = load_split(args.data[0], "val", args.image_scale)
        if args.val_images:
            val_images, val_targets = val_images[:args.val_images], val_targets[:args.val_images]
        if not val_images:
            raise SystemExit(f"error: {args.data[0]}: the val split has no images (export with a val share, or --val-every 0)")
        log(f"val: {len(val_images)} images, {sum(len(t) for t in val_targets)} boxes (selection only; test is not read)")
    pools = []  # (share, (images, targets, masks)) of the real images
    if args.real:
        pools.append((args.real_share, [load_real(r, args.working_scale_mm, log) for r in args.real]))
    if args.real_marks:
        if len(args.real_images) not in (0, 1, len(args.real_marks)):
            raise SystemExit(f"error: --real-images given {len(args.real_images)} times for {len(args.real_marks)} "
                             "--real-marks: give it once, or once per --real-marks")
        dirs = args.real_images if len(args.real_images) == len(args.real_marks) else \
            args.real_images * len(args.real_marks) if args.real_images else [""] * len(args.real_marks)
        min_side_px = math.ceil(args.crop_px / (1 - args.scale_jitter)) + 1  # the largest source window of a crop
        pools.append((args.real_marks_share, [x for m, d in zip(args.real_marks, dirs)
                                              for x in load_real_marks(m, d, args.working_scale_mm, min_side_px, log)]))
    if sum(share for share, _ in pools) > 1:
        raise SystemExit("error: --real-share + --real-marks-share exceed 1")
    pools = [(share, tuple(list(x) for x in zip(*loaded))) for share, loaded in pools]

    if args.export_from:
        ck = torch.load(args.export_from, map_location="cpu")
        final = CellYolo(nc=ck["nc"], width=ck["width"], depth=ck["depth"])
        final.load_state_dict(ck["state_dict"])
        export_and_check(final, args, out, images, log)
        return

    model = CellYolo(nc=2, width=args.width, depth=args.depth)
    prior = 0  # iterations the initial weights had
    if args.init:
        ck = torch.load(args.init, map_location="cpu")
        model = CellYolo(nc=ck["nc"], width=ck["width"], depth=ck["depth"])
        model.load_state_dict(ck["state_dict"])
        prior = ck["iterations"]
        log(f"initialised from {args.init} ({prior} iterations)")
    log(f"parameters: {sum(p.numel() for p in model.parameters()) / 1e6:.2f} M")
    decay, no_decay = [], []
    for name, p in model.named_parameters():
        (no_decay if p.ndim <= 1 else decay).append(p)
    opt = torch.optim.AdamW([{"params": decay, "weight_decay": 5e-4}, {"params": no_decay, "weight_decay": 0}],
                            lr=args.lr, betas=(0.937, 0.999))
    # The learning rate follows progress = the larger of the iteration share and the wall-time
    # share (--max-minutes), so a run cut short by the time limit still anneals fully.
    warmup = 0.05
    base_lrs = [g["lr"] for g in opt.param_groups]

    def set_lr(progress):
        f = progress / warmup if progress < warmup else \
            0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * (progress - warmup) / (1 - warmup)))
        for g, lr in zip(opt.param_groups, base_lrs):
            g["lr"] = lr * f
        return lr * f

    ema = torch.optim.swa_utils.AveragedModel(
        model, avg_fn=lambda avg, cur, n: avg + (cur - avg) * (1 - 0.999 * (1 - math.exp(-n / 200))))
    loss_fn = YoloLoss(model.detect, args.crop_px)
    rng = random.Random(args.seed)
    start = time.time()
    done = 0
    running = None
    history, best = [], None  # validation: every check, and (mean AP50, iteration, weights) of the best

    def live_ema():
        m = ema.module
        # EMA keeps BatchNorm buffers of its own copy only at creation: take the live ones
        for b_ema, b in zip(m.buffers(), model.buffers()):
            b_ema.copy_(b)
        return m

    def check_val(iteration, candidate=True):
        nonlocal best
        ap = validate(live_ema() if candidate else model, val_images, val_targets)
        mean = (ap.get(0, 0) + ap.get(1, 0)) / 2
        history.append({"iteration": prior + iteration, "ap50_fully_visible": ap.get(0, 0),
                        "ap50_partially_occluded": ap.get(1, 0), "mean": mean, **({} if candidate else {"start": True})})
        better = candidate and (best is None or mean > best[0])
        log(f"val at {prior + iteration}: AP50 fully {ap.get(0, 0):.1f} partially {ap.get(1, 0):.1f} (mean {mean:.1f})"
            + ("  best so far" if better else "" if candidate else "  (the initial weights)"))
        if better:
            best = (mean, iteration, {k: v.detach().clone() for k, v in live_ema().state_dict().items()})
        if args.save_checkpoints and candidate:
            save_checkpoint(copy.deepcopy(live_ema()), prior + iteration)

    def save_checkpoint(weights, iteration):
        folder = out / "checkpoints"
        folder.mkdir(exist_ok=True)
        stem = folder / f"{args.name}_{iteration}"
        save_weights(weights, args, stem.with_suffix(".pt"), iteration)
        h, w = (int(v) for v in args.export_size.lower().split("x"))
        export_onnx(weights, stem.with_suffix(".onnx"), h, w)
        write_sidecar(stem.with_suffix(".onnx"), h, w)
        log(f"checkpoint {stem}.pt/.onnx")

    if args.init and args.val_every > 0:
        check_val(0, candidate=False)  # the start, for comparison; not a candidate

    for it in range(args.iterations):
        elapsed = time.time() - start
        progress = it / args.iterations
        if args.max_minutes:
            progress = max(progress, elapsed / (args.max_minutes * 60))
        if progress >= 1:
            log(f"stopped at iteration {done}: --max-minutes {args.max_minutes} reached")
            break
        lr = set_lr(progress)
        model.train()
        x, t = make_batch(images, targets, args.crop_px, args.batch, rng, pools, args.randomise,
                          args.scale_jitter)
        loss, parts = loss_fn(model(x), t)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
        opt.step()
        ema.update_parameters(model)
        done = it + 1
        running = parts if running is None else 0.95 * running + 0.05 * parts
        if it % 20 == 0 or done == args.iterations:
            log(f"it {done}/{args.iterations} loss box {running[0]:.4f} obj {running[1]:.4f} cls {running[2]:.4f} "
                f"targets {len(t)} lr {lr:.2e} {(time.time() - start) / done:.2f} s/it")
        if args.val_every > 0 and done % args.val_every == 0:
            check_val(done)
    log(f"trained {done} iterations in {(time.time() - start) / 60:.1f} min")

    final = live_ema()
    selected = prior + done
    if args.val_every > 0:
        if not history or history[-1]["iteration"] != prior + done:
            check_val(done)
        final.load_state_dict(best[2])
        selected = prior + best[1]
        log(f"selected on val: the weights of iteration {selected} (mean AP50 {best[0]:.1f})")
        (out / f"{args.name}_val.json").write_text(json.dumps({"selected_iteration": selected, "history": history}, indent=1))
    save_weights(final, args, out / f"{args.name}.pt", selected)
    export_and_check(final, args, out, images, log)


def save_weights(model, args, path, iterations):
    torch.save({"state_dict": model.state_dict(), "width": args.width, "depth": args.depth, "nc": 2,
                "iterations": iterations, "seed": args.seed, "image_scale": args.image_scale, "real": args.real,
                "real_marks": args.real_marks}, path)


def export_and_check(final, args, out, images, log):
    h, w = (int(v) for v in args.export_size.lower().split("x"))
    onnx_path = out / f"{args.name}.onnx"
    export_onnx(final, onnx_path, h, w)
    write_sidecar(onnx_path, h, w)
    log(f"exported {onnx_path} ({onnx_path.stat().st_size / 1e6:.1f} MB), input 1x3x{h}x{w}")
    worst = check_opencv(final, onnx_path, h, w, images, log)
    if worst > 0.05:
        raise SystemExit(f"error: OpenCV DNN differs from torch by {worst}")


if __name__ == "__main__":
    main()
