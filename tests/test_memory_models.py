"""The memory model (:func:`stereomatch.registry.memory_needed`: the budget check, ``stereomatch
plan`` and Snakemake's ``mem_mb``) against the peak RSS a fresh process reaches, for every method
and the steps that hold memory, at two sizes: the model must bound the peak (a pair it lets
through must fit), and not be a gross overestimate."""

from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

from stereomatch import registry

_PEAK = r"""
import json, sys
import numpy as np
from stereomatch import match

def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key):
            return int(line.split()[1]) * 1024

method, cost, opts, sizes = sys.argv[1], sys.argv[2], json.loads(sys.argv[3]), json.loads(sys.argv[4])
rng = np.random.default_rng(0)
img = np.rint(rng.uniform(0, 255, (40, 80)))
try:  # kernels loaded (or compiled) first: the compiler's peak is not the method's
    match(img, np.roll(img, -2, 1), method=method, cost=cost, ndisp=8, **opts)
except ValueError:
    pass
out = []
for h, w, nd in sizes:
    right = np.rint(rng.uniform(0, 255, (h, w)))
    left = np.roll(right, 3, 1)
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")  # the peak (VmHWM) restarts from what is resident now
    base = status("VmRSS:")
    match(left, right, method=method, cost=cost, ndisp=nd, **opts)
    out.append(status("VmHWM:") - base)
print(json.dumps(out))
"""

SMALL, LARGE = (72, 96, 16), (180, 240, 32)
CASES = [
    ("bm", "sad", {}),
    ("bm", "sad", {"aggregation": "cbca"}),
    ("bmdp", "sad", {}),
    ("bp", "sad", {}),
    ("bp", "sad", {"refine": ["lr_check", "vote", "fill"]}),  # the right map from a second run
    ("gf", "ncc", {}),
    ("hog", "sad", {}),
    ("dwac", "sad", {}),
    ("sgm", "census", {}),
    ("sgm", "sad", {"aggregation": "cbca", "refine": ["lr_check", "subpixel"]}),
    ("mgm", "census", {}),
    ("crossbased", "census", {}),
    ("opencv_sgbm", "native", {}),
]
#: HOG's descriptor grows with bins x block^2 (64 x 8 x 8 = 4096 channels): small sizes only.
HOG_LONG = ("hog", "sad", {"bins": 64, "block": 8})
SLACK = 2 * 2**20  # allocator and interpreter noise on a small pair


def _measure(case, sizes):
    method, cost, opts = case
    p = subprocess.run([sys.executable, "-c", _PEAK, method, cost, json.dumps(opts), json.dumps(sizes)],
                       capture_output=True, text=True, timeout=600)  # fmt: skip
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout)


@pytest.fixture(scope="module")
def peaks():
    jobs = [(c, [SMALL, LARGE]) for c in CASES] + [(HOG_LONG, [(30, 40, 8), (60, 80, 12)])]
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda job: _measure(*job), jobs))
    return {json.dumps(job[0]): (job[1], r) for job, r in zip(jobs, results)}


@pytest.mark.parametrize("case", [*CASES, HOG_LONG], ids=lambda c: f"{c[0]}-{c[1]}{'+' if c[2] else ''}")
def test_the_memory_model_bounds_the_measured_peak(peaks, case):
    method, cost, opts = case
    sizes, measured = peaks[json.dumps(case)]
    values = registry.check_options(method, opts, cost=cost)
    for (h, w, nd), got in zip(sizes, measured):
        model = registry.memory_needed(method, values, h, w, nd, cost)
        assert got <= model + SLACK, f"{method}-{cost} {opts} at {w}x{h}x{nd}: measured {got}, model {model}"
    (h, w, nd), got = sizes[-1], measured[-1]
    model = registry.memory_needed(method, values, h, w, nd, cost)
    assert model <= 8 * got + 8 * SLACK, f"a gross overestimate: measured {got}, model {model}"


def test_hog_model_follows_its_descriptor_length():
    short = registry.memory_needed("hog", registry.check_options("hog", {}, cost="sad"), 800, 1000, 64)
    long_ = registry.memory_needed("hog", registry.check_options("hog", HOG_LONG[2], cost="sad"), 800, 1000, 64)
    assert long_ > 30 * 2**30 and long_ > 50 * short  # 1000 x 800 with 4096 channels: refused, not OOM-killed


def test_the_step_models_count_in_the_estimates():
    plain = registry.check_options("bm", {}, cost="sad")
    agg = registry.check_options("bm", {"aggregation": "cbca"}, cost="sad")
    assert registry.memory_needed("bm", agg, 500, 700, 64) > registry.memory_needed("bm", plain, 500, 700, 64)
    t0, t1 = (registry.seconds_needed("bm", v, 500, 700, 64) for v in (plain, agg))
    assert t1 > 10 * t0  # CBCA costs far more than BM's box filter
    checked = registry.check_options("bp", {"refine": ["lr_check"]}, cost="sad")
    base = registry.check_options("bp", {}, cost="sad")
    assert registry.seconds_needed("bp", checked, 100, 200, 32) > 1.9 * registry.seconds_needed("bp", base, 100, 200,
                                                                                                32)  # fmt: skip


def test_sgm_model_counts_16_bit_sums_where_the_cost_fits_them():
    """Census's path sums fit uint16 (semiglobal.quantisation), a continuous cost's do not: the
    model given the cost counts 2 bytes per cell less for census; without a cost it assumes 4."""
    h, w, nd = 500, 700, 64
    census = registry.check_options("sgm", {}, cost="census")
    sad = registry.check_options("sgm", {}, cost="sad")
    assert (registry.memory_needed("sgm", census, h, w, nd)
            - registry.memory_needed("sgm", census, h, w, nd, "census")) == 2 * h * w * nd  # fmt: skip
    assert registry.memory_needed("sgm", sad, h, w, nd, "sad") == registry.memory_needed("sgm", sad, h, w, nd)
