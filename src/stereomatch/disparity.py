"""Disparity selection, the step after a method's optimiser, shared by every method that needs
it: from streamed cost slices the winner takes all (:func:`winner_take_all`, holding O(H W),
never the volume; :func:`winners_both_views` with the right view's map from the same slices),
from a volume held whole (a semi-global method's sums) :func:`volume_maps`; the sub-pixel
parabola (:func:`subpixel_parabola`) and the slices' contrast (:func:`slice_contrast`, the scale
contrast-adaptive data terms and penalties are expressed in). No cost and no method is named
here: a cost makes slices (:mod:`stereomatch.costs`), a method chooses how to optimise them.
"""

from __future__ import annotations

from collections.abc import Iterator

import numba
import numpy as np
from numba.extending import overload

__all__ = [
    "winner_take_all",
    "winners_both_views",
    "volume_maps",
    "volume_winners",
    "subpixel_parabola",
    "subpixel_equiangular",
    "slice_contrast",
]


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


def subpixel_equiangular(disp: np.ndarray, c_prev: np.ndarray, c_best: np.ndarray, c_next: np.ndarray) -> np.ndarray:
    """Refine integer winners by the crossing of two lines of opposite slopes through the costs
    at d - 1, d, d + 1 (Shimizu & Okutomi 2001's equiangular fit: the steeper side sets the
    slope). An L1-like cost (SAD, census) rises linearly from its minimum, where the parabola
    pulls offsets towards the integers. Same rules as :func:`subpixel_parabola` for the ends of
    the range and a triple with no minimum in the middle. Returns (H, W) float32."""
    with np.errstate(invalid="ignore", divide="ignore"):
        denom = np.maximum(c_prev, c_next) - c_best
        offset = np.where(np.isfinite(denom) & (denom > 0), (c_prev - c_next) / (2 * denom), 0.0)
    return (disp + np.clip(offset, -0.5, 0.5)).astype(np.float32)


def subpixel_parabola(disp: np.ndarray, c_prev: np.ndarray, c_best: np.ndarray, c_next: np.ndarray) -> np.ndarray:
    """Refine integer winners by the vertex of the parabola through the costs at d - 1, d, d + 1.

    Pixels at the ends of the range (a neighbour cost is inf) or with a non-convex triple keep
    the integer value. Returns (H, W) float32.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        denom = c_prev - 2 * c_best + c_next
        offset = np.where(np.isfinite(denom) & (denom > 0), (c_prev - c_next) / (2 * denom), 0.0)
    return (disp + np.clip(offset, -0.5, 0.5)).astype(np.float32)


@numba.njit(cache=True, parallel=True, nogil=True)
def _wta_step(c, d, shift, best, arg, prev_c, c_lo, c_hi):  # pragma: no cover - compiled
    """Slice ``d`` of the streaming winner, with the costs at d - 1 and d + 1 of each winner.
    Pixel x's cost at d is C_d(x + shift): ``shift`` 0 for the left view's pixels, d for the
    right view's (right pixel r matches left r + d; none where that is outside the image)."""
    h, w = c.shape
    for y in numba.prange(h):
        for x in range(w):
            v = c[y, x + shift] if x + shift < w else np.float32(np.inf)
            if d > 0 and arg[y, x] == d - 1:  # the winner at d - 1 gets its right neighbour now
                c_hi[y, x] = v
            if v < best[y, x]:
                best[y, x] = v
                arg[y, x] = d
                c_lo[y, x] = prev_c[y, x]
                c_hi[y, x] = np.inf
            prev_c[y, x] = v


class _Winner:
    """The state of a streaming winner takes all (ties to the smaller disparity): O(H W). With
    ``parabola`` it keeps each winner's neighbouring costs too (the sub-pixel fit)."""

    def __init__(self, shape, of_right_pixels=False, parabola=True):
        self.best = np.full(shape, np.inf, np.float32)
        self.arg = np.zeros(shape, np.int32)
        self.parabola = parabola or of_right_pixels  # the right view's pixels take the full step
        if self.parabola:
            self.prev = np.full(shape, np.inf, np.float32)
            self.lo = np.full(shape, np.inf, np.float32)
            self.hi = np.full(shape, np.inf, np.float32)
        self.of_right_pixels = of_right_pixels

    def update(self, d, c):
        c = np.ascontiguousarray(c, dtype=np.float32)
        if not self.parabola:
            from ._kernels import wta_update

            wta_update(c, self.best, self.arg, d)  # the winner alone: one compare per pixel
            return
        _wta_step(c, d, d if self.of_right_pixels else 0, self.best, self.arg, self.prev, self.lo, self.hi)

    def result(self, subpixel, fit=None):
        if not subpixel:
            return self.arg.astype(np.float32)
        return (fit or subpixel_parabola)(self.arg, self.lo, self.best, self.hi)


