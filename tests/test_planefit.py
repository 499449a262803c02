"""planefit: the robust plane, per-segment replacement of unreliable and textureless pixels, and
the step in a method's chain — against planes known exactly."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import scene

from stereomatch import match_result
from stereomatch.refinement import FILLED_MISMATCH, MISMATCHED, VALID
from stereomatch.refinement.planefit import fit_plane, plane_fit


def test_the_robust_fit_ignores_a_third_of_gross_outliers():
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 50, 300), rng.uniform(0, 40, 300)
    d = 0.1 * x - 0.05 * y + 7 + rng.normal(0, 0.05, 300)
    d[:100] += rng.uniform(5, 20, 100)  # wrong matches
    np.testing.assert_allclose(fit_plane(x, y, d, 1.0), [0.1, -0.05, 7.0], atol=0.02)
    plain, *_ = np.linalg.lstsq(np.column_stack([x, y, np.ones(300)]), d, rcond=None)
    assert abs(plain[2] - 7.0) > 1.0  # least squares alone is pulled away


def _plane_map(h=40, w=60):
    ys, xs = np.mgrid[0:h, 0:w]
    return (0.05 * xs + 0.02 * ys + 6.0).astype(np.float32)


def test_unreliable_pixels_take_their_segments_plane():
    rng = np.random.default_rng(1)
    left = rng.uniform(0, 255, (40, 60))  # textured: only the unreliable pixels change
    truth = _plane_map()
    disp, labels = truth.copy(), np.zeros(truth.shape, np.uint8)
    disp[10:20, 20:30], labels[10:20, 20:30] = np.nan, MISMATCHED
    out, replaced = plane_fit(disp, labels, left, 16, segments_n=4)
    np.testing.assert_allclose(out, truth, atol=1e-3)
    assert (replaced == (labels != VALID)).all()


def test_a_textureless_segment_takes_its_plane_everywhere_and_thin_support_is_left_alone():
    rng = np.random.default_rng(2)
    left = np.full((40, 60), 120.0)
    left[:, 30:] = rng.uniform(0, 255, (40, 30))  # the left half is a blank wall
    truth = _plane_map()
    disp = truth + rng.normal(0, 0.4, truth.shape).astype(np.float32)  # noisy guesses on the wall
    labels = np.zeros(truth.shape, np.uint8)
    out, replaced = plane_fit(disp, labels, left, 16, segments_n=8)  # SLIC cuts the wall into blank segments
    wall = np.s_[:, :30]
    blank = replaced[wall]  # the wall's pixels in segments of no texture (SLIC's boundary wanders a little)
    assert blank.mean() > 0.5
    assert np.abs(out[wall] - truth[wall])[blank].max() < 0.15 < np.abs(disp[wall] - truth[wall])[blank].max()
    assert (out[:, 40:] == disp[:, 40:]).all()  # textured and reliable: untouched
    sparse = np.full(truth.shape, np.nan, np.float32)
    sparse[0, :5] = 6.0  # 5 reliable pixels of a whole segment: below min_support
    lab = np.where(np.isnan(sparse), MISMATCHED, VALID).astype(np.uint8)
    out2, replaced = plane_fit(sparse, lab, np.full((40, 60), 50.0), 16, segments_n=1)
    assert np.isnan(out2[5:]).all() and not replaced.any()


def test_the_step_in_a_methods_chain_keeps_provenance():
    left, right, gt, nonocc, ndisp = scene("slanted")
    r = match_result(left, right, method="sgm", cost="census", ndisp=ndisp,
                     refine=["lr_check", "planefit", "fill", "median"])  # fmt: skip
    assert np.isfinite(r.disparity).all()
    assert set(np.unique(r.validity)) <= {VALID, 4, FILLED_MISMATCH, 6}
    base = match_result(left, right, method="sgm", cost="census", ndisp=ndisp, refine=["lr_check", "fill", "median"])
    err = lambda d: np.mean(np.abs(d - gt)[nonocc])  # noqa: E731
    assert err(r.disparity) <= err(base.disparity) * 1.05  # a slanted scene: planes are no worse


@pytest.mark.parametrize("bad, message", [({"planefit.segments": 0}, "planefit.segments=0"),
                                          ({"planefit.min_support": 2.0}, "planefit.min_support=2.0")])  # fmt: skip
def test_bad_options_are_refused(bad, message):
    left, right, gt, nonocc, ndisp = scene("slanted")
    with pytest.raises(ValueError, match=message):
        match_result(left, right, method="bm", cost="sad", ndisp=ndisp, refine=["planefit"], **bad)
