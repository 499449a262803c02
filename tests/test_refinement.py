"""Refinement steps (lr_check, speckle, fill, subpixel, median) for every method: each against a
hand computation or a plain-numpy reference, and the occlusion/mismatch labels on a generated
pair whose occlusions are known."""

import numpy as np
import pytest
from helpers import scene, scores
from scipy import ndimage

from stereomatch import match
from stereomatch.methods.sgm import match_sgm_both
from stereomatch.refinement import INVALID, MISMATCHED, OCCLUDED, VALID, RefineState, run
from stereomatch.refinement.fill import fill, fill_reference, fill_rows, slopes
from stereomatch.refinement.lr_check import classify, classify_reference
from stereomatch.refinement.median import median
from stereomatch.refinement.speckle import speckles
from stereomatch.refinement.vote import vote, vote_reference
from stereomatch.registry import bind_cost, check_options


def _two_planes(h=20, w=60, back=2, front=6, cols=(20, 30), rows=(5, 15)):
    """Exact left and right maps of a fronto-parallel square (disparity ``front``) before a
    plane (``back``), and the left pixels no right pixel sees (by construction)."""
    left = np.full((h, w), back, np.float32)
    left[rows[0] : rows[1], cols[0] : cols[1]] = front
    right = np.full((h, w), -1.0, np.float32)
    for y in range(h):  # forward warp with a z-buffer: the nearer surface wins
        for x in range(w):
            xr = x - int(left[y, x])
            if xr >= 0:
                right[y, xr] = max(right[y, xr], left[y, x])
    right[right < 0] = back  # seen by the right view only: the background
    occluded = np.zeros((h, w), bool)
    occluded[rows[0] : rows[1], cols[0] - (front - back) : cols[0]] = True  # hidden by the square
    occluded[:, :back] = True  # their match falls outside the right image
    return left, right, occluded


def test_lr_check_labels_known_occlusions_and_a_mismatch():
    left, right, occluded = _two_planes()
    left[2, 40] = 7.0  # a wrong match at a pixel the right view sees
    kind = classify(left, right, 0.5, 16)
    np.testing.assert_array_equal(kind == 1, occluded)
    expected_mismatch = np.zeros_like(occluded)
    expected_mismatch[2, 40] = True
    np.testing.assert_array_equal(kind == 2, expected_mismatch)
    np.testing.assert_array_equal(kind, classify_reference(left, right, 0.5, 16))


def test_lr_check_step_sets_labels_and_invalidates():
    left, right, occluded = _two_planes()
    left[2, 40] = 7.0
    state = RefineState.start(left, None, None, None, 16, lambda: right)
    run(state, ["lr_check"], {"lr_threshold": 0.5})
    assert (state.labels[occluded] == OCCLUDED).all() and state.labels[2, 40] == MISMATCHED
    assert np.isnan(state.disp[occluded]).all() and np.isnan(state.disp[2, 40])
    assert (state.labels[~occluded] != OCCLUDED).all() and np.count_nonzero(state.labels == VALID) == \
        left.size - occluded.sum() - 1  # fmt: skip


def test_classify_matches_reference_on_noisy_maps():
    rng = np.random.default_rng(3)
    left = rng.integers(0, 12, (15, 40)).astype(np.float32)
    right = rng.integers(0, 12, (15, 40)).astype(np.float32)
    left[rng.random(left.shape) < 0.1] = np.nan
    right[rng.random(right.shape) < 0.1] = np.nan
    for t in (0.0, 1.0, 2.5):
        np.testing.assert_array_equal(classify(left, right, t, 12), classify_reference(left, right, t, 12))


def test_sgm_labels_the_generated_scenes_occlusions_as_occluded():
    """SGM's own left and right maps on a generated pair: most of the scene's occluded pixels
    are labelled occluded, and most inconsistent pixels where the scene has no occlusion are
    labelled mismatched rather than occluded."""
    left, right, gt, nonocc, ndisp = scene("occlusion")
    kw = check_options("sgm", {}, cost="census")
    own = {k: kw[k] for k in ("paths", "P1", "P2", "p1_rel", "p2_rel", "p2_adapt", "p2_gamma", "window", "subpixel",
                              "memory_budget", "reference")}  # fmt: skip
    dl, dr = match_sgm_both(left, right, cost=bind_cost("census", kw), ndisp=ndisp, **own)
    kind = classify(dl, dr, 1.0, ndisp)
    occ = np.isfinite(gt) & ~nonocc
    assert occ.sum() > 100
    assert np.mean(kind[occ] == 1) > 0.7
    assert np.mean(kind[nonocc] == 1) < 0.05


