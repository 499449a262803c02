#!/usr/bin/env python
"""Speed and memory of the strongest classic combinations beside OpenCV's SGBM, in one process.

    python benchmarks/bench_strongest.py [--combos sgm-census,sgm+cbca-census,mgm-census] [--repeat 3]

1. The scikit-image Motorcycle (741 x 500, ndisp 70): each combination with its shipped defaults
   (refinement included) and cv2.StereoSGBM in MODE_SGBM (block 5, P1 = 8 * 25, P2 = 32 * 25,
   disp12MaxDiff 1, uniqueness 10, speckle 100 / 2: OpenCV's sample settings), each timed
   in-process after a warm-up (the median of ``--repeat`` runs), with the thread counts used;
   bad-2 on the known pixels beside.
2. Peak memory: each combination in a fresh process on a 1482 x 1000 pair (the Motorcycle
   upsampled 2x) with ndisp 140; the process's peak resident set (VmHWM, imports included)
   beside the method's memory model (the bytes its budget check asks for).

Writes ``benchmarks/results/strongest.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
from bench_protocol import method_of

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "strongest.md"


def parse(label: str) -> tuple[str, str, dict]:
    """``sgm+cbca-census`` -> ("sgm", "census", {"aggregation": "cbca"}) (bench_protocol's labels)."""
    m, cost = label.split("-")
    method, fixed = method_of(m)
    return method, cost, fixed


def motorcycle(scale: int = 1):
    from skimage import data

    from stereomatch.preprocess import to_gray

    left, right, disp = data.stereo_motorcycle()
    left, right = to_gray(left), to_gray(right)
    if scale > 1:
        size = (left.shape[1] * scale, left.shape[0] * scale)
        left = cv2.resize(left, size, interpolation=cv2.INTER_LINEAR)
        right = cv2.resize(right, size, interpolation=cv2.INTER_LINEAR)
    return left, right, disp


def sgbm(left, right, ndisp):
    n = (ndisp + 15) // 16 * 16
    matcher = cv2.StereoSGBM_create(minDisparity=0, numDisparities=n, blockSize=5, P1=8 * 25, P2=32 * 25,
                                    disp12MaxDiff=1, uniquenessRatio=10, speckleWindowSize=100, speckleRange=2,
                                    mode=cv2.STEREO_SGBM_MODE_SGBM)  # fmt: skip
    raw = matcher.compute(np.clip(np.rint(left), 0, 255).astype(np.uint8),
                          np.clip(np.rint(right), 0, 255).astype(np.uint8)).astype(np.float32) / 16  # fmt: skip
    return np.where(raw >= 0, raw, np.nan)


def _peak_child(label: str, ndisp: int) -> None:
    """In a fresh process: one run on the 2x Motorcycle; prints JSON with the peak and model."""
    from stereomatch import match
    from stereomatch.registry import aggregation_spec, method_spec

    method, cost, fixed = parse(label)
    left, right, _ = motorcycle(2)
    match(left, right, method=method, cost=cost, ndisp=ndisp, **fixed)
    hwm = next(int(line.split()[1]) * 1024 for line in open("/proc/self/status") if line.startswith("VmHWM"))
    h, w = left.shape
    model = method_spec(method).memory(h, w, ndisp)
    if "aggregation" in fixed:
        model += aggregation_spec(fixed["aggregation"]).memory(h, w)
    print(json.dumps(dict(label=label, shape=[h, w], ndisp=ndisp, peak=hwm, model=model)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--combos", default="sgm-census,sgm+cbca-census,mgm-census")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--peak-child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.peak_child:
        return _peak_child(args.peak_child, 140)
    from stereomatch import metrics
    from stereomatch.timing import timed_match

    left, right, gt = motorcycle()
    ndisp = 70
    rows = []
    t_sgbm = []
    for _ in range(args.repeat + 1):  # the first is the warm-up
        t0 = cv2.getTickCount()
        d = sgbm(left, right, ndisp)
        t_sgbm.append((cv2.getTickCount() - t0) / cv2.getTickFrequency())
    sec_sgbm = float(np.median(t_sgbm[1:]))
    rows.append(("cv2.StereoSGBM MODE_SGBM", metrics.evaluate(d, gt)["bad2_all"], sec_sgbm, 1.0))
    for label in args.combos.split(","):
        method, cost, fixed = parse(label)
        secs = []
        for _ in range(args.repeat):
            d, s = timed_match(left, right, method=method, cost=cost, ndisp=ndisp, **fixed)
            secs.append(s)
        sec = float(np.median(secs))
        rows.append((label, metrics.evaluate(d, gt)["bad2_all"], sec, sec / sec_sgbm))
        print(f"{label}: {sec:.3f} s ({sec / sec_sgbm:.1f}x SGBM)", flush=True)
    peaks = []
    for label in args.combos.split(","):
        p = subprocess.run([sys.executable, __file__, "--peak-child", label], capture_output=True, text=True)
        if p.returncode:
            raise RuntimeError(f"{label}: {p.stderr.strip().splitlines()[-1]}")
        peaks.append(json.loads(p.stdout.strip().splitlines()[-1]))
        print(f"{label}: peak {peaks[-1]['peak'] / 2**30:.2f} GiB", flush=True)
    threads = dict(numba=int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count() or 1)), opencv=cv2.getNumThreads())
    lines = [
        "# The strongest classic combinations: speed beside cv2.StereoSGBM, peak memory",
        "",
        f"Measured by `benchmarks/bench_strongest.py` on {os.cpu_count()} cores, {platform.platform()}, Python "
        f"{platform.python_version()}, OpenCV {cv2.__version__}; threads: numba {threads['numba']}, OpenCV "
        f"{threads['opencv']}. Shipped defaults (refinement included); every time in-process after a warm-up, "
        f"the median of {args.repeat} runs.",
        "",
        f"### scikit-image Motorcycle ({left.shape[1]} x {left.shape[0]}, ndisp {ndisp})",
        "",
        "cv2.StereoSGBM: MODE_SGBM, block 5, P1 = 8·25, P2 = 32·25, disp12MaxDiff 1, uniqueness 10, speckle 100/2 "
        "(its holes count as errors in bad-2).",
        "",
        "| combination | bad-2 all (%) | s / pair | × SGBM |",
        "|---|---|---|---|",
    ]
    lines += [f"| {r[0]} | {r[1]:.2f} | {r[2]:.3f} | {r[3]:.1f} |" for r in rows]
    lines += [
        "",
        "### Peak memory at 1482 x 1000, ndisp 140 (the Motorcycle upsampled 2x), a fresh process each",
        "",
        "Peak RSS: the process's VmHWM, the interpreter and libraries (about 0.2 GiB) included. Memory model: the "
        "bytes the method's budget check asks for (its `memory` plus the aggregation step's), volumes and maps only.",
        "",
        "| combination | peak RSS (GiB) | memory model (GiB) |",
        "|---|---|---|",
    ]
    lines += [f"| {p['label']} | {p['peak'] / 2**30:.2f} | {p['model'] / 2**30:.2f} |" for p in peaks]
    from stereomatch import io

    with io.atomic_write(args.out, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
