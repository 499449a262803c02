#!/usr/bin/env python
"""Speed and memory of the strongest classic combinations beside OpenCV's SGBM, in one process.

    python benchmarks/bench_strongest.py [--combos sgm-census,sgm+cbca-census,mgm-census] [--repeat 3]

1. The scikit-image Motorcycle (741 x 500, ndisp 70): each combination with its shipped defaults
   (refinement included) and cv2.StereoSGBM in MODE_SGBM (block 5, P1 = 8 * 25, P2 = 32 * 25,
   disp12MaxDiff 1, uniqueness 10, speckle 100 / 2: OpenCV's sample settings), each timed
   in-process after a warm-up (the median of ``--repeat`` runs, or of as many as fit in
   ``--budget`` seconds, at most ``--max-repeat``: more pairs for the fast ones, whose ratio
   this machine's drift moves most), with the thread counts used; the combinations in rounds
   (one run each a round, so a slow phase falls on all of them), every run paired with an
   SGBM run just before it, and "x SGBM" the median of the paired ratios (SGBM's row: the
   median of all its runs); bad-2 on the known pixels beside.
2. Peak memory: each combination in a fresh process on a 1482 x 1000 pair (the Motorcycle
   upsampled 2x) with ndisp 140; the process's peak resident set (VmHWM, imports included)
   beside the method's memory model (the bytes its budget check asks for).
3. Cold start: each combination's first call in a fresh process (numba's cache filled, as after
   a user's first run, and empty: compilation included) beside its second call.
4. Where sgm-census's time goes: the matching alone (cost volume, paths, winner) and the time
   each refinement step adds (the chain timed prefix by prefix: [], [lr_check], [lr_check,
   speckle], ...; lr_check's share includes the right view's map).
5. Beside a second process: each combination (and SGBM) timed while another process runs the
   same call in a loop on the same cores, against its time alone.
6. Roofline of SGM's aggregation: this machine's memory bandwidth (a STREAM-like copy of
   256 MiB, read + write counted), the bytes sgm-census must move per cost cell (the volume C
   and the sums S through memory once per path, C written once, S read once by the winner),
   and the fraction of the bandwidth limit its measured time reaches (refinement off).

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
from bench_protocol import parse

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "strongest.md"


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


#: MGM and SGM with census, at their defaults and at each other's number of directions: (label,
#: method, options).
SAME_DIRECTIONS = (
    ("sgm-census (its default directions)", "sgm", {}),
    ("sgm-census, 8 directions", "sgm", {"paths": 8}),
    ("mgm-census (its default directions)", "mgm", {}),
    ("mgm-census, 4 directions", "mgm", {"paths": 4}),
)


def same_directions(left, right, gt, ndisp: int, rounds: int) -> list[tuple]:
    """(label, directions, bad-2 all, median seconds, median ratio to sgm-census's default in the
    same round, median ratio to sgm-census with as many directions in the same round) for
    :data:`SAME_DIRECTIONS`, timed in rounds (one run each a round, in-process after a warm-up)."""
    from stereomatch import metrics
    from stereomatch.registry import check_options
    from stereomatch.timing import timed_match

    paths = {lab: check_options(m, kw, cost="census")["paths"] for lab, m, kw in SAME_DIRECTIONS}
    secs, bad2 = {lab: [] for lab, _, _ in SAME_DIRECTIONS}, {}
    for _ in range(rounds):
        for lab, m, kw in SAME_DIRECTIONS:
            d, s = timed_match(left, right, method=m, cost="census", ndisp=ndisp, **kw)
            secs[lab].append(s)
            bad2[lab] = metrics.evaluate(d, gt)["bad2_all"]
    sgm = {paths[lab]: np.array(secs[lab]) for lab, m, _ in SAME_DIRECTIONS if m == "sgm"}
    base = np.array(secs[SAME_DIRECTIONS[0][0]])
    return [(lab, paths[lab], bad2[lab], float(np.median(secs[lab])), float(np.median(np.array(secs[lab]) / base)),
             float(np.median(np.array(secs[lab]) / sgm[paths[lab]])))
            for lab, _, _ in SAME_DIRECTIONS]  # fmt: skip


def _cold_child(label: str) -> None:
    """In a fresh process: the first call (no warm-up) and a second one; prints JSON seconds."""
    import time

    from stereomatch import match
    from stereomatch._kernels import wta_update

    method, cost, fixed = parse(label)
    left, right, _ = motorcycle()
    t0 = time.perf_counter()
    # numba's one-time start-up in a process (its typing registries) lands on the first kernel
    # called: timed apart on a 1 x 1 call of a small cached kernel, and counted in the first call
    wta_update(np.zeros((1, 1), np.float32), np.ones((1, 1), np.float32), np.zeros((1, 1), np.int32), 0)
    start_up = time.perf_counter() - t0
    times = []
    for _ in range(2):
        match(left, right, method=method, cost=cost, ndisp=70, **fixed)
        times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
    print(json.dumps(dict(label=label, first=times[0], second=times[1], start_up=start_up)))


def _loop_child(label: str) -> None:
    """In a fresh process: the same call over and over (the load beside a timed run); prints
    "ready" once warm, then runs until killed."""
    from stereomatch import match

    left, right, _ = motorcycle()
    run = (lambda: sgbm(left, right, 70)) if label == "sgbm" else None
    if run is None:
        method, cost, fixed = parse(label)

        def run():
            match(left, right, method=method, cost=cost, ndisp=70, **fixed)

    run()
    print("ready", flush=True)
    while True:
        run()


def contended(label: str, timed, repeat: int) -> tuple[float, float]:
    """Seconds of ``timed()`` (median of ``repeat``) alone and while a second process runs
    ``label`` in a loop."""
    alone = float(np.median([timed() for _ in range(repeat)]))
    child = subprocess.Popen([sys.executable, __file__, "--loop-child", label], stdout=subprocess.PIPE, text=True)
    try:
        if child.stdout.readline().strip() != "ready":
            raise RuntimeError(f"{label}: the second process did not start")
        beside = float(np.median([timed() for _ in range(repeat)]))
    finally:
        child.kill()
        child.wait()
    return alone, beside


def _cold(label: str, cache: str | None) -> dict:
    env = dict(os.environ)
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = cache
    p = subprocess.run([sys.executable, __file__, "--cold-child", label], capture_output=True, text=True, env=env)
    if p.returncode:
        raise RuntimeError(f"{label}: {p.stderr.strip().splitlines()[-1]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def _seconds(fn) -> float:
    import time

    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def stream_copy_bandwidth(mib: int = 256, repeat: int = 5) -> float:
    """Bytes per second of the best of ``repeat`` copies of a ``mib`` MiB array (read + write)."""
    import time

    a = np.ones(mib * 2**20 // 8)
    b = np.empty_like(a)
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t0)
    return 2 * a.nbytes / best


def sgm_bytes_per_cell(paths: int, s_bytes: int = 2, c_bytes: int = 2) -> int:
    """Bytes through memory per cost cell for SGM: the horizontal pair (one kernel, a row at a
    time in cache) reads C and writes S once; every other path reads C and reads and writes S
    (the path's own L stays in a ring of rows that fits the cache); C written once, S read once
    by the winner."""
    return (c_bytes + s_bytes) + (paths - 2) * (c_bytes + 2 * s_bytes) + c_bytes + s_bytes


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--combos", default="sgm-census,sgm+cbca-census,mgm-census,crossbased-census,patchmatch-native")
    ap.add_argument("--contended", default="sgm-census,mgm-census", help="combinations timed beside a second process")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per combination, at least")
    ap.add_argument(
        "--budget", type=float, default=3.0, help="more runs of a fast combination, as many as fit in this many seconds"
    )
    ap.add_argument("--max-repeat", type=int, default=25, help="timed runs per combination, at most")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--peak-child", help=argparse.SUPPRESS)
    ap.add_argument("--cold-child", help=argparse.SUPPRESS)
    ap.add_argument("--loop-child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.loop_child:
        return _loop_child(args.loop_child)
    if args.peak_child:
        return _peak_child(args.peak_child, 140)
    if args.cold_child:
        return _cold_child(args.cold_child)
    from stereomatch import metrics
    from stereomatch.timing import timed_match

    left, right, gt = motorcycle()
    ndisp = 70
    rows = []

    def time_sgbm():
        t0 = cv2.getTickCount()
        out = sgbm(left, right, ndisp)
        return out, (cv2.getTickCount() - t0) / cv2.getTickFrequency()

    d_sgbm, _ = time_sgbm()  # the warm-up
    t_sgbm = []
    labels = args.combos.split(",")
    parsed = {label: parse(label) for label in labels}
    secs, ratios, refs, maps = ({label: [] for label in labels} for _ in range(4))

    def wants(label):
        n = len(secs[label])
        return n < args.repeat or (n < args.max_repeat and sum(secs[label]) + sum(refs[label]) < args.budget)

    # In rounds, each combination still short of its runs one run a round, so that a slow phase of
    # the machine (its speed drifts ~2x) falls on all of them alike; each run beside an SGBM run
    # just before it, so that it falls on the pair alike.
    while any(wants(label) for label in labels):
        for label in filter(wants, labels):
            method, cost, fixed = parsed[label]
            _, s_ref = time_sgbm()
            d, s = timed_match(left, right, method=method, cost=cost, ndisp=ndisp, **fixed)
            secs[label].append(s)
            ratios[label].append(s / s_ref)
            refs[label].append(s_ref)
            t_sgbm.append(s_ref)
            maps[label] = d
    for label in labels:
        sec, ratio = float(np.median(secs[label])), float(np.median(ratios[label]))
        rows.append((label, metrics.evaluate(maps[label], gt)["bad2_all"], sec, ratio, len(secs[label])))
        print(f"{label}: {sec:.3f} s ({ratio:.1f}x SGBM)", flush=True)
    sec_sgbm = float(np.median(t_sgbm))
    rows.insert(0, ("cv2.StereoSGBM MODE_SGBM", metrics.evaluate(d_sgbm, gt)["bad2_all"], sec_sgbm, 1.0, len(t_sgbm)))
    from stereomatch.registry import check_options

    sgm_paths = check_options("sgm", {}, cost="census")["paths"]
    raw = []
    for _ in range(args.repeat):
        _, s_raw = timed_match(left, right, method="sgm", cost="census", ndisp=ndisp, refine=[])
        raw.append(s_raw)
    sec_raw = float(np.median(raw))
    chain = check_options("sgm", {}, cost="census")["refine"]
    steps = []
    before = sec_raw
    for k in range(1, len(chain) + 1):
        secs = [timed_match(left, right, method="sgm", cost="census", ndisp=ndisp, refine=list(chain[:k]))[1]
                for _ in range(args.repeat)]  # fmt: skip
        now = float(np.median(secs))
        steps.append((chain[k - 1], now - before))
        before = now
    print("sgm-census steps: " + ", ".join(f"{n} {t * 1000:.0f} ms" for n, t in steps), flush=True)
    like = same_directions(left, right, gt, ndisp, max(args.repeat, 5))
    print("same directions: " + ", ".join(f"{r[0]} {r[3]:.3f} s ({r[4]:.2f}x, {r[5]:.2f}x)" for r in like), flush=True)
    beside = []
    for label in ["sgbm", *[c for c in args.contended.split(",") if c]]:
        if label == "sgbm":
            timed = lambda: _seconds(lambda: sgbm(left, right, ndisp))  # noqa: E731
        else:
            method, cost, fixed = parse(label)
            timed = lambda m=method, c=cost, f=fixed: timed_match(left, right, method=m, cost=c, ndisp=ndisp, **f)[1]  # noqa: E731
        alone, loaded = contended(label, timed, args.repeat)
        beside.append(("cv2.StereoSGBM MODE_SGBM" if label == "sgbm" else label, alone, loaded))
        print(f"{label}: {alone:.3f} s alone, {loaded:.3f} s beside a second process", flush=True)
    bandwidth = stream_copy_bandwidth()
    cells = left.shape[0] * left.shape[1] * ndisp
    moved = cells * sgm_bytes_per_cell(sgm_paths)
    print(f"bandwidth {bandwidth / 1e9:.1f} GB/s; sgm-census without refinement {sec_raw:.3f} s, "
          f"limit {moved / bandwidth:.3f} s", flush=True)  # fmt: skip
    colds = []
    import tempfile

    for label in args.combos.split(","):
        warm_cache = _cold(label, None)
        with tempfile.TemporaryDirectory() as empty:
            empty_cache = _cold(label, empty)
        colds.append((label, warm_cache, empty_cache))
        print(f"{label}: first call {warm_cache['first']:.2f} s (cache filled), {empty_cache['first']:.2f} s "
              f"(empty cache), second {warm_cache['second']:.2f} s", flush=True)  # fmt: skip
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
        f"the median of at least {args.repeat} runs (as many as fit in {args.budget:g} s, at most {args.max_repeat}: "
        "the runs column), the combinations in rounds (one run each a round); × SGBM: the median of each run's "
        "ratio to an SGBM run just before it (this machine's speed drifts about 2x; a slow phase then slows both).",
        "",
        f"### scikit-image Motorcycle ({left.shape[1]} x {left.shape[0]}, ndisp {ndisp})",
        "",
        "cv2.StereoSGBM: MODE_SGBM, block 5, P1 = 8·25, P2 = 32·25, disp12MaxDiff 1, uniqueness 10, speckle 100/2 "
        "(its holes count as errors in bad-2). **In-sample:** Motorcycle is one of the 21 scenes the shipped defaults "
        "were chosen on (and PatchMatch's window and rounds were set with its speed in view).",
        "",
        "Seconds per megapixel and per gigadisparity (MiddEval3's time measures: s / (W·H / 10⁶) and "
        "s / (W·H·ndisp / 10⁹)).",
        "",
        "| combination | bad-2 all (%) | s / pair | s / MP | s / GD | × SGBM | runs |",
        "|---|---|---|---|---|---|---|",
    ]
    mp, gd = left.shape[0] * left.shape[1] / 1e6, cells / 1e9
    lines += [f"| {r[0]} | {r[1]:.2f} | {r[2]:.3f} | {r[2] / mp:.3f} | {r[2] / gd:.2f} | {r[3]:.2f} | {r[4]} |"
              for r in rows]  # fmt: skip
    lines += [
        "",
        "### Cold start: the first call in a fresh process",
        "",
        "numba's cache filled (what a user has after their first run: `cache=True` on every kernel) and empty "
        "(compilation included), beside the same process's second call. numba's start-up: its one-time set-up in "
        "a process (typing registries), which lands on whichever kernel is called first, timed apart on a 1 x 1 "
        "call and included in the first call; the rest of the first call's extra is loading the cached kernels "
        "(no compilation) and first-touch memory.",
        "",
        "| combination | first call, cache filled (s) | of which numba's start-up (s) | first call, empty cache (s) "
        "| second call (s) | first / second (cache filled) |",
        "|---|---|---|---|---|---|",
    ]
    lines += [f"| {lab} | {w['first']:.2f} | {w['start_up']:.2f} | {e['first']:.2f} | {w['second']:.2f} | "
              f"{w['first'] / w['second']:.1f} |" for lab, w, e in colds]  # fmt: skip
    lines += [
        "",
        "### Where sgm-census's time goes",
        "",
        f"Matching alone (census volume, {sgm_paths} paths, winner): {sec_raw:.3f} s. The time each step of its "
        "refinement chain adds (the chain timed prefix by prefix, so a step's share is the difference; "
        "lr_check's includes the right view's map from the same sums):",
        "",
        "| step | adds (s) |",
        "|---|---|",
    ]
    lines += [f"| {n} | {t:.3f} |" for n, t in steps]
    lines += [
        "",
        "### MGM beside SGM with the same directions",
        "",
        "sgm-census runs 4 directions by default, mgm-census 8 (each chosen by tuning; an MGM direction reads "
        "two predecessors where SGM's reads one, so it does about twice the arithmetic). The four timed in rounds "
        "(one run each a round, in-process after a warm-up); ratios: medians of each round's ratio. bad-2 on "
        "Motorcycle is **in-sample**.",
        "",
        "| combination | directions | bad-2 all (%) | s / pair | × sgm-census (its default) | "
        "× sgm-census, same directions |",
        "|---|---|---|---|---|---|",
    ]
    lines += [f"| {r[0]} | {r[1]} | {r[2]:.2f} | {r[3]:.3f} | {r[4]:.2f} | {r[5]:.2f} |" for r in like]
    lines += [
        "",
        "### Beside a second process",
        "",
        "Each timed while a second process runs the same call in a loop on the same cores (both with the thread "
        "counts above): what a user meets running two jobs at once. Twice the time alone is a fair share; more "
        "is time lost to waiting on threads.",
        "",
        "| combination | alone (s) | beside a second process (s) | ratio |",
        "|---|---|---|---|",
    ]
    lines += [f"| {lab} | {a:.3f} | {b:.3f} | {b / a:.1f} |" for lab, a, b in beside]
    lines += [
        "",
        "### Roofline of sgm-census's aggregation",
        "",
        f"Memory bandwidth, a STREAM-like copy of 256 MiB (read + write): {bandwidth / 1e9:.1f} GB/s. sgm-census "
        f"({sgm_paths} paths, uint16 C and S) moves at least {sgm_bytes_per_cell(sgm_paths)} bytes per cost cell "
        "(the horizontal pair C read and S written once; every other path C read, S read and written; C written "
        f"once; S read by the winner): {moved / 1e9:.2f} GB for "
        f"the {cells / 1e6:.1f} M cells of Motorcycle, {moved / bandwidth:.3f} s at the bandwidth limit. Measured "
        f"without refinement (cost volume, paths, winner): {sec_raw:.3f} s, so the limit is reached to "
        f"**{moved / bandwidth / sec_raw:.0%}** (the rest: the census volume, the arithmetic of the recursion).",
    ]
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