def test_fill_occlusions_from_the_background_mismatches_from_the_median():
    d = np.full((7, 7), np.nan, np.float32)
    d[3, :] = [1, 8, np.nan, np.nan, np.nan, 5, 9]
    d[:, 3] = [2, 4, np.nan, np.nan, np.nan, 6, 3]
    labels = np.where(np.isnan(d), MISMATCHED, VALID).astype(np.uint8)
    labels[3, 3] = OCCLUDED
    out = fill(d, labels, directions=8)
    # (3, 3): 4 axis walks find 8, 5, 4, 6 (the diagonals leave the image without a valid pixel)
    assert out[3, 3] == 5.0  # second-lowest of {4, 5, 6, 8}
    labels[3, 3] = MISMATCHED
    assert fill(d, labels, directions=8)[3, 3] == 5.5  # median of {4, 5, 6, 8}
    rng = np.random.default_rng(5)
    m = rng.uniform(0, 20, (25, 31)).astype(np.float32)
    m[rng.random(m.shape) < 0.4] = np.nan
    lab = rng.choice([OCCLUDED, MISMATCHED, INVALID], m.shape).astype(np.uint8)
    lab[~np.isnan(m)] = VALID
    for n in (8, 16):
        np.testing.assert_array_equal(fill(m, lab, n), fill_reference(m, lab, n))
    assert not np.isnan(fill(m, lab, 16)).any()


def test_slant_fill_continues_a_slanted_background_behind_an_occluder_as_its_plane():
    ys, xs = np.mgrid[0:40, 0:60].astype(np.float32)
    plane = 0.25 * xs + 0.1 * ys + 3.0  # the background
    d = plane.copy()
    d[10:30, 25:40] = 30.0  # a fronto-parallel occluder in front of it
    d[10:30, 17:25] = np.nan  # the background it hides from the right view
    d[20, 45:48] = np.nan  # and a small mismatch on the background
    labels = np.where(np.isnan(d), MISMATCHED, VALID).astype(np.uint8)
    labels[10:30, 17:25] = OCCLUDED
    occ, mis = np.s_[10:30, 17:25], np.s_[20, 45:48]
    g = slopes(d)
    np.testing.assert_allclose(g[2:8, 2:15], np.broadcast_to([0.25, 0.1], (6, 13, 2)), atol=1e-5)
    assert np.all(g[12:28, 27:38] == 0)  # the flat occluder
    out = fill(d, labels, 16, slant=True)
    np.testing.assert_allclose(out[occ], plane[occ], atol=1e-3)  # exactly its plane
    np.testing.assert_allclose(out[mis], plane[mis], atol=1e-3)
    copied = fill(d, labels, 16)
    assert np.abs(copied[occ] - plane[occ]).max() > 1.0  # a copied value errs by slope x distance
    np.testing.assert_array_equal(copied, fill(d, labels, 16, slant=False))
    # through match: the step's option, refused where it means nothing
    with pytest.raises(ValueError, match="fill.slant"):
        match(np.zeros((20, 30)), np.zeros((20, 30)), method="sgm", cost="census", ndisp=8,
              **{"fill.directions": 0, "fill.slant": True})  # fmt: skip


def test_row_fill_takes_the_smaller_neighbour_and_median_keeps_holes():
    d = np.array([[np.nan, 4.0, np.nan, np.nan, 9.0, np.nan]], np.float32)
    np.testing.assert_array_equal(fill_rows(d), [[4, 4, 4, 4, 9, 9]])
    m = median(np.array([[1, 1, 9, 1, 1]] * 3, np.float32), 3)
    assert m[1, 2] == 1
    assert np.isnan(median(np.full((3, 3), np.nan, np.float32), 3)).all()


