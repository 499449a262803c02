"""Speckle (peak) removal by connected components (Hirschmüller, PAMI 2008, Sec. 4.2), with
OpenCV's ``filterSpeckles``.

Neighbouring pixels (4-connected) whose disparities differ by at most ``speckle.range`` belong
to one region; a region of at most ``speckle.size`` pixels is a wrong match floating in front
of or behind its surroundings and is removed (its pixels become invalid, labelled mismatched,
for ``fill``). OpenCV works on 16 × the disparity as int16 (a 1/16 px grid), as its SGBM does.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..spec import Option, RefinementSpec
from . import MISMATCHED

__all__ = ["speckles", "SPEC"]

_INVALID = -16  # filterSpeckles' newVal: what it writes, and the value it treats as invalid
#: Largest ``speckle.range``, px: OpenCV compares 16 x the disparities as int16, so a step of
#: 2048 px or more wraps (2048-4095 removed every pixel, 4096 acted as 0).
MAX_RANGE = 2047 / 16
#: Largest disparity the 1/16-px int16 grid holds, px.
_MAX_DISP = 32767 / 16


def speckles(disp, size: int, spread: float) -> np.ndarray:
    """Mask (H, W) bool of the valid pixels in regions of at most ``size`` pixels whose
    neighbours differ by at most ``spread`` px (``disp``: (H, W), NaN = invalid)."""
    if not 0 <= spread <= MAX_RANGE:
        raise ValueError(f"speckle.range={spread!r}: must be in [0, {MAX_RANGE:g}] px (OpenCV's int16 1/16-px grid)")
    valid = ~np.isnan(disp)
    if valid.any() and np.nanmax(np.abs(disp)) > _MAX_DISP:
        raise ValueError(f"speckle: disparities beyond {_MAX_DISP:g} px do not fit OpenCV's int16 1/16-px grid")
    fixed = np.where(valid, np.rint(np.nan_to_num(disp) * 16), _INVALID).astype(np.int16)
    cv2.filterSpeckles(fixed, _INVALID, int(size), int(round(spread * 16)))
    return valid & (fixed == _INVALID)


def apply(state, size, range):  # noqa: A002 - the option names
    """The refinement step."""
    if size > 0:
        state.invalidate(speckles(state.disp, size, range), MISMATCHED)


SPEC = RefinementSpec(
    name="speckle",
    summary="remove small connected regions (OpenCV filterSpeckles); their pixels marked mismatched",
    apply=apply,
    options={
        "size": Option(20, "speckle only: largest region removed", kind="int", lo=0, unit="px"),
        "range": Option(
            2.0,
            "speckle only: largest step between neighbours of one region",
            kind="float",
            lo=0,
            hi=MAX_RANGE,
            unit="px",
        ),
    },  # fmt: skip
    # the 0.3 spellings, deprecated
    legacy={"speckle_size": "size", "speckle_range": "range"},
    order=2,
    seconds_per_mp=0.05,  # measured <= 0.01 core-s/MP
)
