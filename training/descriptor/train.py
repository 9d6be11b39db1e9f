#!/usr/bin/python3
"""Trains the cell descriptor net (model.py, docs/method.md §4.3) from scratch on the simulator's triplets
(`combmap dataset export --kind triplets`, docs/datasets.md), exports it to ONNX (opset 12, fp32,
no in-graph normalisation) with a sidecar YAML, and checks OpenCV DNN against torch.
See README.md beside this file for the commands.

Each sample is a triplet of crops of `triplet_crop_mm` (cell + neighbourhood): anchor, positive
(the same cell in another scan) and negative (another cell; half of them a lattice neighbour).
Augmentations, fresh every time a triplet is drawn:
- the same random h/v flip for the three crops (the camera never flips between scans, so the
  descriptor should not be flip-invariant; flipping the triplet only multiplies the data);
- per crop: brightness, contrast, gamma, defocus (docs/method.md §4.1's list), a shift of up to
  --jitter-mm (detections are not exactly centred), and with probability --mask-prob a zero disc
  of radius --mask-mm over the cell centre, so that the net learns the neighbourhood (the
  content of a cell changes between scans, its surroundings much less).
Loss: triplet margin loss on the cosine distance of L2-normalised embeddings.

Only the train and val splits are read: validation triplet accuracy is followed every
--eval-every iterations and the last weights are exported (no choice is made on any split);
the test split is scored once, afterwards, by evaluate.py.
"""

import argparse
import csv
import json
import math
import random
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, str(Path(__file__).resolve().parent))
from model import CellDescriptorNet, parameter_count  # noqa: E402

MEAN, STD = 0.5, 0.25  # input normalisation: (pixel / 255 - MEAN) / STD, recorded in the sidecar


def load_split(root, split, input_px, limit=0):
    """Crops (uint8, input_px^2, INTER_AREA as the C++ stage) and triplets as index rows."""
    csv_path = Path(root) / split / "triplets.csv"
    if not csv_path.exists():
        raise SystemExit(f"error: {csv_path}: no such file (export with: combmap dataset export --kind triplets)")
    rows = list(csv.DictReader(csv_path.open()))
    if limit:
        rows = rows[:limit]
    index, crops, triplets = {}, [], []
    for r in rows:
        ids = []
        for key in ("anchor", "positive", "negative"):
            f = r[key]
            if f not in index:
                im = cv2.imread(str(Path(root) / f), cv2.IMREAD_GRAYSCALE)  # paths are relative to the dataset folder
                if im is None:
                    raise SystemExit(f"error: {Path(root) / f}: cannot read the crop")
                index[f] = len(crops)
                crops.append(cv2.resize(im, (input_px, input_px), interpolation=cv2.INTER_AREA))
            ids.append(index[f])
        triplets.append((*ids, int(r["hard_negative"])))
    return np.stack(crops) if crops else np.zeros((0, input_px, input_px), np.uint8), triplets


def augment(im, rng, px_per_mm, args):
    im = im.astype(np.float32) / 255.0
    n = im.shape[0]
    if args.jitter_mm > 0:
        dx, dy = (rng.uniform(-args.jitter_mm, args.jitter_mm) * px_per_mm for _ in range(2))
        im = cv2.warpAffine(im, np.float32([[1, 0, dx], [0, 1, dy]]), (n, n), borderMode=cv2.BORDER_CONSTANT)
    if rng.random() < 0.5:  # defocus
        im = cv2.GaussianBlur(im, (0, 0), rng.uniform(0.3, 1.2))
    im = np.clip(im, 0, 1) ** math.exp(rng.uniform(-0.3, 0.3))
    m = im.mean()
    im = (im - m) * rng.uniform(0.7, 1.3) + m + rng.uniform(-0.1, 0.1)
    im = np.clip(im, 0, 1)
    if rng.random() < args.mask_prob:
        r = args.mask_mm * px_per_mm
        yy, xx = np.mgrid[:n, :n]
        im[(xx - (n - 1) / 2) ** 2 + (yy - (n - 1) / 2) ** 2 <= r * r] = 0
    return im