def test_speckle_removes_small_regions_only():
    d = np.full((20, 20), 2.0, np.float32)
    d[5:8, 5:8] = 9.0  # 9 pixels
    d[12:18, 10:16] = 12.0  # 36 pixels
    d[0, 0] = np.nan
    small = speckles(d, 10, 1.0)
    assert small.sum() == 9 and small[5:8, 5:8].all()
    assert speckles(d, 36, 1.0).sum() == 45 and not speckles(d, 8, 1.0).any()
    state = RefineState.start(d, None, None, None, 16, None)
    run(state, ["speckle", "fill"], {"speckle_size": 10, "speckle_range": 1.0, "fill_directions": 16})
    assert (state.disp[5:8, 5:8] == 2.0).all() and state.disp[14, 12] == 12.0  # removed, then filled


def test_subpixel_step_recovers_a_fractional_shift():
    rng = np.random.default_rng(1)
    right = ndimage.gaussian_filter(rng.normal(0, 1, (30, 90)), 2.0)  # smooth: linear interpolation is exact enough
    right = 255 * (right - right.min()) / np.ptp(right)
    xs = np.arange(90)
    left = np.stack([np.interp(xs - 4.3, xs, row) for row in right])
    plain = match(left, right, method="bm", cost="mse", ndisp=10, window=5)
    assert np.median(plain[:, 15:-5]) == 4.0
    refined = match(left, right, method="bm", cost="mse", ndisp=10, window=5, refine=["subpixel"])
    assert abs(np.median(refined[:, 15:-5]) - 4.3) < 0.05  # a squared difference is a parabola near its minimum
    refined = match(left, right, method="bm", cost="sad", ndisp=10, window=5, refine=["subpixel"])
    assert 4.05 < np.median(refined[:, 15:-5]) < 4.3  # SAD's V is pulled towards the integer (pixel locking)


@pytest.mark.parametrize("method", ["bm", "bp"])
def test_lr_check_works_for_any_method(method):
    """Methods without their own right map are run on the mirrored pair; the check removes
    mostly wrong pixels (the occlusions), so the remaining ones are more accurate."""
    kw = {"window": 9} if method == "bm" else {}  # a 27-px window fattens this small scene's edges
    d0, plain = scores("occlusion", method, "sad", **kw)
    d1, checked = scores("occlusion", method, "sad", refine=["lr_check"], **kw)
    assert 75 < checked["density_all"] < 100
    assert checked["bad1_all"] - (100 - checked["density_all"]) < plain["bad1_all"]  # among valid pixels
    _, filled = scores("occlusion", method, "sad", refine=["lr_check", "fill", "median"], **kw)
    assert filled["density_all"] == 100 and filled["bad1_nonocc"] <= plain["bad1_nonocc"] + 1


def test_bp_composes_with_sgms_whole_chain():
    """A config line composes an optimiser with another method's refinement chain: BP with SGM's
    chain (its right map from the mirrored pair) is dense, labels what it filled, and is no worse
    than BP alone on the generated occlusion scene."""
    from stereomatch import match_result, metrics

    left, right, gt, nonocc, nd = scene("occlusion")
    chain = list(check_options("sgm", {})["refine"])
    plain = match(left, right, method="bp", cost="census", ndisp=nd)
    res = match_result(left, right, method="bp", cost="census", ndisp=nd, refine=chain)
    e0, e1 = metrics.evaluate(plain, gt, nonocc), metrics.evaluate(res.disparity, gt, nonocc)
    assert e1["density_all"] == 100 and (res.validity >= 4).any() and res.right is not None
    assert e1["bad2_nonocc"] <= e0["bad2_nonocc"] + 0.5


def test_paper_methods_refine_nothing_by_default_and_semi_global_ones_do():
    assert check_options("bp", {})["refine"] == ()
    assert check_options("sgm", {})["refine"] == ("lr_check", "speckle", "vote", "fill", "median")
    assert check_options("mgm", {})["refine"] == ("lr_check", "speckle", "vote", "fill", "median")


