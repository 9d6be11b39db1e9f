#!/usr/bin/python3
"""COCO bounding-box evaluation re-done in numpy, independently of combmap's C++, as the reference
for eval/tests/coco_eval_test.cpp: the rules of pycocotools' COCOeval (evaluate + accumulate +
summarize, iouType "bbox") written out from its documented behaviour.

usage: coco_reference.py GT.json RESULTS.json MAXDET1,MAXDET2,MAXDET3 OUT.json
"""
import json
import sys

import numpy as np

IOU_THRESHOLDS = np.linspace(0.5, 0.95, 10)
RECALL_THRESHOLDS = np.linspace(0.0, 1.0, 101)
AREA_RANGES = [(0.0, 1e10), (0.0, 32.0 ** 2), (32.0 ** 2, 96.0 ** 2), (96.0 ** 2, 1e10)]


def box_iou(dets, gts, crowd):
    """IoU matrix [detection, ground truth] of xywh boxes; a crowd box's union is the detection."""
    d = np.asarray(dets, dtype=float).reshape(-1, 4)
    g = np.asarray(gts, dtype=float).reshape(-1, 4)
    w = np.minimum(d[:, None, 0] + d[:, None, 2], g[None, :, 0] + g[None, :, 2]) - np.maximum(d[:, None, 0], g[None, :, 0])
    h = np.minimum(d[:, None, 1] + d[:, None, 3], g[None, :, 1] + g[None, :, 3]) - np.maximum(d[:, None, 1], g[None, :, 1])
    inter = np.where((w > 0) & (h > 0), w * h, 0.0)
    d_area = (d[:, 2] * d[:, 3])[:, None]
    union = np.where(np.asarray(crowd, dtype=bool)[None, :], d_area, d_area + (g[:, 2] * g[:, 3])[None, :] - inter)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(inter > 0, inter / union, 0.0)


def match_image(gts, dets, area_range, max_det):
    """Per image and category: (scores, matched [T, D], ignored [T, D], counted ground truth)."""
    lo, hi = area_range
    g_ignored = np.array([bool(g.get("iscrowd", 0)) or not (lo <= g["area"] <= hi) for g in gts], dtype=bool)
    g_order = np.argsort(g_ignored, kind="stable")
    gts = [gts[i] for i in g_order]
    g_ignored = g_ignored[g_order]
    g_crowd = np.array([bool(g.get("iscrowd", 0)) for g in gts], dtype=bool)
    d_order = np.argsort([-d["score"] for d in dets], kind="stable")[:max_det]
    dets = [dets[i] for i in d_order]
    T, D, G = len(IOU_THRESHOLDS), len(dets), len(gts)
    matched = np.zeros((T, D), dtype=bool)
    ignored = np.zeros((T, D), dtype=bool)
    if D and G:
        ious = box_iou([d["bbox"] for d in dets], [g["bbox"] for g in gts], g_crowd)
        for t, threshold in enumerate(IOU_THRESHOLDS):
            used = np.zeros(G, dtype=bool)
            for d in range(D):
                # Candidates: free (or crowd) boxes reaching the threshold; a counted box wins over an
                # ignored one, then the highest IoU, the last such box on a tie.
                ok = (~used | g_crowd) & (ious[d] >= min(threshold, 1 - 1e-10))
                if not ok.any():
                    continue
                counted = ok & ~g_ignored
                pool = counted if counted.any() else ok
                best = ious[d][pool].max()
                g = np.flatnonzero(pool & (ious[d] == best))[-1]
                matched[t, d] = True
                ignored[t, d] = g_ignored[g]
                used[g] = True
    d_area = np.array([d["bbox"][2] * d["bbox"][3] for d in dets], dtype=float)
    outside = (d_area < lo) | (d_area > hi)
    ignored |= ~matched & outside[None, :]
    return np.array([d["score"] for d in dets], dtype=float), matched, ignored, int((~g_ignored).sum())


