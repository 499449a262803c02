"""HOG descriptor matching: dense per-pixel HOG, compared by the cost, aggregated, WTA.

Descriptors after Dalal & Triggs (:func:`stereomatch.features.hog_features`): unsigned
orientations 0–180° in ``bins`` bins, cells accumulated with box filters (integral histograms),
2 × 2-cell blocks normalised by Dalal and Triggs' L1 scheme by default. Descriptor vectors are
compared by SAD (L1 distance, per component mean), MSE (mean squared difference) or NCC
(normalised correlation of the descriptors pooled over the window), then aggregated over
``window`` and the winner takes all.

Why L1 and not L2-Hys: L2-Hys (``norm='l2hys'``) leaves every descriptor with unit L2 norm, and
then the window MSE is ``(2 - 2 cos) / n`` and the paper's NCC the mean cosine, so HOG-MSE and
HOG-NCC would give the same map on every pixel; under L1 the descriptors' L2 norms differ and
the two costs are different comparisons, as the paper reports them.
"""

from __future__ import annotations

import numpy as np

from ..costs import match_windowed
from ..features import HOG_NORMS, hog_features
from ..spec import MethodSpec, Option

OPTIONS = {
    "bins": Option(9, "unsigned orientation bins over 0-180 degrees", kind="int", lo=2, hi=64),
    "cell": Option(3, "cell side", kind="int", lo=1, hi=64, unit="px"),
    "block": Option(2, "cells per block side (descriptor = block^2 * bins values)", kind="int", lo=1, hi=8),
    "norm": Option(
        "l1", "block normalisation (Dalal-Triggs): 'l1', 'l2hys', 'l2' or 'l1sqrt'", kind="str", choices=HOG_NORMS
    ),
    "clip": Option(0.2, "L2-Hys clipping value (norm 'l2hys' only)", kind="float", lo=0, lo_open=True, hi=1),
    "window": Option(9, "side of the aggregation window of the descriptor cost (odd)", kind="window", unit="px"),
    "subpixel": Option(False, "sub-pixel refinement of the winner by the selection's fit", kind="bool"),
}


def match_hog(
    left: np.ndarray,
    right: np.ndarray,
    *,
    cost,
    ndisp: int,
    bins: int,
    cell: int,
    block: int,
    clip: float,
    norm: str,
    window: int,
    subpixel: bool,
) -> np.ndarray:
    """HOG disparity; (H, W) float64 inputs, (H, W) float32 output (see :func:`stereomatch.match`)."""
    params = dict(bins=bins, cell=cell, block=block, clip=clip, norm=norm)
    lf, rf = hog_features(left, **params), hog_features(right, **params)
    return match_windowed(lf, rf, ndisp, cost, windows=(window,), subpixel=subpixel)


SPEC = MethodSpec(
    name="hog",
    summary="dense HOG descriptors (Dalal-Triggs) compared over a window, winner takes all",
    match=match_hog,
    options=OPTIONS,
    costs="features",
    # two descriptor stacks of block^2 * bins float32 channels, the shifted right stack of a slice,
    # the orientation histograms; measured 0.6-0.7 of this from 9 bins x 2 x 2 to 64 bins x 8 x 8
    memory=lambda h, w, ndisp, bins=9, block=2: (12 * block * block * bins + 8 * bins + 200) * h * w,
    memory_options=("bins", "block"),
    seconds_per_gd=65.0,  # measured: median 59, 48-74 s/GD (270 Q maps, two jobs side by side)
    tune_space={"cell": (3, 5, 7), "window": (3, 5, 7, 9)},
    paper=True,
    optimiser="winner takes all on the descriptors' window cost",
    order=4,
)
