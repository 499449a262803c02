"""Belief propagation: exactness on chains, kernel = reference, accuracy, options, memory budget."""

import itertools

import numpy as np
import pytest

from stereomatch import PAPER_COSTS as COSTS
from stereomatch import match, metrics
from stereomatch.datasets import synthetic
from stereomatch.methods import bp
from stereomatch.preprocess import to_gray


def _energy(labels, data, s, disc, quadratic):
    d = np.asarray(labels)
    diff = np.abs(np.diff(d)).astype(float)
    pair = np.minimum(s * (diff**2 if quadratic else diff), disc)
    return data[np.arange(len(d)), d].sum() + pair.sum()


def _single_level(data, iterations, s, disc, quadratic, reference):
    """Labels of ``iterations`` BP iterations on one level from zero messages ((D, H, W) data)."""
    runner = (bp._ReferenceLevels if reference else bp._EdgeLevels)(
        data.shape[0], iterations, (np.float32(s), np.float32(disc), quadratic)
    )
    runner.start(data.shape[1:])
    return runner.run(np.ascontiguousarray(data.transpose(1, 2, 0)), last=True)[0]  # the levels take (H, W, D)


@pytest.mark.parametrize("quadratic", [False, True], ids=["linear", "quadratic"])
@pytest.mark.parametrize("vertical", [False, True], ids=["row", "column"])
@pytest.mark.parametrize("reference", [False, True], ids=["kernel", "numpy"])
def test_min_sum_exact_on_a_chain(rng, quadratic, vertical, reference):
    """On a chain (a tree) min-sum BP is exact: its labels minimise the energy (brute force)."""
    n, D, s, disc = 6, 4, 0.35, 0.9
    for _trial in range(4):
        unary = rng.random((n, D)).astype(np.float32)
        # data term in the (D, H, W) layout, messages in (H, W, D)
        data = np.ascontiguousarray(unary.T[:, None, :] if not vertical else unary.T[:, :, None])
        labels = _single_level(data, 2 * n, s, disc, quadratic, reference).ravel()
        best = min(itertools.product(range(D), repeat=n), key=lambda p: _energy(p, unary, s, disc, quadratic))
        assert _energy(labels, unary, s, disc, quadratic) == pytest.approx(
            _energy(best, unary, s, disc, quadratic), abs=1e-5
        )


def test_loopy_bp_near_the_exhaustive_optimum_on_a_tiny_grid(rng):
    """Independent oracle on a loopy graph: a 3 x 3 grid with 3 labels (3^9 = 19683 labelings,
    enumerated). Min-sum BP is not exact on loops, but on such grids it must reach the optimum
    in most trials, never be far from it, and always beat the data-only (WTA) labeling."""
    H = W = 3
    D, s, disc = 3, 0.3, 0.6
    labelings = np.array(list(itertools.product(range(D), repeat=H * W))).reshape(-1, H, W)

    def energies(lab, unary):
        data = unary[lab, np.arange(H)[:, None], np.arange(W)[None, :]].sum(axis=(1, 2))
        dx = np.minimum(s * np.abs(np.diff(lab, axis=2)), disc).sum(axis=(1, 2))
        dy = np.minimum(s * np.abs(np.diff(lab, axis=1)), disc).sum(axis=(1, 2))
        return data + dx + dy

    hits, gaps = 0, []
    for _trial in range(12):
        unary = rng.random((D, H, W)).astype(np.float32)
        labels = _single_level(unary, 20, s, disc, False, False).astype(int)
        all_e = energies(labelings, unary)
        e_bp = energies(labels[None], unary)[0]
        e_wta = energies(np.argmin(unary, axis=0)[None], unary)[0]
        gaps.append(e_bp - all_e.min())
        hits += bool(np.isclose(e_bp, all_e.min(), atol=1e-5))
        assert e_bp <= e_wta + 1e-6
    assert hits >= 9 and max(gaps) < 0.1 * disc * 12, (hits, gaps)