@pytest.mark.parametrize(
    "opts, message",
    [
        ({"refine": ["lr_check", "smooth"]}, r"options.sgm.refine=\['lr_check', 'smooth'\]: unknown step 'smooth'; "
                                             r"steps: \['lr_check'"),
        ({"refine": ["fill", "fill"]}, "a step is listed twice"),
        ({"refine": "fill", "fill_directions": 4}, "options.sgm.fill.directions=4: must be 0"),
        ({"refine": ["median"], "median_size": 4}, "options.sgm.median.size=4: must be 3 or 5"),
        ({"lr_threshold": -1}, "options.sgm.lr_check.threshold=-1"),
        ({"speckle_size": -5}, "options.sgm.speckle.size=-5"),
        ({"vote_arm": 0}, "options.sgm.vote.arm=0"),
    ],
)  # fmt: skip
def test_bad_refinement_options_name_the_option(opts, message):
    with pytest.raises(ValueError, match=message):
        check_options("sgm", opts, cost="census")
    img = np.random.default_rng(0).uniform(0, 255, (30, 40))
    with pytest.raises(ValueError, match=message):
        match(img, img, method="sgm", cost="census", ndisp=4, **opts)


def test_an_arm_longer_than_the_image_is_refused_once_the_size_is_known():
    img = np.random.default_rng(0).uniform(0, 255, (30, 40))
    check_options("sgm", {"vote_arm": 45}, cost="census")  # no size yet: nothing to compare with
    with pytest.raises(ValueError, match="options.sgm.vote.arm=45: arm longer than the 40x30 image"):
        match(img, img, method="sgm", cost="census", ndisp=4, vote_arm=45)


def test_opencv_references_have_invalid_holes():
    d, bm = scores("slanted", "opencv_bm", "native")
    assert np.isnan(d).any() and bm["density_all"] < 100
    _, sg = scores("slanted", "opencv_sgbm", "native", mode="3way")
    assert sg["bad1_nonocc"] < (100 - sg["density_nonocc"]) + 5  # errors are almost all holes
    img = np.random.default_rng(0).uniform(0, 255, (30, 40))
    with pytest.raises(ValueError, match="options.opencv_sgbm.mode='fast'"):
        match(img, img, method="opencv_sgbm", cost="native", ndisp=4, mode="fast")
    with pytest.raises(ValueError, match="options.opencv_bm.block=3: OpenCV needs an odd block of at least 5"):
        match(img, img, method="opencv_bm", cost="native", ndisp=4, block=3)
    with pytest.raises(ValueError, match="does not run with cost 'sad'"):
        match(img, img, method="opencv_bm", cost="sad", ndisp=4)


def test_region_voting_takes_the_support_regions_majority():
    img = np.zeros((12, 20), np.float32)
    img[:, 10:] = 100  # two colour regions
    d = np.where(img > 0, 7.0, 3.0).astype(np.float32)
    d[2:5, 12:15] = 9.0  # a minority inside the right region
    d[6, 4] = d[6, 15] = np.nan
    out = vote(d, img, 16, intensity=20.0, arm=17, min_votes=20, ratio=0.4, iterations=3)
    assert out[6, 4] == 3.0 and out[6, 15] == 7.0  # each from its own region, never across the edge
    few = vote(d, img, 16, min_votes=10_000)
    assert np.isnan(few[6, 4])  # too few votes: left for the fill
    rng = np.random.default_rng(2)
    view = rng.integers(0, 3, (16, 18)).astype(np.float32) * 40
    m = rng.integers(0, 6, (16, 18)).astype(np.float32)
    m[rng.random(m.shape) < 0.5] = np.nan
    for kw in ({}, {"min_votes": 3, "ratio": 0.2, "iterations": 2, "arm": 4}):
        np.testing.assert_array_equal(vote(m, view, 8, **kw), vote_reference(m, view, 8, **kw))


def test_vote_redoes_only_pixels_near_a_new_fill_and_matches_the_reference():
    """Later passes skip pixels no new fill can reach: the map is still the reference's, pass
    for pass, on a map whose holes fill over several passes in places far apart."""
    rng = np.random.default_rng(5)
    view = rng.integers(0, 2, (40, 64)).astype(np.float32) * 30
    m = rng.integers(0, 4, view.shape).astype(np.float32)
    m[rng.random(m.shape) < 0.55] = np.nan
    m[5:15, 40:60] = np.nan  # a big hole that fills from its rim inwards
    for iterations in (1, 2, 5):
        kw = {"min_votes": 2, "ratio": 0.3, "iterations": iterations, "arm": 3}
        np.testing.assert_array_equal(vote(m, view, 4, **kw), vote_reference(m, view, 4, **kw))