def main():
    gt_file, res_file, max_dets, out_file = sys.argv[1:5]
    max_dets = [int(x) for x in max_dets.split(",")]
    gt = json.load(open(gt_file))
    results = json.load(open(res_file))
    image_ids = sorted(i["id"] for i in gt["images"])
    cat_ids = sorted(c["id"] for c in gt["categories"])
    gts, dts = {}, {}
    for a in gt["annotations"]:
        a = dict(a)
        a.setdefault("area", a["bbox"][2] * a["bbox"][3])
        gts.setdefault((a["image_id"], a["category_id"]), []).append(a)
    for r in results:
        dts.setdefault((r["image_id"], r["category_id"]), []).append(r)
    T, R, K, A, M = len(IOU_THRESHOLDS), len(RECALL_THRESHOLDS), len(cat_ids), len(AREA_RANGES), len(max_dets)
    precision = -np.ones((T, R, K, A, M))
    recall = -np.ones((T, K, A, M))
    for k, cat in enumerate(cat_ids):
        for a, area_range in enumerate(AREA_RANGES):
            per_image = []
            for img in image_ids:
                g, d = gts.get((img, cat), []), dts.get((img, cat), [])
                if g or d:
                    per_image.append(match_image(g, d, area_range, max_dets[-1]))
            if not per_image:
                continue
            counted = sum(e[3] for e in per_image)
            if counted == 0:
                continue
            for m, cap in enumerate(max_dets):
                scores = np.concatenate([e[0][:cap] for e in per_image])
                order = np.argsort(-scores, kind="stable")
                matched = np.concatenate([e[1][:, :cap] for e in per_image], axis=1)[:, order]
                ignored = np.concatenate([e[2][:, :cap] for e in per_image], axis=1)[:, order]
                tp = np.cumsum(matched & ~ignored, axis=1).astype(float)
                fp = np.cumsum(~matched & ~ignored, axis=1).astype(float)
                for t in range(T):
                    rc = tp[t] / counted
                    pr = tp[t] / (fp[t] + tp[t] + np.spacing(1))
                    recall[t, k, a, m] = rc[-1] if len(rc) else 0.0
                    envelope = np.maximum.accumulate(pr[::-1])[::-1] if len(pr) else pr
                    at = np.searchsorted(rc, RECALL_THRESHOLDS, side="left")
                    q = np.zeros(R)
                    reached = at < len(rc)
                    q[reached] = envelope[at[reached]]
                    precision[t, :, k, a, m] = q

    def mean_present(x):
        x = x[x > -1]
        return float(np.mean(x)) if x.size else -1.0

    last = M - 1
    t50, t75 = int(np.flatnonzero(IOU_THRESHOLDS == 0.5)[0]), int(np.flatnonzero(IOU_THRESHOLDS == 0.75)[0])
    stats = {
        "AP": mean_present(precision[:, :, :, 0, last]),
        "AP50": mean_present(precision[t50, :, :, 0, last]),
        "AP75": mean_present(precision[t75, :, :, 0, last]),
        "AP_small": mean_present(precision[:, :, :, 1, last]),
        "AP_medium": mean_present(precision[:, :, :, 2, last]),
        "AP_large": mean_present(precision[:, :, :, 3, last]),
    }
    for m, cap in enumerate(max_dets):
        stats["AR@%d" % cap] = mean_present(recall[:, :, 0, m])
    stats.update({"AR_small": mean_present(recall[:, :, 1, last]), "AR_medium": mean_present(recall[:, :, 2, last]),
                  "AR_large": mean_present(recall[:, :, 3, last])})
    categories = [{"id": c, "AP": mean_present(precision[:, :, k, 0, last]), "AR": mean_present(recall[:, k, 0, last])}
                  for k, c in enumerate(cat_ids)]
    json.dump({"stats": stats, "categories": categories, "precision": precision.ravel().tolist(),
               "recall": recall.ravel().tolist()}, open(out_file, "w"))


if __name__ == "__main__":
    main()
