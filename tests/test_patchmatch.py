"""PatchMatch Stereo: sub-pixel planes on a slanted surface whose disparity is known exactly,
determinism (seed, threads) and its options."""

from __future__ import annotations

import cv2
import numba
import numpy as np
import pytest

from stereomatch import match
from stereomatch.methods import patchmatch


def slanted_pair(h=60, w=90, seed=0):
    """A smooth texture seen through the plane d = 0.04 x + 0.03 y + 4 (px): the right view is
    the texture, the left view samples it at x - d (linear interpolation), so the ground truth
    is the plane itself, sub-pixel everywhere."""
    rng = np.random.default_rng(seed)
    tex = cv2.GaussianBlur(rng.uniform(0, 255, (h, w + 40)).astype(np.float32), (0, 0), 1.5)
    tex = (tex - tex.min()) / (tex.max() - tex.min()) * 255
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    gt = 0.04 * xs + 0.03 * ys + 4.0
    right = tex[:, 20 : 20 + w].astype(np.float64)
    left = cv2.remap(tex, xs + 20 - gt, ys, cv2.INTER_LINEAR).astype(np.float64)
    return left, right, gt.astype(np.float32)


def test_recovers_a_slanted_plane_below_a_tenth_of_a_pixel_where_sgm_steps():
    left, right, gt = slanted_pair()
    inner = np.s_[8:-8, 20:-8]  # away from the borders, where the window or the match leaves the view
    d = match(left, right, method="patchmatch", cost="native", ndisp=16, refine=[])
    err = np.abs(d - gt)[inner]
    assert np.median(err) < 0.1 and np.mean(err > 0.5) < 0.02, (np.median(err), np.mean(err > 0.5))
    sgm = match(left, right, method="sgm", cost="census", ndisp=16, refine=[])
    assert np.median(np.abs(sgm - gt)[inner]) > 2 * np.median(err)  # integer steps and a parabola


def test_the_same_map_bit_for_bit_whatever_the_threads_and_a_seed_changes_it():
    left, right, gt = slanted_pair(40, 60)
    kw = dict(method="patchmatch", cost="native", ndisp=16, refine=[], iterations=2)
    a = match(left, right, **kw)
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        b = match(left, right, **kw)
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, match(left, right, seed=1, **kw))


def test_a_plane_outside_the_search_range_costs_infinity():
    img = np.zeros((5, 9, 1))
    g = np.zeros((5, 9))
    lut = np.ones(256)
    args = (img, g, img, g, img, False, lut, 4, 2)
    assert patchmatch._plane_cost(*args, 0.0, 0.0, 9.0, 1, 1, 0.9, 10.0, 2.0, 8.0) == np.inf
    assert patchmatch._plane_cost(*args, 0.0, 0.0, 3.0, 1, 1, 0.9, 10.0, 2.0, 8.0) == 0.0


@pytest.mark.parametrize("bad, message", [({"window": 4}, "window=4"), ({"stride": 0}, "stride=0"),
                                          ({"alpha": 1.5}, "alpha=1.5")])  # fmt: skip
def test_bad_options_are_refused_in_one_line(bad, message):
    left, right, _ = slanted_pair(20, 30)
    with pytest.raises(ValueError, match=message):
        match(left, right, method="patchmatch", cost="native", ndisp=8, **bad)


def test_takes_its_own_cost_only():
    left, right, _ = slanted_pair(20, 30)
    with pytest.raises((ValueError, KeyError), match="patchmatch"):
        match(left, right, method="patchmatch", cost="sad", ndisp=8)


def isoluminant_pair(h=50, w=80):
    """A texture of colours of one luminance (BT.601) seen through d = 0.05 x + 5: the gray views
    are flat, only the colours carry the match."""
    from stereomatch.preprocess import BT601

    rng = np.random.default_rng(4)
    t = cv2.GaussianBlur(rng.uniform(-1, 1, (h, w + 40, 2)).astype(np.float32), (0, 0), 1.5)
    t /= np.abs(t).max()
    basis = np.linalg.svd(np.asarray(BT601)[None, :])[2][1:]  # the two directions of zero luminance
    tex = (128.0 + 90.0 * t @ basis).astype(np.float32)
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    gt = 0.05 * xs + 5.0
    right = tex[:, 20 : 20 + w]
    left = np.dstack([cv2.remap(tex[..., c], xs + 20 - gt, ys, cv2.INTER_LINEAR) for c in range(3)])
    return left.astype(np.float64), right.astype(np.float64), gt