@pytest.mark.parametrize("cost", COSTS)
@pytest.mark.parametrize("smoothness", ["linear", "quadratic"])
def test_kernel_gives_same_labels_as_reference(rng, cost, smoothness):
    """The compiled kernels keep one message per edge (two volumes), the reference four incoming
    messages per pixel: the same labels, including odd sizes at every level."""
    for _trial in range(2):
        right = rng.uniform(0, 255, (17, 29))
        left = np.roll(right, 2, axis=1) + rng.normal(0, 8, right.shape)
        kw = dict(
            method="bp",
            cost=cost,
            ndisp=7,
            levels=3,
            iterations=4,
            smoothness=smoothness,
            s=0.3 if smoothness == "quadratic" else 1.0,
            disc=4.0,
            subpixel=_trial == 1,
        )
        a = match(left, right, **kw)
        b = match(left, right, reference=True, **kw)
        np.testing.assert_array_equal(a, b)


def _scene(name, w=120, h=90, ndisp=24):
    s = synthetic.render_scene(name, width=w, height=h, ndisp=ndisp)
    return to_gray(s.left), to_gray(s.right), s.disp, s.nonocc, ndisp


@pytest.mark.parametrize("cost", COSTS)
def test_bp_beats_bm_on_low_texture(cost):
    left, right, gt, nonocc, nd = _scene("lowtexture")
    e_bp = metrics.evaluate(
        match(left, right, method="bp", cost=cost, ndisp=nd, **({"zero_mean": True} if cost == "ncc" else {})),
        gt,
        nonocc,
    )
    e_bm = metrics.evaluate(
        match(left, right, method="bm", cost=cost, ndisp=nd, **({"zero_mean": True} if cost == "ncc" else {})),
        gt,
        nonocc,
    )
    assert e_bp["bad1_nonocc"] < e_bm["bad1_nonocc"], (e_bp["bad1_nonocc"], e_bm["bad1_nonocc"])


def test_zncc_no_worse_than_ncc_on_low_texture():
    """The paper's non-zero-mean NCC varies little on weak texture (grey ~128 everywhere); ZNCC,
    which removes the mean, must not do worse there."""
    left, right, gt, nonocc, nd = _scene("lowtexture")
    ncc = metrics.evaluate(match(left, right, method="bp", cost="ncc", ndisp=nd), gt, nonocc)
    zncc = metrics.evaluate(match(left, right, method="bp", cost="ncc", ndisp=nd, zero_mean=True), gt, nonocc)
    assert zncc["bad1_nonocc"] <= ncc["bad1_nonocc"]


@pytest.mark.parametrize("cost", COSTS)
def test_every_cost_on_textured_scene(cost):
    left, right, gt, nonocc, nd = _scene("slanted")
    d = match(left, right, method="bp", cost=cost, ndisp=nd)
    assert d.dtype == np.float32 and np.isfinite(d).all()
    assert metrics.evaluate(d, gt, nonocc)["bad1_nonocc"] < 5


def test_subpixel_refines():
    left, right, gt, nonocc, nd = _scene("slanted")
    a = metrics.evaluate(match(left, right, method="bp", cost="sad", ndisp=nd), gt, nonocc)
    b = metrics.evaluate(match(left, right, method="bp", cost="sad", ndisp=nd, subpixel=True), gt, nonocc)
    assert b["avgerr_nonocc"] < a["avgerr_nonocc"]


