"""Gradient feature matching: per-pixel Sobel gradients compared by the cost over a window, WTA.

Features: the Sobel derivatives (gx, gy) by default (see
:func:`stereomatch.features.gradient_features` for why not magnitude and orientation). SAD is
the window mean of |Δgx| + |Δgy| over both channels, MSE of the squares, NCC the normalised
correlation of the window's gradient vectors. Gradients ignore a bias between the views, and
NCC on them also ignores a gain.
"""

from __future__ import annotations

import numpy as np

from ..costs import match_windowed
from ..features import gradient_features
from ..spec import MethodSpec, Option

OPTIONS = {
    "window": Option(9, "side of the aggregation window (odd)", kind="window", unit="px"),
    "feature": Option("gxgy", "'gxgy' (Sobel gx and gy) or 'magnitude'", kind="str", choices=("gxgy", "magnitude")),
    "subpixel": Option(False, "sub-pixel refinement of the winner by the selection's fit", kind="bool"),
}


def match_gf(
    left: np.ndarray, right: np.ndarray, *, cost, ndisp: int, window: int, feature: str, subpixel: bool
) -> np.ndarray:
    """GF disparity; (H, W) float64 inputs, (H, W) float32 output (see :func:`stereomatch.match`)."""
    lf, rf = gradient_features(left, feature), gradient_features(right, feature)
    return match_windowed(lf, rf, ndisp, cost, windows=(window,), subpixel=subpixel)


SPEC = MethodSpec(
    name="gf",
    summary="gradient features (Sobel gx, gy) compared over a window, winner takes all",
    match=match_gf,
    options=OPTIONS,
    costs="features",
    memory=lambda h, w, ndisp: 120 * h * w,
    seconds_per_gd=10.0,
    cost_defaults={"sad": {"window": 9}, "mse": {"window": 7}},  # chosen on all 21 protocol scenes (defaults-all.json)
    tune_space={"window": (5, 7, 9, 11, 15, 21, 27)},
    paper=True,
    optimiser="winner takes all on the gradient features' window cost",
    order=3,
)
