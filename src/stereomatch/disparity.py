"""Disparity selection from streamed cost slices, shared by every method that needs it:
winner-takes-all (:func:`winner_take_all`, holding O(H W), never the volume), the sub-pixel
parabola (:func:`subpixel_parabola`) and the slices' contrast (:func:`slice_contrast`, the scale
contrast-adaptive data terms and penalties are expressed in). No cost and no method is named
here: a cost makes slices (:mod:`stereomatch.costs`), a method chooses how to optimise them.
"""

from __future__ import annotations

from collections.abc import Iterator

import numba
import numpy as np

__all__ = ["winner_take_all", "subpixel_parabola", "slice_contrast"]


@numba.njit(cache=True, nogil=True)
def _contrast_step(total, low, c):  # pragma: no cover - compiled
    """``total += c`` (float64) and ``low = minimum(low, c)`` in one pass over an (H, W) slice
    (numpy's two passes and the float64 temporary took 25 ms of a 0.57 s BP on Motorcycle)."""
    for i in range(c.shape[0]):
        for j in range(c.shape[1]):
            v = c[i, j]
            total[i, j] += v
            low[i, j] = np.minimum(low[i, j], v)


def slice_contrast(slices) -> float:
    """Mean over pixels of (mean_d C - min_d C) of streamed ``(d, C_d)`` slices, in the cost's
    units: how much a pixel's cost varies over the disparities, the scale that contrast-adaptive
    data terms and penalties are expressed in (a low-contrast pair has small costs everywhere).
    Holds O(H W)."""
    total = low = None
    n = 0
    for _, c in slices:
        if total is None:
            total = np.zeros(c.shape, np.float64)
            low = np.full(c.shape, np.inf, np.float32)
        _contrast_step(total, low, c)
        n += 1
    if not n:
        return 0.0
    return float((total / n - low).mean())


def subpixel_parabola(disp: np.ndarray, c_prev: np.ndarray, c_best: np.ndarray, c_next: np.ndarray) -> np.ndarray:
    """Refine integer winners by the vertex of the parabola through the costs at d - 1, d, d + 1.

    Pixels at the ends of the range (a neighbour cost is inf) or with a non-convex triple keep
    the integer value. Returns (H, W) float32.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        denom = c_prev - 2 * c_best + c_next
        offset = np.where(np.isfinite(denom) & (denom > 0), (c_prev - c_next) / (2 * denom), 0.0)
    return (disp + np.clip(offset, -0.5, 0.5)).astype(np.float32)


def winner_take_all(
    slices: Iterator[tuple[int, np.ndarray]], shape: tuple[int, int], subpixel: bool = False
) -> np.ndarray:
    """Streaming winner takes all over ``(d, C_d)`` slices: holds O(H W), not the volume.

    Ties go to the smaller disparity. With ``subpixel`` the winner is refined by
    :func:`subpixel_parabola`.

    Returns
    -------
    (H, W) ndarray of float32
    """
    best = np.full(shape, np.inf, np.float32)
    arg = np.zeros(shape, np.int32)
    if not subpixel:
        from ._kernels import wta_update as _wta_update

        for d, c in slices:
            _wta_update(np.ascontiguousarray(c, dtype=np.float32), best, arg, d)
        return arg.astype(np.float32)
    mask = np.empty(shape, bool)
    prev_c = np.full(shape, np.inf, np.float32)
    c_left = np.full(shape, np.inf, np.float32)
    c_right = np.full(shape, np.inf, np.float32)
    for d, c in slices:
        if d > 0:
            # pixels whose winner is d - 1 get their right neighbour now
            np.equal(arg, d - 1, out=mask)
            np.copyto(c_right, c, where=mask)
        np.less(c, best, out=mask)
        np.copyto(best, c, where=mask)
        np.copyto(arg, d, where=mask)
        np.copyto(c_left, prev_c, where=mask)
        np.copyto(c_right, np.float32(np.inf), where=mask)
        prev_c[...] = c
    return subpixel_parabola(arg, c_left, best, c_right)