def test_vote_rounds_and_clips_votes_as_the_reference_does():
    """Votes are the disparities rounded (half to even, as np.rint) and clipped to [0, ndisp - 1]:
    fractional, exact-half and out-of-range values give the reference's map."""
    rng = np.random.default_rng(11)
    view = rng.integers(0, 2, (24, 30)).astype(np.float32) * 25
    m = rng.choice(np.array([-1.5, -0.5, 0.5, 1.5, 2.5, 2.4, 2.6, 6.5, 7.5, 9.0], np.float32), view.shape)
    m[rng.random(m.shape) < 0.4] = np.nan
    kw = {"min_votes": 3, "ratio": 0.25, "iterations": 3, "arm": 5}
    got = vote(m, view, 8, **kw)
    np.testing.assert_array_equal(got, vote_reference(m, view, 8, **kw))
    assert np.isnan(m).sum() > np.isnan(got).sum()  # something was filled


def test_a_vote_pass_does_not_depend_on_how_its_columns_are_shared():
    """Every share of the parallel loop takes every threads-th column: any count gives the map
    of one share (columns 0, 1, 2, ... in order), widths that do and do not divide included."""
    from stereomatch.refinement.vote import _vote_pass
    from stereomatch.support import arms

    rng = np.random.default_rng(3)
    view = rng.integers(0, 2, (20, 33)).astype(np.float32) * 30
    m = rng.integers(0, 5, view.shape).astype(np.float32)
    m[rng.random(m.shape) < 0.5] = np.nan
    a = arms(view, 20.0, 4)
    one = _vote_pass(m, a, 6, 2, 0.3, None, 1)
    assert np.isnan(m).sum() > np.isnan(one).sum()
    for threads in (2, 3, 7, 33, 40):
        np.testing.assert_array_equal(_vote_pass(m, a, 6, 2, 0.3, None, threads), one)


def test_provenance_survives_every_step():
    """lr_check labels, fill fills: each filled pixel says it was filled and why; a filled pixel
    a later step removes takes the new reason."""
    from stereomatch.refinement import FILLED_MISMATCH, FILLED_OCCLUSION

    left, right, occluded = _two_planes()
    left[2, 40] = 7.0
    state = RefineState.start(left, None, None, None, 16, lambda: right)
    run(state, ["lr_check", "fill"], {"lr_threshold": 0.5, "fill_directions": 16})
    assert not np.isnan(state.disp).any()
    np.testing.assert_array_equal(state.labels == FILLED_OCCLUSION, occluded)
    assert state.labels[2, 40] == FILLED_MISMATCH and np.count_nonzero(state.labels == VALID) == \
        left.size - occluded.sum() - 1  # fmt: skip
    state.invalidate(np.isin(state.labels, (FILLED_OCCLUSION,)), MISMATCHED)
    assert (state.labels[occluded] == MISMATCHED).all() and np.isnan(state.disp[occluded]).all()


def test_label_sync_follows_the_rule_on_every_label(rng):
    """RefineState.sync (one compiled pass): an emptied pixel that had a value (its own or a
    filled one) becomes INVALID, a filled pixel FILLED[reason]; the rest keep their labels."""
    from stereomatch.refinement import FILLED, INVALID, VALID, RefineState

    disp = rng.random((13, 17)).astype(np.float32)
    disp[rng.random(disp.shape) < 0.4] = np.nan
    labels = rng.integers(0, 8, disp.shape).astype(np.uint8)  # every label, INVALID_INPUT too
    want = labels.copy()
    empty = np.isnan(disp)
    want[empty & ((labels == VALID) | (labels >= 4))] = INVALID
    for invalid, filled in FILLED.items():
        want[~empty & (labels == invalid)] = filled
    state = RefineState(disp, labels.copy(), None, None, None, 4, lambda: None)
    state.sync()
    np.testing.assert_array_equal(state.labels, want)
