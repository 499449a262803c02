"""SGM: one path against brute force, the kernels against the numpy reference, options, accuracy."""

import itertools

import numpy as np
import pytest
from helpers import scene, scores

from stereomatch import match
from stereomatch.methods import semiglobal, sgm


def test_one_path_is_the_exact_scanline_minimum(rng):
    """L_r(x, d) + the minima subtracted along the way = the minimum over all label sequences
    ending in d of  sum C + P1 [|step| = 1] + P2 [|step| > 1]  (brute force over D^(x+1))."""
    W, D, p1, p2 = 5, 4, 3, 7
    C = rng.integers(0, 20, (1, W, D)).astype(np.uint16)
    img = np.zeros((1, W), np.float32)
    L = sgm.aggregate_path_reference(C, img, 1, 0, p1, p2, 1.0, False)[0]
    back = sgm.aggregate_path_reference(C, img, -1, 0, p1, p2, 1.0, False)[0]
    junk = np.full(C.shape, 999, np.uint16)  # the horizontal pair writes its sums, whatever S held
    sgm._aggregate_row_pair(C, junk, img, np.int32(p1), np.int32(p2), np.float32(1.0), False)
    np.testing.assert_array_equal(junk[0], L + back)  # compiled kernel = reference
    offset = 0
    for x in range(W):
        best = {d: np.inf for d in range(D)}
        for seq in itertools.product(range(D), repeat=x + 1):
            e = sum(int(C[0, i, seq[i]]) for i in range(x + 1))
            for i in range(1, x + 1):
                step = abs(seq[i] - seq[i - 1])
                e += 0 if step == 0 else (p1 if step == 1 else p2)
            best[seq[-1]] = min(best[seq[-1]], e)
        if x:
            offset += int(L[x - 1].min())
        np.testing.assert_array_equal(L[x] + offset, [best[d] for d in range(D)])


@pytest.mark.parametrize("paths", [4, 8, 16])
@pytest.mark.parametrize("adapt", [False, True])
def test_kernels_match_the_reference(rng, paths, adapt):
    left, right, *_, nd = scene("occlusion", w=40, h=24, ndisp=8)
    from stereomatch.registry import bind_cost

    cost = bind_cost("census", {})
    kw = dict(cost=cost, ndisp=nd, paths=paths, P1=None, P2=None, p2_adapt=adapt, p2_gamma=16.0, window=None)
    S, _ = sgm.sgm_volume(left, right, **kw)
    R, _ = sgm.sgm_volume(left, right, reference=True, **kw)
    np.testing.assert_array_equal(S.astype(np.int64), R)


@pytest.mark.parametrize("block", [1, 3, 40])
def test_vertical_paths_do_not_depend_on_the_column_blocks(rng, block):
    """Each thread sweeps its own block of columns: any blocking gives the reference's L."""
    C = rng.integers(0, 50, (9, 40, 6)).astype(np.uint16)
    img = rng.random((9, 40)).astype(np.float32) * 255
    for dy in (1, -1):
        S = np.zeros(C.shape, np.uint32)
        sgm._aggregate_columns(C, S, img, dy, np.int32(3), np.int32(20), np.float32(8), True, block)
        np.testing.assert_array_equal(S, sgm.aggregate_path_reference(C, img, 0, dy, 3, 20, 8.0, True))


def test_sgm_accuracy_and_postprocessing():
    d, plain = scores("occlusion", "sgm", "census", refine=[])
    _, post = scores("occlusion", "sgm", "census")
    assert plain["bad1_nonocc"] < 5 and post["bad1_nonocc"] <= plain["bad1_nonocc"] + 0.5
    assert post["density_all"] == 100  # holes filled
    _, holes = scores("occlusion", "sgm", "census", refine=["lr_check"])
    assert 80 < holes["density_all"] < 100  # the check removes the occlusions and little else


def test_aggregation_is_sgms_ingredient():
    """Without the path penalties SGM is the pixelwise census WTA; with them it is far better."""
    _, flat = scores("lowtexture", "sgm", "census", P1=0.0, P2=0.0, refine=[])
    _, smooth = scores("lowtexture", "sgm", "census", refine=[])
    assert smooth["bad1_nonocc"] < flat["bad1_nonocc"] / 2, (smooth["bad1_nonocc"], flat["bad1_nonocc"])


def test_sgm_option_errors():
    img = np.random.default_rng(0).uniform(0, 255, (30, 40))
    with pytest.raises(ValueError, match=r"options.sgm.P2=1.0: must be >= P1=2.0"):
        match(img, img, method="sgm", cost="census", ndisp=4, P1=2.0, P2=1.0)
    with pytest.raises(ValueError, match="options.sgm.paths=6: must be 4, 8 or 16"):
        match(img, img, method="sgm", cost="census", ndisp=4, paths=6)
    with pytest.raises(MemoryError, match="sgm on 40x30 with ndisp 4 needs"):
        match(img, img, method="sgm", cost="census", ndisp=4, memory_budget=100)


def _bound(cost, **params):
    from stereomatch.registry import bind_cost

    return bind_cost(cost, params)


