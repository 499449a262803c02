"""stereomatch.confidence: the peak ratio, the product and sparsification, by hand and on
generated pairs whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import scene

from stereomatch import match_result
from stereomatch.confidence import DENSITIES, combined, peak_ratio, sparsification


def _slices(vol):
    return ((d, vol[d]) for d in range(vol.shape[0]))


def test_peak_ratio_by_hand():
    # three pixels, five disparities (d down the first axis)
    vol = np.array([[5, 0, 4], [1, 3, 4], [2, 3, 4], [6, 3, 4], [9, 3, 4]], np.float32).reshape(5, 1, 3)
    disp = np.array([[1.0, 3.0, 2.0]], np.float32)
    r = peak_ratio(_slices(vol), disp)
    # pixel 0: c(1) = 1, best beyond d 0..2 is c(3) = 6; pixel 1: d = 0 costs less than the choice;
    # pixel 2: a flat curve is as ambiguous as can be
    np.testing.assert_allclose(r, [[1 - 1 / 6, 0.0, 0.0]], rtol=1e-6)
    # the cost's floor: ratios are of c - lo
    np.testing.assert_allclose(peak_ratio(_slices(vol - 1), disp, lo=-1.0), r, rtol=1e-6)
    holes = np.array([[np.nan, np.inf, 2.4]], np.float32)  # invalid pixels: 0; 2.4 rounds to 2
    np.testing.assert_allclose(peak_ratio(_slices(vol), holes), [[0.0, 0.0, 0.0]])


def test_peak_ratio_is_zero_on_a_textureless_half_and_high_on_texture():
    rng = np.random.default_rng(3)
    right = rng.uniform(0, 255, (40, 80))
    right[:, 40:] = 128.0  # no texture: every disparity matches equally
    left = np.roll(right, 4, axis=1)
    r = match_result(left, right, method="bm", cost="sad", ndisp=12, confidence=True)
    pk = r.confidence_parts["pkrn"]
    assert pk[:, 50:].max() == 0.0
    assert np.median(pk[:, 12:36]) > 0.9
    np.testing.assert_array_equal(r.confidence, combined(r.confidence_parts["lr"], pk))


def test_sparsification_by_hand_and_its_bounds():
    err = np.array([[0.0, 1.0, 0.0, 1.0]])
    good = sparsification(err, np.array([[4.0, 1.0, 3.0, 2.0]]), densities=(0.25, 0.5, 0.75, 1.0))
    assert good["curve"] == good["oracle"] == [0.0, 0.0, 1 / 3, 0.5]
    bad = sparsification(err, np.array([[1.0, 4.0, 2.0, 3.0]]), densities=(0.25, 0.5, 0.75, 1.0))
    assert bad["curve"] == [1.0, 1.0, 2 / 3, 0.5] and bad["auc"] > good["auc"] == good["oracle_auc"]
    ties = sparsification(err, np.zeros((1, 4)), densities=(0.5, 1.0))  # ties: raster order
    assert ties["curve"] == [0.5, 0.5] and ties["n"] == 4
    with pytest.raises(ValueError, match="bool"):
        sparsification(err, err, mask=np.ones((1, 4)))
    with pytest.raises(ValueError, match="no pixel"):
        sparsification(np.full((1, 4), np.nan), err)


def test_confidence_ranks_errors_on_a_generated_scene():
    left, right, gt, nonocc, ndisp = scene("occlusion")
    r = match_result(left, right, method="sgm", cost="census", ndisp=ndisp, confidence=True)
    bad = (np.abs(r.disparity - gt) > 1).astype(float)
    mask = np.isfinite(gt)
    for conf in (r.confidence, r.confidence_parts["lr"], r.confidence_parts["pkrn"]):
        s = sparsification(bad, conf, mask)
        assert s["oracle_auc"] <= s["auc"] < 0.8 * s["curve"][-1]  # well below what random ranking gives
        assert s["densities"] == list(DENSITIES) and s["curve"][-1] == pytest.approx(bad[mask].mean())
