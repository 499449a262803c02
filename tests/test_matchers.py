"""Known-answer tests of every method x cost on generated scenes with exact ground truth."""

import functools

import numpy as np
import pytest

import stereomatch
from stereomatch import PAPER_COSTS as COSTS
from stereomatch import PAPER_METHODS as METHODS
from stereomatch import match, metrics
from stereomatch.datasets import synthetic
from stereomatch.preprocess import to_gray

FAST = {"hog": {}, "bp": {"iterations": 5, "levels": 4}}


@functools.cache
def scene(name, w=120, h=90, ndisp=24):
    s = synthetic.render_scene(name, width=w, height=h, ndisp=ndisp)
    return to_gray(s.left), to_gray(s.right), s.disp, s.nonocc, ndisp


def run(name, method, cost, **kw):
    left, right, gt, nonocc, ndisp = scene(name)
    d = match(left, right, method=method, cost=cost, ndisp=ndisp, **{**FAST.get(method, {}), **kw})
    return d, metrics.evaluate(d, gt, nonocc)


def test_registry_names():
    assert stereomatch.PAPER_METHODS == ("bm", "bmdp", "bp", "gf", "hog", "dwac")
    assert stereomatch.PAPER_COSTS == ("sad", "mse", "ncc")
    assert stereomatch.METHODS[:6] == stereomatch.PAPER_METHODS
    for m in METHODS:
        opts = stereomatch.method_options(m)
        assert opts and all(o.doc for o in opts.values())


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("cost", COSTS)
def test_constant_shift_recovered_exactly(method, cost):
    """A seeded random texture shifted by 5 px: every method finds 5 away from the borders."""
    rng = np.random.default_rng(7)
    right = rng.uniform(0, 255, (48, 72))
    right = np.asarray(__import__("cv2").GaussianBlur(right, (0, 0), 0.8))
    left = np.roll(right, 5, axis=1)
    d = match(left, right, method=method, cost=cost, ndisp=12)
    assert d.shape == left.shape and d.dtype == np.float32 and np.isfinite(d).all()
    inner = d[12:-12, 20:-12]
    assert (inner == 5).mean() > 0.99, np.unique(inner, return_counts=True)


# bad-1 nonocc floors (%) on the textured generated scenes (120 x 90, ndisp 24), every method x
# cost. Why they hold: every window of these scenes carries texture (sums of sinusoids) and the
# views differ only by the exact disparity, so a correct matcher errs by more than 1 px only
# where its window straddles a depth change (foreground fattening) or where a slanted surface
# moves by more than a pixel within the window; on these scenes that is under 7 % of the
# non-occluded pixels for every method x cost (measured worst 7.0 %, BM-NCC on occlusion; no
# geometric bound is this tight: the pixels within half BM's 27-px window of a jump are 65 %).
# A broken matcher (a wrong sign, a lost cost, an off-by-one shift) scores 50-100 %, far above.
# corr > 0.7 over all known pixels: the same errors, plus occluded pixels, leave it above 0.85
# for every combination; a map uncorrelated with the ground truth scores about 0.
FLOORS = {"slanted": 10.0, "occlusion": 10.0}


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("cost", COSTS)
@pytest.mark.parametrize("name", sorted(FLOORS))
def test_accuracy_floor_textured(name, method, cost):
    _, m = run(name, method, cost)
    assert m["bad1_nonocc"] < FLOORS[name], m["bad1_nonocc"]
    assert m["corr"] > 0.7  # over all known pixels, occluded ones included


@pytest.mark.parametrize("method", ["bm", "dwac"])
def test_ncc_beats_sad_on_gain_bias(method):
    _, sad = run("occlusion-gainbias", method, "sad")
    _, ncc = run("occlusion-gainbias", method, "ncc")
    assert ncc["bad1_nonocc"] < sad["bad1_nonocc"], (ncc["bad1_nonocc"], sad["bad1_nonocc"])


def test_deterministic_bitwise():
    left, right, *_, ndisp = scene("occlusion")
    for method in METHODS:
        a = match(left, right, method=method, cost="sad", ndisp=ndisp, **FAST.get(method, {}))
        b = match(left, right, method=method, cost="sad", ndisp=ndisp, **FAST.get(method, {}))
        assert a.tobytes() == b.tobytes(), method


