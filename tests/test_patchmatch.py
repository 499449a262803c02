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
    img = np.zeros((5, 9))
    g = np.zeros_like(img)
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
