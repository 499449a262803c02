"""The guided-filter aggregation against its kernel computed from the definition, its edge
preservation, and cost-volume filtering on a generated scene."""

from __future__ import annotations

import numpy as np
from helpers import scene

from stereomatch import match, metrics
from stereomatch.aggregation.guided import guided_filter, guided_weights, prepare


def test_the_box_filter_form_equals_the_kernel_of_the_definition():
    rng = np.random.default_rng(0)
    guide = rng.uniform(0, 255, (18, 20))
    guide[:, 10:] += 80  # an edge
    p = rng.uniform(0, 30, (18, 20))
    r, eps = 2, 6.5
    q = guided_filter(guide, p, r, eps)
    direct = (guided_weights(guide, r, eps) @ p.ravel()).reshape(p.shape)
    inner = np.s_[2 * r : -2 * r, 2 * r : -2 * r]  # every window that holds these pixels is inside the image
    np.testing.assert_allclose(q[inner], direct[inner], rtol=2e-3, atol=2e-3)
    W = guided_weights(guide, r, eps)
    rows = (np.arange(2 * r, 18 - 2 * r)[:, None] * 20 + np.arange(2 * r, 20 - 2 * r)).ravel()
    np.testing.assert_allclose(W[rows].sum(axis=1), 1.0, atol=1e-9)  # the weights sum to one


def test_the_filter_keeps_a_cost_step_at_the_guides_edge_where_a_box_blurs_it():
    guide = np.zeros((30, 40))
    guide[:, 20:] = 200.0
    p = np.where(guide > 0, 10.0, 0.0).astype(np.float32)
    q = prepare(guide, guide, radius=5, eps=6.5)(0, p)
    assert np.abs(q - p).max() < 0.05
    box = np.convolve(p[0], np.ones(11) / 11, mode="same")
    assert np.abs(box[15:25] - p[0, 15:25]).max() > 3  # what a plain window does at the edge
    noisy = p + np.random.default_rng(1).normal(0, 3, p.shape).astype(np.float32)
    out = prepare(guide, guide)(0, noisy)
    assert out.min() >= noisy.min() and out.max() <= noisy.max()  # the slice's range holds


def test_cost_volume_filtering_turns_a_pixel_cost_into_a_map():
    for name in ("occlusion", "lowtexture"):
        left, right, gt, nonocc, ndisp = scene(name)
        filtered = metrics.evaluate(match(left, right, method="cvf", cost="sad", ndisp=ndisp), gt, nonocc)
        plain = match(left, right, method="cvf", cost="sad", ndisp=ndisp, aggregation="none")  # the pixel AD alone
        assert filtered["bad2_nonocc"] < 5.0 < 30.0 < metrics.evaluate(plain, gt, nonocc)["bad2_nonocc"], name