@pytest.mark.parametrize(
    "opts, msg",
    [
        ({"iterations": -1}, "options.bp.iterations=-1: must be int >= 0"),
        ({"levels": 0}, "options.bp.levels=0: must be int >= 1"),
        ({"disc": 0}, "options.bp.disc=0: must be number > 0"),
        ({"smoothness": "cubic"}, "options.bp.smoothness='cubic': must be 'linear' or 'quadratic'"),
        ({"lam": "big"}, "options.bp.lam='big'"),
        ({"lam": float("inf")}, "options.bp.lam=inf: must be number > 0"),
        ({"memory_budget": "1e8"}, "YAML reads 1e8 as text"),
        ({"window": 2}, "options.bp.window=2: must be odd int >= 1"),
        ({"window": 1, "_cost": "ncc"}, "options.bp.window=1: cost ncc needs windows of at least 3"),
        ({"sigma": -1.0}, "options.bp.sigma=-1.0: must be number >= 0"),
    ],
)
def test_bad_options(opts, msg):
    img = np.random.default_rng(0).uniform(0, 255, (20, 30))
    opts = dict(opts)
    cost = opts.pop("_cost", "sad")
    with pytest.raises(ValueError, match=msg):
        match(img, img, method="bp", cost=cost, ndisp=4, **opts)


_PEAK = """
import numpy as np
from stereomatch import match


def status(key):
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) * 1024 for line in fh if line.startswith(key))


rng = np.random.default_rng(0)
img = rng.uniform(0, 255, (40, 80))
match(img, np.roll(img, -2, 1), method="bp", cost="sad", ndisp=8)  # kernels loaded (or compiled) first
right = rng.uniform(0, 255, (300, 500)); left = np.roll(right, 3, 1)
with open("/proc/self/clear_refs", "w") as fh:
    fh.write("5")  # reset the peak (VmHWM) to what is resident now: the compiler's peak is not BP's
base = status("VmRSS:")
match(left, right, method="bp", cost="sad", ndisp=96)
print(status("VmHWM:") - base)
"""


def test_memory_model_against_the_measured_peak():
    """The model (what the budget check and Snakemake's mem_mb use) against the peak RSS a fresh
    process actually reaches at 300 x 500 x 96: never more than 20 % above it (the budget check
    must not let a pair through that then does not fit), and not a gross overestimate (measured
    0.95-0.97 of the model on a quiet machine; RSS counts only pages touched, so a loaded machine
    reports less)."""
    import subprocess
    import sys

    measured = int(subprocess.run([sys.executable, "-c", _PEAK], capture_output=True, text=True, check=True).stdout)
    model = bp.memory_needed((300, 500), 96)
    assert 0.5 * model <= measured <= 1.2 * model, (measured, model)


def test_memory_budget_stops_before_work():
    img = np.zeros((100, 200))
    with pytest.raises(MemoryError, match=r"needs about 14\.50 MiB, over the memory budget of 976\.56 KiB"):
        match(img, img, method="bp", cost="sad", ndisp=50, memory_budget=1e6)
    from stereomatch.memory import available_memory, format_bytes

    assert available_memory() > 0
    assert [format_bytes(n) for n in (512, 1536, 3 * 2**30)] == ["512 B", "1.50 KiB", "3.00 GiB"]


@pytest.mark.parametrize("iterations, levels", [(0, 3), (1, 1), (1, 4), (3, 2)])
@pytest.mark.parametrize("shape", [(16, 30), (17, 29), (9, 40)])
def test_edge_layout_matches_reference_for_any_schedule(rng, iterations, levels, shape):
    right = rng.uniform(0, 255, shape)
    left = np.roll(right, 3, axis=1) + rng.normal(0, 6, shape)
    kw = dict(method="bp", cost="sad", ndisp=6, levels=levels, iterations=iterations, disc=3.0, subpixel=True)
    np.testing.assert_array_equal(match(left, right, **kw), match(left, right, reference=True, **kw))


@pytest.mark.parametrize("shape", [(5, 7), (4, 6), (1, 1), (3, 2)])
def test_sum_2x2_is_the_zero_padded_block_sum_bit_for_bit(shape, rng):
    from stereomatch.methods.bp import _sum_2x2

    h, w = shape
    a = rng.random(shape).astype(np.float32)
    p = np.pad(a, ((0, h % 2), (0, w % 2)))
    want = p[0::2, 0::2] + p[1::2, 0::2] + p[0::2, 1::2] + p[1::2, 1::2]
    got = _sum_2x2(a)
    assert got.dtype == np.float32 and got.tobytes() == want.tobytes()
