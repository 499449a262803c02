"""Guided-filter cost aggregation (He, Sun & Tang, ECCV 2010 / TPAMI 2013), the aggregation of
cost-volume filtering (Hosni, Rhemann, Bleyer, Rother & Gelautz, TPAMI 2013).

Each cost slice p is filtered with the left view I as the guide: in every window ω_k of radius
``guided.radius``, q = a_k I + b_k is the least-squares fit of p with a regulariser ``guided.eps``
on a_k,

    a_k = cov_ω(I, p) / (var_ω(I) + eps),   b_k = mean_ω(p) - a_k mean_ω(I),
    q_i = mean_{k ∋ i}(a_k) I_i + mean_{k ∋ i}(b_k),

so the output follows the edges of the guide: the filter's kernel weights
W_ij = 1/|ω|² Σ_{k ∋ i, j} (1 + (I_i - μ_k)(I_j - μ_k) / (σ_k² + eps)) are large only where
i and j lie on the same side of an intensity edge, like bilateral weights, in O(1) per pixel
(box filters) whatever the radius. The weights sum to 1 but can be negative, so a filtered slice
is clipped to the range of the slice it came from (a cost's declared range then still holds).
Edges of the image: the box filters renormalise over the pixels inside (OpenCV's
``BORDER_REFLECT_101`` for the guide and the slice alike).

The guide is the gray left view (the channel mean of a feature stack); He et al.'s colour guide
(a 3 x 3 covariance per window) is left out.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..spec import AggregationSpec, Option

__all__ = ["prepare", "guided_filter", "guided_weights", "SPEC"]


def _box(img: np.ndarray, r: int) -> np.ndarray:
    return cv2.boxFilter(img, -1, (2 * r + 1, 2 * r + 1), normalize=True, borderType=cv2.BORDER_REFLECT_101)


def _guide(left) -> np.ndarray:
    g = np.asarray(left, np.float32)
    return g.mean(axis=0) if g.ndim == 3 else g


def _filter(I, mean_I, denom, p, radius):
    """The guided filter of slice ``p`` from the guide's terms (its window mean and variance +
    eps), unclipped."""
    mean_p = _box(p, radius)
    a = (_box(I * p, radius) - mean_I * mean_p) / denom
    return _box(a, radius) * I + _box(mean_p - a * mean_I, radius)


def _guide_terms(I, radius, eps):
    mean_I = _box(I, radius)
    return mean_I, _box(I * I, radius) - mean_I * mean_I + np.float32(eps)


def prepare(left, right, radius=9, eps=6.5):
    """The aggregation of :class:`~stereomatch.spec.AggregationSpec`: the guide's window means
    and variances once, then ``aggregate(d, C_d)`` per slice (four box filters)."""
    I = np.ascontiguousarray(_guide(left))
    mean_I, denom = _guide_terms(I, radius, eps)

    def aggregate(d, c):
        p = np.asarray(c, np.float32)
        return np.clip(_filter(I, mean_I, denom, p, radius), p.min(), p.max()).astype(np.float32)

    return aggregate


def guided_filter(guide: np.ndarray, p: np.ndarray, radius: int, eps: float) -> np.ndarray:
    """One slice ``p`` (H, W) filtered with ``guide`` (H, W), unclipped: (H, W) float32."""
    I = np.ascontiguousarray(guide, np.float32)
    return _filter(I, *_guide_terms(I, radius, eps), np.ascontiguousarray(p, np.float32), radius)


def guided_weights(guide: np.ndarray, radius: int, eps: float) -> np.ndarray:
    """The filter's kernel ``W`` ((H·W, H·W), row i: the weights of every pixel j in q_i), from
    its definition, window by window (small images only; no border windows: every window lies
    inside the image, so only pixels ``radius`` or more from the border get their full sum)."""
    I = np.asarray(guide, np.float64)
    h, w = I.shape
    n = 2 * radius + 1
    W = np.zeros((h * w, h * w))
    for ky in range(radius, h - radius):
        for kx in range(radius, w - radius):
            win = I[ky - radius : ky + radius + 1, kx - radius : kx + radius + 1]
            mu, var = win.mean(), win.var()
            rows, cols = np.arange(ky - radius, ky + radius + 1), np.arange(kx - radius, kx + radius + 1)
            idx = (rows[:, None] * w + cols).ravel()
            v = win.ravel() - mu
            W[np.ix_(idx, idx)] += (1 + np.outer(v, v) / (var + eps)) / n**4
    return W


SPEC = AggregationSpec(
    name="guided",
    summary="guided-filter aggregation (He et al. 2010; cost-volume filtering, Hosni et al. 2013)",
    prepare=prepare,
    options={
        "radius": Option(9, "guided only: window radius of the filter", kind="int", lo=1, hi=256, unit="px"),
        "eps": Option(
            6.5,
            "guided only: regulariser of the slope a_k (He et al.'s 1e-4 on [0, 1] grey levels)",
            kind="float",
            lo=0.0,
            lo_open=True,
            unit="grey levels²",
        ),
    },  # fmt: skip
    memory=lambda h, w: 40 * h * w,  # the guide, its means and variance, a, b and the output
    seconds_per_gd=60.0,
    order=2,
)
