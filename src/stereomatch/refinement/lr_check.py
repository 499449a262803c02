"""Left-right check that tells occlusions from mismatches (Hirschmüller, PAMI 2008, Sec. 3.3 and
4.3; Mei et al. 2011).

A left pixel p = (y, x) with disparity d keeps it when the right map agrees at the pixel it
matches: ``|d - d_R(y, round(x - d))| <= lr_threshold``. A pixel that fails is a *mismatch*
when some right pixel sees it — a right pixel x_r of its row maps back onto it,
``round(x_r + d_R(y, x_r)) == x`` — and an *occlusion* when no right pixel does (its epipolar
line misses the right view's disparity function). The right map comes
from the method's own costs where it provides them (the semi-global methods), otherwise from the
method run on the mirrored pair.
"""

from __future__ import annotations

import numba
import numpy as np

from ..spec import Option, RefinementSpec
from . import MISMATCHED, OCCLUDED

__all__ = ["classify", "classify_reference", "SPEC"]


@numba.njit(cache=True, parallel=True, nogil=True)
def _classify(left, right, t, ndisp):  # pragma: no cover - compiled
    h, w = left.shape
    out = np.zeros((h, w), np.uint8)
    for y in numba.prange(h):
        for x in range(w):
            d = left[y, x]
            if np.isnan(d):
                out[y, x] = 255
                continue
            xr = int(np.rint(x - d))
            if 0 <= xr < w and abs(right[y, xr] - d) <= t:  # NaN compares False
                continue
            out[y, x] = 1
            for k in range(min(ndisp, x + 1)):
                if np.rint(x - k + right[y, x - k]) == x:  # right pixel x - k maps onto p
                    out[y, x] = 2
                    break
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
        Disparities searched (the right pixels x - k, k < ndisp, of the mismatch test).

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
        for k in range(ndisp):  # right pixel x - k maps onto left x
            shifted = np.full((h, w), np.nan, np.float32)
            shifted[:, k:] = right[:, : w - k]
            seen |= np.rint(xs - k + shifted) == xs
    out = np.where(agree, 0, np.where(seen, 2, 1)).astype(np.uint8)
    out[np.isnan(left)] = 255
    return out


def apply(state, lr_threshold):
    """The refinement step: inconsistent pixels become invalid, labelled occluded or mismatched."""
    kind = classify(state.disp, state.right_map(), lr_threshold, state.ndisp)
    state.invalidate(kind == 1, OCCLUDED)
    state.invalidate(kind == 2, MISMATCHED)


SPEC = RefinementSpec(
    name="lr_check",
    summary="left-right check; failing pixels labelled occluded (no right pixel sees them) or mismatched",
    apply=apply,
    options={
        "lr_threshold": Option(
            1.0, "lr_check only: largest left-right disagreement kept", kind="float", lo=0, unit="px"
        )
    },  # fmt: skip
    order=1,
)
