"""A median filter of the map (3 × 3 or 5 × 5, OpenCV's ``medianBlur``); invalid pixels stay
invalid and do not spread."""

from __future__ import annotations

import cv2
import numpy as np

from ..spec import Option, OptionError, RefinementSpec

__all__ = ["median", "SPEC"]


def median(disp, size: int) -> np.ndarray:
    """``size`` x ``size`` median (3 or 5) of (H, W) ``disp``; NaN pixels stay NaN."""
    valid = np.isfinite(disp)
    filled = np.where(valid, disp, 0).astype(np.float32)
    out = cv2.medianBlur(filled, size)
    return np.where(valid, out, np.nan).astype(np.float32)


def apply(state, median_size):
    """The refinement step."""
    state.disp = median(state.disp, median_size)


def _check(values, shape, prefix):
    if values["median_size"] not in (3, 5):
        raise OptionError(f"{prefix}.median_size={values['median_size']!r}: must be 3 or 5")


SPEC = RefinementSpec(
    name="median",
    summary="median filter of the map (3 x 3 or 5 x 5)",
    apply=apply,
    options={"median_size": Option(3, "median only: filter size, 3 or 5", kind="int", lo=3, hi=5, unit="px")},
    check=_check,
    order=6,
)