def batch(crops, triplets, idx, rng, px_per_mm, args, train):
    out = np.empty((3, len(idx), 1, crops.shape[1], crops.shape[2]), np.float32)
    for k, t in enumerate(idx):
        flip = (rng.random() < 0.5, rng.random() < 0.5) if train else (False, False)
        for j in range(3):
            im = crops[triplets[t][j]]
            if flip[0]:
                im = im[:, ::-1]
            if flip[1]:
                im = im[::-1, :]
            im = augment(im, rng, px_per_mm, args) if train else im.astype(np.float32) / 255.0
            out[j, k, 0] = (im - MEAN) / STD
    return [torch.from_numpy(x) for x in out]


def embed(model, x):
    return F.normalize(model(x), dim=1)


def evaluate(model, crops, triplets, px_per_mm, args):
    """Share of triplets with d(A,P) < d(A,N) (all, and hard negatives), mean distances."""
    model.eval()
    dp, dn, hard = [], [], []
    rng = random.Random(0)
    with torch.no_grad():
        for s in range(0, len(triplets), 256):
            idx = list(range(s, min(s + 256, len(triplets))))
            a, p, n = (embed(model, x) for x in batch(crops, triplets, idx, rng, px_per_mm, args, False))
            dp += (1 - (a * p).sum(1)).tolist()
            dn += (1 - (a * n).sum(1)).tolist()
            hard += [triplets[i][3] for i in idx]
    model.train()
    dp, dn, hard = np.array(dp), np.array(dn), np.array(hard, bool)
    ok = dp < dn
    return {
        "triplets": int(len(ok)),
        "accuracy": float(ok.mean()) if len(ok) else 0.0,
        "hard_accuracy": float(ok[hard].mean()) if hard.any() else 0.0,
        "mean_d_ap": float(dp.mean()) if len(dp) else 0.0,
        "mean_d_an": float(dn.mean()) if len(dn) else 0.0,
        "share_d_ap_under_0.5": float((dp < 0.5).mean()) if len(dp) else 0.0,
        "share_d_an_over_0.5": float((dn > 0.5).mean()) if len(dn) else 0.0,
    }


