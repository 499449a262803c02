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
    args = (img, g, img, g, lut, 4, 2)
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
