#!/usr/bin/env python
"""BP's memory, speed beside cv2.StereoSGBM, and how its time scales with the work.

    python benchmarks/bench_bp.py [--repeat 5] [--costs sad,census]

Prints, for BP with each cost:

* peak RSS above the interpreter (VmHWM after minus before the call, fresh process) on the
  scikit-image Motorcycle upsampled 2x (1482 x 1000, ndisp 140), beside the memory model;
* seconds on the Motorcycle (741 x 500, ndisp 70) and cv2.StereoSGBM (MODE_SGBM, block 5) in
  the same process, after a warm-up, median of ``--repeat`` runs, and their ratio;
* seconds at 1482 x 1000, ndisp 140 (8x the work) and the ratio to the quarter-size run.

``make bench-bp`` runs it with the defaults.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

import cv2
import numpy as np

_CHILD = r"""
import json, sys, time
import cv2
from skimage import data
from stereomatch import match
from stereomatch.preprocess import to_gray
from stereomatch.timing import warm_up

def hwm_kb():
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith("VmHWM:"))

cost = sys.argv[1]
l, r, _ = data.stereo_motorcycle()
l, r = (cv2.resize(to_gray(a), None, fx=2, fy=2, interpolation=cv2.INTER_LINEAR) for a in (l, r))
warm_up("bp", cost)
base = hwm_kb()
t0 = time.perf_counter()
match(l, r, method="bp", cost=cost, ndisp=140)
print(json.dumps({"seconds": time.perf_counter() - t0, "peak_kb": hwm_kb(), "before_kb": base}))
"""


def median_seconds(fn, repeat):
    fn()  # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--costs", default="sad,census")
    args = ap.parse_args(argv)
    from skimage import data

    from stereomatch import match
    from stereomatch.methods.bp import memory_needed
    from stereomatch.preprocess import to_gray

    l, r, _ = data.stereo_motorcycle()
    l, r = to_gray(l), to_gray(r)
    l2, r2 = (cv2.resize(a, None, fx=2, fy=2, interpolation=cv2.INTER_LINEAR) for a in (l, r))
    u8 = [np.clip(np.rint(a), 0, 255).astype(np.uint8) for a in (l, r)]
    sgbm = cv2.StereoSGBM_create(minDisparity=0, numDisparities=80, blockSize=5, mode=cv2.STEREO_SGBM_MODE_SGBM)
    t_sgbm = median_seconds(lambda: sgbm.compute(*u8), args.repeat)
    print(f"cv2.StereoSGBM MODE_SGBM (741x500, 80 disparities, block 5): {t_sgbm:.3f} s")
    print(f"BP memory model at 1482x1000, ndisp 140: {memory_needed((1000, 1482), 140) / 2**30:.2f} GiB\n")
    print("| cost | 741x500x70 s | / SGBM | 1482x1000x140 s | scale (8x work) | peak RSS above interpreter (GiB) |")
    print("|---|---|---|---|---|---|")
    for cost in args.costs.split(","):
        t_q = median_seconds(lambda c=cost: match(l, r, method="bp", cost=c, ndisp=70), args.repeat)
        t_f = median_seconds(lambda c=cost: match(l2, r2, method="bp", cost=c, ndisp=140), max(1, args.repeat // 2))
        p = subprocess.run([sys.executable, "-c", _CHILD, cost], capture_output=True, text=True)
        peak = json.loads(p.stdout.strip().splitlines()[-1]) if p.returncode == 0 else None
        above = f"{(peak['peak_kb'] - peak['before_kb']) / 2**20:.2f}" if peak else p.stderr.strip()[-200:]
        print(f"| {cost} | {t_q:.3f} | {t_q / t_sgbm:.1f}x | {t_f:.2f} | {t_f / t_q:.1f}x | {above} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
