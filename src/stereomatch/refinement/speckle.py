"""Speckle (peak) removal by connected components (Hirschmüller, PAMI 2008, Sec. 4.2), with
OpenCV's ``filterSpeckles``.

Neighbouring pixels (4-connected) whose disparities differ by at most ``speckle.range`` belong
to one region; a region of at most ``speckle.size`` pixels is a wrong match floating in front
of or behind its surroundings and is removed (its pixels become invalid, labelled mismatched,
for ``fill``). OpenCV works on 16 × the disparity as int16 (a 1/16 px grid), as its SGBM does.
"""

from __future__ import annotations

import cv2
import numba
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
    disp = np.ascontiguousarray(disp, np.float32)
    fixed = np.empty(disp.shape, np.int16)
    if _to_grid(disp, fixed) > _MAX_DISP:
        raise ValueError(f"speckle: disparities beyond {_MAX_DISP:g} px do not fit OpenCV's int16 1/16-px grid")
    cv2.filterSpeckles(fixed, _INVALID, int(size), int(round(spread * 16)))
    return _removed(disp, fixed)


@numba.njit(cache=True, nogil=True)
def _to_grid(disp, fixed):  # pragma: no cover - compiled
    """fixed = 16 x disp rounded (half to even), _INVALID where NaN, in one pass; returns the
    largest |disp| of the valid pixels (0 where none; ``fixed`` is meaningless past the grid)."""
    top = np.float32(0)
    flat, out = disp.reshape(-1), fixed.reshape(-1)
    for i in range(flat.size):
        v = flat[i]
        if v != v:
            out[i] = _INVALID
        else:
            a = abs(v)
            top = max(top, a)
            out[i] = np.int16(np.rint(v * np.float32(16))) if a <= _MAX_DISP else 0
    return top


@numba.njit(cache=True, nogil=True)
def _removed(disp, fixed):  # pragma: no cover - compiled
    """The valid pixels ``filterSpeckles`` set to _INVALID: (H, W) bool."""
    out = np.empty(disp.shape, np.bool_)
    flat, f, o = disp.reshape(-1), fixed.reshape(-1), out.reshape(-1)
    for i in range(flat.size):
        o[i] = (flat[i] == flat[i]) & (f[i] == _INVALID)
    return out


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