def test_right_map_from_S_is_a_brute_force_right_view_evaluation(rng):
    """d_R(x) = argmin_d S(x + d, d), checked pixel by pixel against the volume itself."""
    right = rng.uniform(0, 255, (12, 30))
    left = np.roll(right, 3, axis=1) + rng.normal(0, 8, right.shape)
    kw = dict(cost=_bound("sad"), ndisp=6, paths=4, P1=None, P2=None, p2_adapt=True, p2_gamma=16.0, window=None)
    S, _ = sgm.sgm_volume(left, right, **kw)
    _, right_map = sgm.match_sgm_both(left, right, **kw, p1_rel=None, p2_rel=None, subpixel=False,
                                      memory_budget=None, reference=False)  # fmt: skip
    h, w, D = S.shape
    for y in range(h):
        for xr in range(w):
            ds = [d for d in range(D) if xr + d < w]  # the left pixels that see right pixel xr
            best = min(ds, key=lambda d: (S[y, xr + d, d], d))
            assert right_map[y, xr] == best, (y, xr)


@pytest.mark.parametrize("dtype", [np.uint16, np.uint32, np.float32])
def test_volume_selection_on_ties_takes_the_first_minimum_for_both_views(rng, dtype):
    """disparity.volume_winners on a volume of few levels (ties everywhere): the left winner and
    the right map ``argmin_d S(xr + d, d)`` are the first of equal minima, as brute force finds."""
    from stereomatch.disparity import volume_winners

    S = rng.integers(0, 3, (5, 23, 7)).astype(dtype)
    best, c_prev, c_best, c_next, right_map = volume_winners(S, True)
    h, w, D = S.shape
    for y in range(h):
        for x in range(w):
            assert best[y, x] == int(np.argmin(S[y, x])) and c_best[y, x] == S[y, x].min()
            ds = [d for d in range(D) if x + d < w]
            assert right_map[y, x] == min(ds, key=lambda d: (S[y, x + d, d], d)), (y, x)


@pytest.mark.parametrize("dtype, top", [(np.uint8, 255), (np.uint16, 2), (np.uint16, 65535), (np.uint32, 4294967295)])
def test_keyed_volume_selection_equals_the_compare_and_branch_scan(rng, dtype, top):
    """The branch-free selection of integer volumes (keys S << 16 | d in 32 bits for 16-bit
    sums, S << 32 | d in 64 bits else) gives the scan's five maps exactly, at the dtype's
    extremes too; 16-bit sums give the same maps with either key."""
    from stereomatch.disparity import _winners_keyed, _winners_scan, volume_winners

    S = rng.integers(0, top, (6, 61, 19), endpoint=True, dtype=np.uint64).astype(dtype)
    S[0] = top  # a row of maxima: every candidate ties
    for want_right in (False, True):
        expected = _winners_scan(S, want_right)
        for a, b in zip(volume_winners(S, want_right), expected):
            np.testing.assert_array_equal(a, b)
        wide = _winners_keyed(S.astype(np.uint32), want_right)  # the 64-bit keys
        for a, b in zip(wide, expected):
            np.testing.assert_array_equal(a, b)


def test_without_the_lr_check_no_right_map_is_computed(monkeypatch):
    from stereomatch import disparity

    calls = []
    real = disparity.volume_winners
    monkeypatch.setattr(disparity, "volume_winners", lambda S, want: calls.append(want) or real(S, want))
    left, right, *_ = scene("slanted")
    match(left, right, method="sgm", cost="sad", ndisp=24, refine=["fill", "median"])
    match(left, right, method="sgm", cost="sad", ndisp=24)  # default: the refinement starts with lr_check
    assert calls == [False, True]


def test_uint32_sums_for_a_continuous_cost_uint16_for_census(rng):
    """A continuous cost is quantised at the finest uint16 step, so its path sums need uint32; they
    equal the int64 reference, and the memory model counts the 2 extra bytes. Census (integer)
    keeps exact uint16 sums."""
    right = rng.uniform(0, 255, (10, 24))
    left = np.roll(right, 2, axis=1)
    for name, dtype in (("sad", np.uint32), ("ncc", np.uint32), ("census", np.uint16)):
        cost = _bound(name)
        kw = dict(cost=cost, ndisp=5, paths=8, P1=None, P2=None, p2_adapt=True, p2_gamma=16.0, window=None)
        S, _ = sgm.sgm_volume(left, right, **kw)
        ref, _ = sgm.sgm_volume(left, right, **kw, reference=True)
        assert S.dtype == dtype and np.array_equal(S.astype(np.int64), ref), name
    assert sgm.memory_needed(10, 24, 5, 4) - sgm.memory_needed(10, 24, 5, 2) == 2 * 10 * 24 * 5


def test_continuous_costs_do_not_tie_in_the_quantisation(rng):
    """NCC's best matches sit near 0: its quantised winners must be the float ones."""
    from stereomatch.costs import cost_volume

    right = np.asarray(__import__("cv2").GaussianBlur(rng.uniform(0, 255, (30, 60)), (0, 0), 1.5))
    left = np.roll(right, 3, axis=1)
    cost = _bound("ncc")
    levels, _ = sgm.quantisation(cost, 0.3, 8)
    C, _ = semiglobal.quantised_volume(left, right, 8, cost, 5, levels)
    V = cost_volume(left, right, 8, "ncc", windows=(5,))
    assert (np.argmin(C, axis=2) == np.argmin(V, axis=0)).mean() > 0.99


def test_penalties_follow_the_census_window():
    """The census range is its bits, so P1 and P2 (1/3 and 8/3 of it by default) are 8 and 64 at
    5 x 5 and double at 7 x 7."""
    p5 = sgm.penalties(_bound("census", census_window=(5, 5)), None, None, None, None)
    p7 = sgm.penalties(_bound("census", census_window=(7, 7)), None, None, None, None)
    assert p5 == pytest.approx((8.0, 64.0), rel=1e-5) and p7 == pytest.approx((16.0, 128.0), rel=1e-5)
