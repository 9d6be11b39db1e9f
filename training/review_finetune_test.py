#!/usr/bin/python3
"""ctest training.review_finetune: the corrections of a review go back into training. From the run
review.dataset corrected (review.run's patch; a relabel of one detection, a relabel of a cell's
whole scan, a not-a-cell, an added cell), `combmap dataset from-review` makes a set (every sample in
train: a handful of crops and three windows); the classifier is fine-tuned from the shipped
cell_classifier_w16.onnx (--init) and YOLO from models/cell_yolo.pt (--init), a few iterations on
one thread each. Checked: the classifier loaded from the ONNX file reproduces OpenCV DNN's softmax
before training (train.py stops otherwise) and a wrong width is refused naming the first layer;
each run writes a model that combmap loads and runs (`combmap eval classification --model`,
`combmap detect --detector yolo --set model=`), and fine-tuning changed the weights.
This is a few-iteration test of the path, not a measured improvement. Exit 77: no torch."""

import argparse
import glob
import json
import os
import re
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "review", "test"))
from checks import check, finish  # noqa: E402

CLASSIFIER = os.path.join(ROOT, "models", "cell_classifier_w16.onnx")
YOLO = os.path.join(ROOT, "models", "cell_yolo.pt")
THREADS = {**os.environ, "OMP_NUM_THREADS": "1"}


def run(cmd, what):
    r = subprocess.run(cmd, capture_output=True, text=True, env=THREADS)
    print(f"$ {' '.join(cmd)}\n{r.stdout[-3000:]}{r.stderr[-3000:]}", flush=True)
    check(r.returncode == 0, f"{what} exits 0 ({r.returncode})")
    return r


def onnx_weights(path):
    import onnx
    from onnx import numpy_helper
    return [numpy_helper.to_array(t) for t in onnx.load(path).graph.initializer]


def finetune_classifier(cli, data, work):
    # A net of another width is refused before any training, naming the first layer that differs.
    wrong = subprocess.run(["/usr/bin/python3", os.path.join(HERE, "classifier", "train.py"), "--data", data, "--out",
                            os.path.join(work, "wrong"), "--init", CLASSIFIER, "--width", "32", "--iters", "1", "--threads", "1"],
                           capture_output=True, text=True, env=THREADS)
    check(wrong.returncode != 0 and "convolution 0" in wrong.stderr and "[16, 1, 3, 3]" in wrong.stderr,
          f"--init with --width 32 is refused naming convolution 0 ({wrong.stderr.strip()[-200:]})")
    out = os.path.join(work, "classifier")
    r = run(["/usr/bin/python3", os.path.join(HERE, "classifier", "train.py"), "--data", data, "--out", out, "--init", CLASSIFIER,
             "--iters", "4", "--batch", "8", "--lr", "3e-4", "--threads", "1", "--log-every", "1"], "classifier fine-tuning")
    m = re.search(r"initialised from .*max \|diff\| ([0-9.e+-]+) \(tolerance 0.0001\)", r.stdout)
    check(m is not None and float(m.group(1)) <= 1e-4, f"the loaded net gives OpenCV DNN's softmax within 1e-4 ({m and m.group(1)})")
    model = os.path.join(out, "cell_classifier.onnx")
    if not os.path.exists(model):
        return
    metrics = json.load(open(os.path.join(out, "cell_classifier_metrics.json")))
    check(metrics["iterations"] == 4 and metrics["init"] == CLASSIFIER and metrics["width"] == 16,
          f"4 iterations from the shipped model, at its width 16 ({metrics['iterations']}, {metrics['width']})")
    changed = max(float(np.abs(a - b).max()) for a, b in zip(onnx_weights(model), onnx_weights(CLASSIFIER)))
    check(changed > 0, f"fine-tuning changed the weights (max |change| {changed:.2e})")
    shipped, tuned = (evaluate_classifier(cli, data, m, os.path.join(work, name)) for m, name in ((CLASSIFIER, "eval_shipped"), (model, "eval_tuned")))
    # On the crops it was fine-tuned on: the path works, not a measure of the model.
    check(tuned is not None and shipped is not None and tuned["observations"] > 0 and tuned["net"]["accuracy"] >= shipped["net"]["accuracy"],
          "combmap eval classification reads the fine-tuned model; on its own training crops it agrees with the corrections "
          f"at least as often as the shipped one ({tuned and tuned['net']['accuracy']} % vs {shipped and shipped['net']['accuracy']} %)")


def evaluate_classifier(cli, data, model, out):
    """summary.json of `combmap eval classification` on the from-review crops (None: it failed)."""
    run([cli, "eval", "classification", "--dataset", data, "--split", "train", "--model", model,
         "--confusion", CLASSIFIER.replace(".onnx", "_confusion.csv"), "--repeats", "1", "--out", out], f"combmap eval classification --model {model}")
    summary = os.path.join(out, "summary.json")
    return json.load(open(summary)) if os.path.exists(summary) else None


def finetune_yolo(cli, data, work):
    out = os.path.join(work, "yolo")
    run(["/usr/bin/python3", os.path.join(HERE, "yolo", "train.py"), "--data", data, "--out", out, "--init", YOLO,
         "--iterations", "3", "--batch", "2", "--lr", "5e-4", "--val-every", "0", "--threads", "1"], "YOLO fine-tuning")
    model = os.path.join(out, "cell_yolo.onnx")
    if not os.path.exists(model):
        return
    window = sorted(glob.glob(os.path.join(data, "images", "train", "*.png")))[0]
    run([cli, "detect", "--detector", "yolo", "--set", f"model={model}", "--scale", "67", window, "--out", os.path.join(work, "detect")],
        "combmap detect with the fine-tuned YOLO")
    results = os.path.join(work, "detect", "results.json")
    boxes = json.load(open(results)) if os.path.exists(results) else []
    check(len(boxes) > 0, f"it detects cells in {os.path.basename(window)} ({len(boxes)} boxes)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", required=True)
    ap.add_argument("--corrected-run", required=True, help="the run review.dataset corrected (--keep-corrected-run)")
    args = ap.parse_args()
    if subprocess.run(["/usr/bin/python3", "-c", "import torch, cv2, onnx"], capture_output=True).returncode != 0:
        print("skipped: /usr/bin/python3 lacks torch, cv2 or onnx (apt-get install python3-torch python3-opencv python3-onnx)")
        return 77
    work = tempfile.mkdtemp(prefix="combmap-review-finetune-")
    data = os.path.join(work, "dataset")
    run([args.cli, "dataset", "from-review", args.corrected_run, "--out", data, "--split", "1,0,0"], "combmap dataset from-review")
    finetune_classifier(args.cli, os.path.join(data, "classification"), work)
    finetune_yolo(args.cli, os.path.join(data, "detection"), work)
    return finish(work)


if __name__ == "__main__":
    sys.exit(main())