def winner_take_all(
    slices: Iterator[tuple[int, np.ndarray]], shape: tuple[int, int], subpixel: bool = False, fit=None
) -> np.ndarray:
    """Streaming winner takes all over ``(d, C_d)`` slices: holds O(H W), not the volume.

    Ties go to the smaller disparity. With ``subpixel`` the winner is refined by ``fit``
    (``fit(disp, c_prev, c_best, c_next)``: a bound cost's :meth:`~stereomatch.spec.Cost.subpixel`,
    the registered selection; default :func:`subpixel_parabola`).

    Returns
    -------
    (H, W) ndarray of float32
    """
    left = _Winner(shape, parabola=subpixel)
    for d, c in slices:
        left.update(d, c)
    return left.result(subpixel, fit)


def winners_both_views(
    slices: Iterator[tuple[int, np.ndarray]], shape: tuple[int, int], subpixel: bool = False, fit=None
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`winner_take_all` for the left view and, from the same slices, the right view's
    map ``d_R(r) = argmin_d C_d(r + d)`` (as semi-global matching takes it from its sums):
    two (H, W) float32 maps, one pass over the slices. A cost aggregated over regions that
    both views bound alike (CBCA's combined crosses) gives the right view's own aggregated
    cost this way, up to the image borders."""
    left, right = _Winner(shape, parabola=subpixel), _Winner(shape, of_right_pixels=True)
    for d, c in slices:
        c = np.ascontiguousarray(c, dtype=np.float32)
        left.update(d, c)
        right.update(d, c)
    return left.result(subpixel, fit), right.result(subpixel, fit)


@numba.njit(cache=True, inline="always")
def _selection_maps(H, W):  # pragma: no cover - compiled
    """The five (H, W) float32 maps of :func:`volume_winners`: winners, the costs at d - 1, d,
    d + 1, and the right map (NaN where not asked for)."""
    return (np.empty((H, W), np.float32), np.empty((H, W), np.float32), np.empty((H, W), np.float32),
            np.empty((H, W), np.float32), np.full((H, W), np.nan, np.float32))  # fmt: skip


def _key(s, d, S):
    """The selection's key of sum ``s`` at disparity ``d`` in volume ``S`` (compiled code only):
    ``s << 16 | d`` in 32 bits for sums of at most 16 bits (each step truncated, so that the
    minimum runs in 8 lanes of AVX2's native unsigned 32-bit min), else ``s << 32 | d`` in 64
    bits. Chosen by S's type when a kernel compiles (a function passed in instead would make
    every fresh process compile the kernel again: numba's cache cannot key on it)."""
    raise NotImplementedError("_key() is for compiled kernels")


@overload(_key, inline="always")
def _key_of(s, d, S):  # pragma: no cover - compiled
    if S.dtype.bitwidth <= 16:
        return lambda s, d, S: np.uint32(np.uint32(np.uint32(s) << np.uint32(16)) | np.uint32(d))
    return lambda s, d, S: (np.uint64(s) << np.uint64(32)) | np.uint64(d)


def _key_bounds(S):
    """(the largest key, the mask of d) in :func:`_key`'s type for volume ``S`` (compiled only)."""
    raise NotImplementedError("_key_bounds() is for compiled kernels")


@overload(_key_bounds, inline="always")
def _key_bounds_of(S):  # pragma: no cover - compiled
    if S.dtype.bitwidth <= 16:
        return lambda S: (np.uint32(0xFFFFFFFF), np.uint32(0xFFFF))
    return lambda S: (np.uint64(0xFFFFFFFFFFFFFFFF), np.uint64(0xFFFFFFFF))


@numba.njit(cache=True, parallel=True, nogil=True)
def _winners_keyed(S, want_right):  # pragma: no cover - compiled
    """:func:`volume_winners` for unsigned integer volumes of at most 32 bits (of at most 65536
    disparities where the sums have 16 bits).

    Each candidate is the key :func:`_key` = ``S << b | d`` (b = 16 bits for d with 16-bit
    sums, else 32): the smallest key is the smallest cost and, among equal costs, the smallest
    d, so "the first of equal minima" is a plain minimum, with no branch, that vectorises (the
    compare-and-branch scan of the right map ran at a third of the speed). The right pixels'
    running minima are kept in reversed order, so that the candidates of one column (right
    pixels x, x - 1, ..., x - D + 1) lie contiguous."""
    H, W, D = S.shape
    top, low = _key_bounds(S)
    best, c_prev, c_best, c_next, right = _selection_maps(H, W)
    for y in numba.prange(H):
        keys = np.full(W + D, top)  # keys[W - 1 - xr]: right pixel xr's running minimum
        for x in range(W):
            row = S[y, x]
            k = top
            for d in range(D):
                k = min(k, _key(row[d], d, S))
            b = np.int64(k & low)
            best[y, x] = b
            c_best[y, x] = row[b]
            c_prev[y, x] = row[b - 1] if b > 0 else np.inf
            c_next[y, x] = row[b + 1] if b < D - 1 else np.inf
            if want_right:
                base = W - 1 - x  # right pixel x - d sits at base + d; x itself starts here
                keys[base] = _key(row[0], 0, S)
                seg = keys[base : base + min(D, x + 1)]
                for d in range(1, seg.size):
                    seg[d] = min(seg[d], _key(row[d], d, S))
        if want_right:
            for xr in range(W):
                right[y, xr] = keys[W - 1 - xr] & low
    return best, c_prev, c_best, c_next, right


def volume_winners(S, want_right: bool):
    """From an (H, W, D) volume S held whole (C-contiguous): the left winners (first of equal
    minima) with the costs at d - 1, d, d + 1 for the parabola, and (with ``want_right``, else
    all NaN) the right map ``argmin_d S(x + d, d)`` (first of equal minima): five (H, W)
    float32 maps."""
    if S.dtype.kind == "u" and S.dtype.itemsize <= 2 and S.shape[2] > 1 << 16:
        S = S.astype(np.uint32)  # d does not fit the 16 bits of the narrow key
    if S.dtype.kind == "u" and S.dtype.itemsize <= 4:
        return _winners_keyed(S, want_right)
    return _winners_scan(S, want_right)


@numba.njit(cache=True, parallel=True, nogil=True)
def _winners_scan(S, want_right):  # pragma: no cover - compiled
    """:func:`volume_winners` for any ordered dtype (float volumes): compare and branch."""
    H, W, D = S.shape
    best, c_prev, c_best, c_next, right = _selection_maps(H, W)
    for y in numba.prange(H):
        r_best = np.empty(W, S.dtype)  # the right pixels' running minima along this row
        r_arg = np.zeros(W, np.int32)
        for x in range(W):
            row = S[y, x]
            bv = row[0]  # the minimum first (a reduction that vectorises), then its first index
            for d in range(1, D):
                bv = min(bv, row[d])
            b = 0
            while row[b] != bv:
                b += 1
            best[y, x] = b
            c_best[y, x] = bv
            c_prev[y, x] = row[b - 1] if b > 0 else np.inf
            c_next[y, x] = row[b + 1] if b < D - 1 else np.inf
            if want_right:
                # S(x, d) is right pixel x - d's candidate d. Read while S's row streams by (not
                # along the diagonals S(xr + d, d), a cache line per cell): for a right pixel the
                # candidates arrive in increasing d, so a strict < keeps the first minimum.
                r_best[x] = row[0]
                for d in range(1, min(D, x + 1)):
                    if row[d] < r_best[x - d]:
                        r_best[x - d] = row[d]
                        r_arg[x - d] = d
        if want_right:
            for xr in range(W):
                right[y, xr] = r_arg[xr]
    return best, c_prev, c_best, c_next, right


def volume_maps(S, want_right: bool, subpixel: bool, fit=None):
    """The disparity selection of a method that holds its aggregated volume S (H, W, D): the left
    winners (refined by ``fit`` with ``subpixel``, as :func:`winner_take_all`'s) and, with
    ``want_right``, the right map ``d_R(x) = argmin_d S(x + d, d)`` (else all NaN): two (H, W)
    float32 maps."""
    best, c_prev, c_best, c_next, right_map = volume_winners(np.ascontiguousarray(S), want_right)
    if subpixel:
        best = (fit or subpixel_parabola)(best, c_prev, c_best, c_next)
    return best, right_map