def export(model, path, args, val_crops):
    """ONNX opset 12 fp32 + sidecar; OpenCV DNN must reproduce torch on real crops."""
    model.eval()
    x = torch.from_numpy(((val_crops[:8].astype(np.float32) / 255.0 - MEAN) / STD)[:, None])
    torch.onnx.export(model, x, str(path), opset_version=12, input_names=["crops"], output_names=["embedding"],
                      dynamic_axes={"crops": {0: "batch"}, "embedding": {0: "batch"}})
    model.eval()  # export restores the previous mode; keep eval for the check below
    with torch.no_grad():
        ref = model(x).numpy()
    net = cv2.dnn.readNetFromONNX(str(path))
    net.setInput(x.numpy())
    got = net.forward()
    diff = float(np.abs(got - ref).max())
    if diff > 1e-3:
        raise SystemExit(f"error: OpenCV DNN differs from torch by {diff} on {path}")
    sidecar = Path(path).with_suffix(".yaml")
    sidecar.write_text(
        "# Input contract of " + Path(path).name + " (training/descriptor/train.py); read by describe_cells.xresnet\n"
        "format: combmap_cell_descriptor_v1\n"
        f"input_size_px: {args.input_px}     # square grey crop, resized with INTER_AREA\n"
        f"crop_mm: {args.crop_mm}         # crop side on the comb, centred on the cell\n"
        f"mean: {MEAN}              # input = (pixel / 255 - mean) / std\n"
        f"std: {STD}\n"
        "embedding: 64           # output, NOT normalised: L2-normalise in the caller\n")
    return diff


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="the triplets/ folder of a dataset export")
    ap.add_argument("--out", default="", help="ONNX file to write (sidecar .yaml and .json metrics beside it)")
    ap.add_argument("--iterations", type=int, default=1500)
    ap.add_argument("--batch", type=int, default=64, help="triplets per iteration")
    ap.add_argument("--lr", type=float, default=3e-3)
    ap.add_argument("--margin", type=float, default=0.4, help="triplet margin on the cosine distance")
    ap.add_argument("--input-px", type=int, default=64)
    ap.add_argument("--crop-mm", type=float, default=15.9, help="triplet_crop_mm of the export")
    ap.add_argument("--jitter-mm", type=float, default=0.4)
    ap.add_argument("--mask-prob", type=float, default=0.5)
    ap.add_argument("--mask-mm", type=float, default=2.4, help="radius of the zero disc over the cell centre")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--eval-every", type=int, default=250)
    ap.add_argument("--max-minutes", type=float, default=0,
                    help="stop early after this much training wall time (0 = never); the card says if it did")
    ap.add_argument("--limit", type=int, default=0, help="use only the first n triplets per split (smoke test)")
    args = ap.parse_args()

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = random.Random(args.seed)
    np.random.seed(args.seed)
    px_per_mm = args.input_px / args.crop_mm

    t0 = time.time()
    train_crops, train_t = load_split(args.data, "train", args.input_px, args.limit)
    val_crops, val_t = load_split(args.data, "val", args.input_px, args.limit)
    if not train_t:
        raise SystemExit(f"error: {args.data}/train/triplets.csv has no triplets")
    print(f"data: {len(train_t)} train / {len(val_t)} val triplets, {len(train_crops)} / {len(val_crops)} crops, "
          f"{time.time() - t0:.0f} s", flush=True)

    model = CellDescriptorNet()
    print(f"parameters: {parameter_count(model)}", flush=True)
    opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=args.lr, total_steps=max(args.iterations, 1),
                                                pct_start=0.1)
    loss_fn = torch.nn.TripletMarginWithDistanceLoss(distance_function=lambda a, b: 1 - (a * b).sum(1),
                                                     margin=args.margin)
    log = []
    t_start = time.time()
    stopped_early = False
    for it in range(1, args.iterations + 1):
        if args.max_minutes and time.time() - t_start > 60 * args.max_minutes:
            stopped_early = True
            m = evaluate(model, val_crops, val_t, px_per_mm, args)
            m["iteration"] = it - 1
            log.append(m)
            print(f"stopped early at iteration {it - 1} (--max-minutes {args.max_minutes})", flush=True)
            break
        idx = [rng.randrange(len(train_t)) for _ in range(args.batch)]
        a, p, n = batch(train_crops, train_t, idx, rng, px_per_mm, args, True)
        e = embed(model, torch.cat([a, p, n]))
        ea, ep, en = e.split(len(idx))
        loss = loss_fn(ea, ep, en)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        if it % 25 == 0 or it == 1:
            el = time.time() - t_start
            print(f"it {it}/{args.iterations} loss {loss.item():.4f} {el / it:.2f} s/it elapsed {el / 60:.1f} min",
                  flush=True)
        if val_t and (it % args.eval_every == 0 or it == args.iterations):
            m = evaluate(model, val_crops, val_t, px_per_mm, args)
            m["iteration"] = it
            log.append(m)
            print("val " + json.dumps(m), flush=True)

    summary = {"args": vars(args), "parameters": parameter_count(model),
               "train_triplets": len(train_t), "val_triplets": len(val_t),
               "wall_s": time.time() - t0, "train_wall_s": time.time() - t_start, "stopped_early": stopped_early, "val": log[-1] if log else {}, "history": log}
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        summary["opencv_max_abs_diff"] = export(model, out, args, val_crops if len(val_crops) else train_crops)
        out.with_suffix(".json").write_text(json.dumps(summary, indent=1))
    print("done " + json.dumps({k: v for k, v in summary.items() if k != "history"}), flush=True)


if __name__ == "__main__":
    main()
