"""Left-right check that tells occlusions from mismatches (Hirschmüller, PAMI 2008, Sec. 3.3 and
4.3; Mei et al. 2011).

A left pixel p = (y, x) with disparity d keeps it when the right map agrees at the pixel it
matches: ``|d - d_R(y, round(x - d))| <= lr_check.threshold``. A pixel that fails is told apart by
Hirschmüller's rule (PAMI 2008, Sec. 4.3): it is a *mismatch* when its epipolar line meets the
right view's disparity function, and an *occlusion* when it does not. In the (x_r, d) plane
the line is d = x - x_r; with f(k) = k - d_R(y, x - k) for the disparities k of the range, it
meets the function at a sample when ``|f(k)| <= lr_check.threshold / 2``, or between the samples
x - k and x - k - 1 when f changes sign there and the two samples lie on one surface (they
differ by at most ``lr_check.threshold``); a sign change across a larger step is the jump of an
occlusion boundary, which the line passes through. The rule holds on slanted surfaces (a test
with slope 1/4 px per px), where asking for a right pixel that maps back onto p exactly called
every few wrong matches occluded. The right map comes from the
method's own costs where it provides them (the semi-global methods), otherwise from the method
run on the mirrored pair.
"""

from __future__ import annotations

import numba
import numpy as np

from ..spec import Option, RefinementSpec
from . import MISMATCHED, OCCLUDED

__all__ = ["classify", "classify_reference", "SPEC"]

#: :func:`classify`'s codes (its own, not the :mod:`stereomatch.refinement` labels).
CONSISTENT_CODE, OCCLUDED_CODE, MISMATCHED_CODE, INVALID_CODE = 0, 1, 2, 255


@numba.njit(cache=True, parallel=True, nogil=True)
def _classify(left, right, t, ndisp):  # pragma: no cover - compiled
    h, w = left.shape
    out = np.zeros((h, w), np.uint8)
    for y in numba.prange(h):
        for x in range(w):
            d = left[y, x]
            if np.isnan(d):
                out[y, x] = INVALID_CODE
                continue
            xr = int(np.rint(x - d))
            if 0 <= xr < w and abs(right[y, xr] - d) <= t:  # NaN compares False
                continue
            # does the epipolar line meet d_R at some k, or between k and k + 1? Every k is
            # tested (no early exit: a branch-free loop that vectorises); NaN compares False
            n = min(ndisp, x + 1)
            hit = abs((n - 1) - right[y, x - n + 1]) <= t / 2
            for k in range(n - 1):
                r = right[y, x - k]
                r2 = right[y, x - k - 1]
                f = k - r
                hit |= (abs(f) <= t / 2) | ((f * (k + 1 - r2) < 0) & (abs(r - r2) <= t))
            out[y, x] = MISMATCHED_CODE if hit else OCCLUDED_CODE
    return out


def classify(left_disp, right_disp, threshold: float, ndisp: int) -> np.ndarray:
    """Per left pixel: 0 consistent, 1 occluded, 2 mismatched, 255 already invalid (NaN).

    Parameters
    ----------
    left_disp, right_disp : (H, W) ndarray
        Left and right disparity maps, pixels (NaN = invalid); the right map's pixel x matches
        left x + d_R.
    threshold : float
        Largest accepted disagreement, pixels (>= 0).
    ndisp : int
        Disparities searched (the k < ndisp of the mismatch test).

    Returns
    -------
    (H, W) ndarray of uint8
    """
    left = np.ascontiguousarray(left_disp, np.float32)
    right = np.ascontiguousarray(right_disp, np.float32)
    return _classify(left, right, np.float32(threshold), int(ndisp))


def classify_reference(left_disp, right_disp, threshold: float, ndisp: int) -> np.ndarray:
    """:func:`classify` in plain numpy, disparity by disparity."""
    left = np.asarray(left_disp, np.float32)
    right = np.asarray(right_disp, np.float32)
    h, w = left.shape
    xs = np.broadcast_to(np.arange(w), (h, w))
    rows = np.broadcast_to(np.arange(h)[:, None], (h, w))
    xr = np.rint(xs - np.nan_to_num(left)).astype(np.int64)
    inside = (xr >= 0) & (xr < w)
    with np.errstate(invalid="ignore"):
        agree = inside & (np.abs(right[rows, np.clip(xr, 0, w - 1)] - left) <= np.float32(threshold))
        seen = np.zeros((h, w), bool)
        t = np.float32(threshold)

        def at(k):  # d_R(y, x - k), NaN where x - k < 0 or k >= ndisp
            shifted = np.full((h, w), np.nan, np.float32)
            if k < ndisp:
                shifted[:, k:] = right[:, : w - k]
            return shifted

        for k in range(ndisp):  # the epipolar line of left x meets d_R at k, or between k and k + 1
            r, r2 = at(k), at(k + 1)
            f, g = np.float32(k) - r, np.float32(k + 1) - r2
            seen |= (np.abs(f) <= t / 2) | ((f * g < 0) & (np.abs(r - r2) <= t))
    out = np.where(agree, 0, np.where(seen, 2, 1)).astype(np.uint8)
    out[np.isnan(left)] = 255
    return out


def apply(state, threshold):
    """The refinement step: inconsistent pixels become invalid, labelled occluded or mismatched."""
    kind = classify(state.disp, state.right_map(), threshold, state.ndisp)
    state.invalidate(kind == OCCLUDED_CODE, OCCLUDED)
    state.invalidate(kind == MISMATCHED_CODE, MISMATCHED)


SPEC = RefinementSpec(
    name="lr_check",
    summary="left-right check; failing pixels labelled occluded or mismatched (Hirschmueller's rule)",
    apply=apply,
    options={
        "threshold": Option(1.0, "lr_check only: largest left-right disagreement kept", kind="float", lo=0, unit="px")
    },  # fmt: skip
    needs_right_map=True,
    memory=lambda h, w, ndisp: 12 * h * w,  # the right map (float32) and the codes (uint8), with copies
    # the 0.3 spellings, deprecated
    legacy={"lr_threshold": "threshold"},
    order=1,
    seconds_per_mp=0.3,  # the right map from the sums and the classification, measured 0.33 core-s/MP at 1436 x 992
)