def test_colour_reaches_patchmatch_and_matches_what_gray_cannot():
    from stereomatch.preprocess import to_gray

    left, right, gt = isoluminant_pair()
    gl, gr = np.round(to_gray(left)), np.round(to_gray(right))  # 8-bit gray levels, as a camera gives
    assert np.ptp(gl) == np.ptp(gr) == 0  # nothing to match in gray
    kw = dict(method="patchmatch", cost="native", ndisp=16, refine=[])
    inner = np.s_[8:-8, 20:-8]
    coloured = match(gl, gr, colour=(left, right), **kw)
    assert np.median(np.abs(coloured - gt)[inner]) < 0.2
    assert np.median(np.abs(match(gl, gr, **kw) - gt)[inner]) > 1.0
    # a method that does not use colour matches the gray views whatever colour it is given
    np.testing.assert_array_equal(match(gl, gr, method="bm", cost="sad", ndisp=16, colour=(left, right)),
                                  match(gl, gr, method="bm", cost="sad", ndisp=16))  # fmt: skip
    with pytest.raises(ValueError, match="colour left must be"):
        match(gl, gr, colour=(left[:, :, :2], right), **kw)


def test_the_cli_gives_colour_views_to_a_method_that_uses_colour(tmp_path):
    from stereomatch import cli, io

    left, right, gt = isoluminant_pair()
    for name, v in (("l.png", left), ("r.png", right)):
        io.write_png(tmp_path / name, np.clip(np.round(v), 0, 255).astype(np.uint8))
    out = tmp_path / "d.pfm"
    args = ["match", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "--ndisp", "16", "-o", str(out)]
    assert cli.main([*args, "--method", "patchmatch", "--cost", "native"]) == 0
    assert np.median(np.abs(io.read_pfm(out) - gt)[8:-8, 20:-8]) < 0.2


# ---------------------------------------------------------------------------------------------
# Both views searched together: view propagation
# ---------------------------------------------------------------------------------------------
def _both(left, right, **kw):
    options = {k: o.default for k, o in patchmatch.OPTIONS.items()} | kw
    return patchmatch.match_patchmatch_both(left, right, cost=None, ndisp=16, **options)


def test_without_view_propagation_both_maps_are_two_separate_runs_bit_for_bit():
    left, right, _ = slanted_pair(40, 60)
    kw = dict(iterations=2, view_propagation=False)
    dl, dr = _both(left, right, **kw)
    options = {k: o.default for k, o in patchmatch.OPTIONS.items()} | kw
    alone = patchmatch.match_patchmatch(left, right, cost=None, ndisp=16, **options)
    mirrored = patchmatch.match_patchmatch(np.fliplr(right).copy(), np.fliplr(left).copy(), cost=None, ndisp=16,
                                           **options)  # fmt: skip
    np.testing.assert_array_equal(dl, alone)
    np.testing.assert_array_equal(dr, np.fliplr(mirrored))


def test_a_plane_in_the_other_view_is_the_same_surface_and_the_map_is_its_own_inverse():
    w, y = 90, 7.0
    a, b, c = 0.04, 0.03, 4.0  # left frame: d = a x + b y + c, matching right pixel x - d
    a2, b2, c2 = patchmatch._other_view(a, b, c, w)
    for x in (10.0, 45.5, 80.0):
        d = a * x + b * y + c
        xm = w - 1 - (x - d)  # the matched right pixel in the mirrored frame
        assert abs(a2 * xm + b2 * y + c2 - d) < 1e-12  # the same disparity at the same point
    np.testing.assert_allclose(patchmatch._other_view(a2, b2, c2, w), (a, b, c), rtol=0, atol=1e-12)
    assert np.isnan(patchmatch._other_view(1.0, 0.0, 3.0, w)[0])  # a plane that folds the other view