@pytest.mark.parametrize(
    "kwargs, exc, msg",
    [
        pytest.param(dict(method="nosuch"), KeyError, "unknown method 'nosuch'", id="method"),
        pytest.param(dict(cost="l7"), KeyError, "unknown cost 'l7'", id="cost"),
        pytest.param(dict(window=4), ValueError, "options.bm.window=4: must be odd int >= 1", id="even_window"),
        pytest.param(dict(window=-1), ValueError, "window=-1", id="negative_window"),
        pytest.param(dict(window=41), ValueError, "window=41: window larger than the 40x20 image", id="big_window"),
        pytest.param(dict(ndisp=0), ValueError, "ndisp must be an int in", id="ndisp0"),
        pytest.param(dict(ndisp=40), ValueError, r"width=40\), got 40", id="ndisp_width"),
        pytest.param(dict(colour_space="lab"), KeyError, "unknown option", id="option"),
        pytest.param(dict(colour=True), ValueError, "colour must be a .left, right. pair", id="colour"),
    ],
)
def test_bad_input(kwargs, exc, msg):
    img = np.random.default_rng(0).uniform(0, 255, (20, 40))
    args = dict(method="bm", cost="sad", ndisp=8) | kwargs
    with pytest.raises(exc, match=msg):
        match(img, img, **args)


def test_bad_images():
    img = np.zeros((10, 20))
    with pytest.raises(ValueError, match=r"same shape, got \(10, 20\) and \(10, 19\)"):
        match(img, img[:, :19], method="bm", cost="sad", ndisp=4)
    with pytest.raises(ValueError, match="2-D gray"):
        match(np.zeros((10, 20, 3)), np.zeros((10, 20, 3)), method="bm", cost="sad", ndisp=4)
    bad = img.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="left image contains NaN"):
        match(bad, img, method="bm", cost="sad", ndisp=4)


def _with_method(monkeypatch, result):
    """Register a method ``odd`` whose map is ``result(left, ndisp)``, as a plugin would."""
    from stereomatch import discovery
    from stereomatch.spec import MethodSpec

    spec = MethodSpec("odd", "returns what the test says", lambda l, r, *, cost, ndisp: result(l, ndisp), {},
                      memory=lambda h, w, n: 0, seconds_per_gd=1.0)  # fmt: skip
    methods = dict(discovery._methods(), odd=spec)
    monkeypatch.setattr(discovery, "_methods", lambda: methods)


@pytest.mark.parametrize(
    "result, message",
    [
        (lambda l, n: np.zeros(l.shape) + 10.0 * n, "outside [0, ndisp=8)"),  # the probe's good + 10 ndisp
        (lambda l, n: np.full(l.shape, np.nan), "no valid disparity"),
        (lambda l, n: np.zeros((*l.shape, 3)), "of shape (20, 40, 3)"),
        (lambda l, n: np.zeros((20, 39)), "of shape (20, 39)"),
        (lambda l, n: np.zeros(l.shape, complex), "dtype complex128"),
        (lambda l, n: np.full(l.shape, -0.5), "outside [0, ndisp=8)"),
        (lambda l, n: np.full(l.shape, np.inf), "outside [0, ndisp=8)"),
    ],
    ids=["10ndisp", "all_nan", "colour", "shape", "complex", "negative", "inf"],
)
def test_match_refuses_a_result_that_is_not_a_disparity_map(monkeypatch, result, message):
    _with_method(monkeypatch, result)
    img = np.random.default_rng(0).uniform(0, 255, (20, 40))
    with pytest.raises(ValueError, match="method 'odd' returned") as exc:
        match(img, img, method="odd", cost="sad", ndisp=8, refine=[])
    assert message in str(exc.value)


def test_match_keeps_a_valid_sparse_result(monkeypatch):
    def sparse(l, n):
        d = np.full(l.shape, 3.0)
        d[:, :5] = np.nan
        return d

    _with_method(monkeypatch, sparse)
    img = np.random.default_rng(0).uniform(0, 255, (20, 40))
    d = match(img, img, method="odd", cost="sad", ndisp=8, refine=[])
    assert d.dtype == np.float32 and np.isnan(d[:, :5]).all() and (d[:, 5:] == 3).all()


def test_a_refused_map_names_how_many_disparities_are_out_of_range_and_the_first():
    from stereomatch.match_checks import checked_result

    d = np.full((4, 6), 2.0, np.float32)
    d[0, :3] = np.nan
    d[1, 4], d[2, 0], d[3, 5] = 8.0, -np.inf, 9.5  # three out of [0, 8), the first in C order 8
    with pytest.raises(ValueError, match=r"^method 'x' returned 3 disparities outside \[0, ndisp=8\) \(e\.g\. 8\)"):
        checked_result(d, "method 'x'", (4, 6), 8)
    d[1, 4], d[2, 0], d[3, 5] = 7.99, 0.0, np.nan
    assert checked_result(d, "method 'x'", (4, 6), 8) is d  # valid and float32: itself
    np.testing.assert_array_equal(checked_result(np.asfortranarray(d), "m", (4, 6), 8), d)
