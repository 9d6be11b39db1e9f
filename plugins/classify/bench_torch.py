#!/usr/bin/python3
"""PyTorch eager timing of the shipped classifier, for bench_classify (same run, same machine).

Rebuilds training/classifier/train.py's XResNet-18 with the ONNX file's weights (the export folds
each BatchNorm into its convolution, so the eager net gets convolutions with bias and no BN:
the same function the ONNX computes), checks that it reproduces OpenCV DNN's output, then times
`crops` crops in batches of `batch` with `threads` threads. Prints `torch_ms_per_run=<median>`.
Usage: bench_torch.py MODEL.onnx CROPS BATCH THREADS RUNS
"""
import os
import statistics
import sys
import time

import numpy as np
import onnx
import torch
import torch.nn as nn
from onnx import numpy_helper

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "training", "classifier"))
import train  # noqa: E402


def eager_from_onnx(path):
    m = onnx.load(path)
    init = {t.name: numpy_helper.to_array(t) for t in m.graph.initializer}
    convs = [n for n in m.graph.node if n.op_type == "Conv"]
    gemm = [n for n in m.graph.node if n.op_type in ("Gemm", "MatMul")][0]
    w = init[convs[0].input[1]].shape[0]
    net = train.XResNet18(7, widths=(w, 2 * w, 4 * w, 8 * w), stem=(w, w, w))
    for mod in list(net.modules()):  # BN folded into the convs by the export
        for name, child in list(mod.named_children()):
            if isinstance(child, nn.BatchNorm2d):
                setattr(mod, name, nn.Identity())
            elif isinstance(child, nn.Conv2d):
                child.bias = nn.Parameter(torch.zeros(child.out_channels))
    tconvs = [c for c in net.modules() if isinstance(c, nn.Conv2d)]
    if len(tconvs) != len(convs):
        sys.exit(f"error: {path} has {len(convs)} convolutions, the XResNet-18 {len(tconvs)}")
    with torch.no_grad():
        for tc, node in zip(tconvs, convs):
            tc.weight.copy_(torch.from_numpy(init[node.input[1]]))
            tc.bias.copy_(torch.from_numpy(init[node.input[2]]) if len(node.input) > 2 else torch.zeros(tc.out_channels))
        wt = init[gemm.input[1]]
        net.head.weight.copy_(torch.from_numpy(wt if wt.shape[0] == 7 else wt.T))
        net.head.bias.copy_(torch.from_numpy(init[gemm.input[2]]))
    return train.WithSoftmax(net).eval()


def main():
    path, crops, batch, threads, runs = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
    torch.set_num_threads(threads)
    net = eager_from_onnx(path)
    x = torch.from_numpy(np.random.default_rng(0).normal(size=(crops, 1, 128, 128)).astype(np.float32))
    import cv2
    cvnet = cv2.dnn.readNetFromONNX(path)
    cvnet.setInput(x[:8].numpy())
    with torch.no_grad():
        diff = float(np.abs(cvnet.forward() - net(x[:8]).numpy()).max())
    print(f"torch_vs_opencv_max_abs_diff={diff:.2e}")
    times = []
    with torch.no_grad():
        for r in range(runs + 1):
            t = time.perf_counter()
            for b in range(0, crops, batch):
                net(x[b:b + batch])
            if r > 0:  # the first run warms up
                times.append(1000 * (time.perf_counter() - t))
    print(f"torch_ms_per_run={statistics.median(times):.2f}")


if __name__ == "__main__":
    main()