def test_view_propagation_hands_the_true_plane_to_the_pixels_it_matches():
    left, right, _ = slanted_pair(30, 60)
    h, w = left.shape
    view = patchmatch._View(left, right, None, 10.0)
    r, args = 5, (2, 0.9, 10.0, 2.0, 15.0)
    view.planes[:] = (0.0, 0.0, 1.0)  # a wrong fronto-parallel plane everywhere
    for y in range(h):
        for x in range(w):
            view.costs[y, x] = patchmatch._plane_cost(*view.images, x, y, 0.0, 0.0, 1.0, r, *args)
    # the true left plane d = 0.04 x + 0.03 y + 4 as the right view holds it (its mirrored frame)
    truth = np.empty((h, w, 3))
    truth[:] = patchmatch._other_view(0.04, 0.03, 4.0, w)
    before = view.costs.copy()
    patchmatch._view_propagate(*view.images, view.planes, view.costs, truth, r, *args, patchmatch.MAX_SLANT)
    assert np.all(view.costs <= before)  # a plane is kept only where it costs less
    took = np.all(np.abs(view.planes - (0.04, 0.03, 4.0)) < 1e-12, axis=2)
    assert took[6:-6, 20:-6].mean() > 0.95  # nearly every inner pixel is matched by a right pixel
    assert np.all(took | np.all(view.planes == (0.0, 0.0, 1.0), axis=2))  # nothing else arrives


def test_view_propagation_recovers_the_slanted_plane_and_agrees_across_views():
    left, right, gt = slanted_pair()
    inner = np.s_[8:-8, 20:-8]
    dl, dr = _both(left, right, iterations=3)
    err = np.abs(dl - gt)[inner]
    assert np.median(err) < 0.1 and np.mean(err > 0.5) < 0.02, (np.median(err), np.mean(err > 0.5))
    # the chain runs it: both maps from one search, the check labels its failures, the map is dense
    d = match(left, right, method="patchmatch", cost="native", ndisp=16, iterations=3)
    assert not np.isnan(d).any()
    assert np.median(np.abs(d - gt)[inner]) < 0.1


# ---------------------------------------------------------------------------------------------
# Support weights in CIELab
# ---------------------------------------------------------------------------------------------
def test_lab_weights_are_the_cielab_distance_against_a_direct_computation():
    from skimage.color import rgb2lab

    rng = np.random.default_rng(4)
    rgb = rng.uniform(0, 255, (5, 7, 3))
    lab = patchmatch.lab_view(rgb)
    np.testing.assert_allclose(lab, rgb2lab(rgb / 255.0), rtol=0, atol=1e-12)
    assert np.allclose(patchmatch.lab_view(np.full((1, 1, 3), 255.0)), [100.0, 0.0, 0.0], atol=0.01)  # white
    gray = rgb.mean(axis=2)[:, :, None]
    far = gray + 1000.0  # every sample's intensity term saturates: rho = tau_col (alpha 0)
    g = np.zeros(gray.shape[:2])
    gamma, tau = 7.0, 10.0
    lut = np.exp(-np.arange(256) / gamma)
    x, y = 3, 2
    m = patchmatch._plane_cost(gray, g, far, g, lab, True, lut, x, y, 0.0, 0.0, 0.0, 1, 1, 0.0, tau, 2.0, 4.0)
    want = 0.0
    for yy in range(y - 1, y + 2):
        for xx in range(x - 1, x + 2):
            delta_e = np.sqrt(((lab[y, x] - lab[yy, xx]) ** 2).sum())
            want += np.exp(-min(255, int(delta_e + 0.5)) / gamma) * tau
    assert m == pytest.approx(want, rel=1e-12)
    # the default compares the views' mean channel difference
    m_rgb = patchmatch._plane_cost(gray, g, far, g, rgb, False, lut, x, y, 0.0, 0.0, 0.0, 1, 1, 0.0, tau, 2.0, 4.0)
    want_rgb = sum(np.exp(-min(255, int(np.abs(rgb[y, x] - rgb[yy, xx]).mean() + 0.5)) / gamma) * tau
                   for yy in range(y - 1, y + 2) for xx in range(x - 1, x + 2))  # fmt: skip
    assert m_rgb == pytest.approx(want_rgb, rel=1e-12) and m_rgb != pytest.approx(m)


def test_lab_weights_need_the_colour_views_and_change_the_map():
    left, right, _ = slanted_pair(40, 60)
    kw = dict(method="patchmatch", cost="native", ndisp=16, refine=[], iterations=2)
    with pytest.raises(ValueError, match="lab option needs the colour views"):
        match(left, right, lab=True, **kw)
    colour = tuple(np.repeat(v[:, :, None], 3, axis=2) * np.array([1.0, 0.8, 0.6]) for v in (left, right))
    a = match(left, right, colour=colour, **kw)
    b = match(left, right, colour=colour, lab=True, **kw)
    assert not np.array_equal(a, b)
