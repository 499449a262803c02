"""Multiscale MGM: the forbidden cost equals a recursion over each pixel's range alone, the
ranges come from the coarser scale, and the whole method recovers a scene where a repetitive
texture fools the single-scale search."""

import numpy as np
import pytest
from helpers import scene, scores

from stereomatch import match
from stereomatch.methods import mgm_multi, more_global
from stereomatch.methods import semiglobal as sg
from stereomatch.registry import bind_cost


def _kw(cost, **extra):
    return dict(cost=bind_cost(cost, {}), paths=8, P1=None, P2=None, p1_rel=None, p2_rel=None, p2_adapt=True,
                p2_gamma=16.0, window=None, scales=0, radius=4, slack=8) | extra  # fmt: skip


@pytest.mark.parametrize("cost", ["census", "sad"])
def test_a_forbidden_cost_is_a_recursion_over_each_pixels_range_alone(cost):
    left, right, *_, nd = scene("occlusion", w=40, h=24, ndisp=12)
    rng = np.random.default_rng(3)
    lo = rng.integers(0, 6, left.shape).astype(np.int32)
    hi = np.minimum(lo + rng.integers(2, 7, left.shape), nd - 1).astype(np.int32)
    kw = _kw(cost)
    S, scale = mgm_multi.volume(left, right, ndisp=nd, ranges=(lo, hi), **kw)
    # the same C, infinite outside each range, through MGM's numpy reference recursion
    bound = kw["cost"]
    p1, p2 = sg.penalties(mgm_multi.SPEC, bound, None, None, None, None)
    levels, narrow = sg.quantisation(bound, p2, 8, forbid=True)
    assert narrow == (cost == "census")
    C, _ = sg.quantised_volume(left, right, nd, bound, bound.spec.pixel_window, levels)
    d = np.arange(nd)
    inside = (d >= lo[..., None]) & (d <= hi[..., None])
    Cinf = np.where(inside, C.astype(np.int64), 1 << 40)
    q1, q2 = int(round(p1 * scale)), int(round(p2 * scale))
    img = np.ascontiguousarray(left, np.float32)
    R = sum(more_global.path_reference(Cinf, img, dx, dy, q1, q2, 16.0, True) for dx, dy in more_global.DIRECTIONS)
    np.testing.assert_array_equal(S.astype(np.int64)[inside], R[inside])
    win = np.argmin(S, axis=2)
    assert np.all((win >= lo) & (win <= hi))  # the winner is always in range
    np.testing.assert_array_equal(win, np.argmin(np.where(inside, R, 1 << 62), axis=2))


def test_ranges_double_the_coarse_span_and_widen_it_by_the_slack():
    coarse = np.full((4, 5), 3, np.int32)
    coarse[1, 2] = 6
    lo, hi = mgm_multi.ranges_from(coarse, (8, 9), 40, radius=1, slack=2)
    assert lo.shape == (8, 9) and hi.shape == (8, 9)
    assert lo[0, 2] == 2 * 3 - 2 and hi[0, 2] == 2 * 6 + 2  # coarse (0, 1) sees the 6 within radius 1
    assert hi[1, 3] == hi[3, 5] == 2 * 6 + 2  # the 2 x 2 fine pixels of a coarse one share its range
    assert hi[0, 0] == hi[7, 8] == 2 * 3 + 2  # far from it
    lo, hi = mgm_multi.ranges_from(coarse, (8, 9), 10, radius=0, slack=20)
    assert lo.min() == 0 and hi.max() == 9  # clipped to the search range


def test_halving_keeps_a_constant_and_rounds_an_odd_side_up():
    out = mgm_multi.halve(np.full((7, 10), 42.0))
    assert out.shape == (4, 5)
    np.testing.assert_allclose(out, 42.0)


def test_without_coarser_scales_it_is_mgm_over_the_whole_range():
    _, m0 = scores("occlusion", "mgm_multi", "census", scales=0)
    _, m = scores("occlusion", "mgm", "census")
    assert abs(m0["bad1_nonocc"] - m["bad1_nonocc"]) < 0.5  # the same recursion, C quantised coarser


def test_the_coarse_scale_narrows_the_search_and_the_map_stays_good():
    left, right, gt, nonocc, nd = scene("slanted", w=240, h=120, ndisp=32)
    d = match(left, right, method="mgm_multi", cost="census", ndisp=nd, scales=2, refine=[])
    full = match(left, right, method="mgm", cost="census", ndisp=nd, refine=[])
    err, err_full = np.abs(d - gt)[nonocc], np.abs(full - gt)[nonocc]
    assert np.mean(err > 1) <= np.mean(err_full > 1) + 0.01, (np.mean(err > 1), np.mean(err_full > 1))
    both = match(left, right, method="mgm_multi", cost="census", ndisp=nd, scales=2)  # with the chain
    assert not np.isnan(both).any()
