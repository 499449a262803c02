"""A median filter of the map (3 × 3 or 5 × 5) in which holes do not vote.

Each valid pixel takes the median of the *valid* disparities of its window (the mean of the two
middle ones when their count is even); invalid pixels stay invalid. At the image border the
window repeats the edge pixels (OpenCV's ``medianBlur`` border), so a map without holes gets
exactly ``cv2.medianBlur``'s result. A filter that read the holes as some value (0, say) would
pull the pixels beside a hole towards it: a one-pixel valid column between holes would become 0.

Speed: a window without a hole is OpenCV's median (the middle of an odd number of values, so
the same value either way); only the valid pixels within ``size // 2`` of a hole are sorted
here, one by one.
"""

from __future__ import annotations

import cv2
import numba
import numpy as np

from ..spec import Option, OptionError, RefinementSpec

__all__ = ["median", "median_reference", "SPEC"]


@numba.njit(cache=True, parallel=True, nogil=True)
def _masked_median(disp, size, out, near_hole):  # pragma: no cover - compiled
    """The median of the valid pixels of each window, written into ``out`` where ``near_hole``."""
    h, w = disp.shape
    r = size // 2
    for y in numba.prange(h):
        vals = np.empty(size * size, np.float32)
        for x in range(w):
            if not near_hole[y, x]:
                continue
            m = 0
            for dy in range(-r, r + 1):
                qy = min(max(y + dy, 0), h - 1)
                for dx in range(-r, r + 1):
                    v = disp[qy, min(max(x + dx, 0), w - 1)]
                    if not np.isnan(v):  # insertion sort of at most 25 values
                        j = m
                        while j > 0 and vals[j - 1] > v:
                            vals[j] = vals[j - 1]
                            j -= 1
                        vals[j] = v
                        m += 1
            if m % 2:
                out[y, x] = vals[m // 2]
            else:
                out[y, x] = np.float32(0.5) * (vals[m // 2 - 1] + vals[m // 2])


def median(disp, size: int) -> np.ndarray:
    """``size`` x ``size`` median (3 or 5) of the valid pixels of (H, W) ``disp`` (NaN =
    invalid, stays NaN and does not vote); (H, W) float32."""
    disp = np.ascontiguousarray(disp, np.float32)
    size = int(size)
    holes = np.isnan(disp)
    out = cv2.medianBlur(np.where(holes, np.float32(0), disp), size)  # right wherever no hole is near
    if holes.any():
        # valid pixels whose window (edge pixels repeated) holds a hole: dilating by the window
        near = cv2.dilate(holes.view(np.uint8), np.ones((size, size), np.uint8)).view(bool) & ~holes
        _masked_median(disp, size, out, near)
        out[holes] = np.nan
    return out


def median_reference(disp, size: int) -> np.ndarray:
    """:func:`median` in plain numpy (``nanmedian`` over edge-padded windows)."""
    disp = np.asarray(disp, np.float32)
    r = size // 2
    padded = np.pad(disp, r, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, (size, size)).reshape(*disp.shape, -1)
    with np.errstate(all="ignore"):
        out = np.sort(windows, axis=-1)  # NaN sorts last
        n = np.count_nonzero(~np.isnan(windows), axis=-1)
        lo = np.take_along_axis(out, np.maximum((n - 1) // 2, 0)[..., None], -1)[..., 0]
        hi = np.take_along_axis(out, np.maximum(n // 2, 0)[..., None], -1)[..., 0]
        mid = np.where(n % 2 == 1, lo, np.float32(0.5) * (lo + hi))
    return np.where(np.isnan(disp), np.nan, mid).astype(np.float32)


def apply(state, size):
    """The refinement step."""
    state.disp = median(state.disp, size)


def _check(values, shape, prefix):
    if values["size"] not in (3, 5):
        raise OptionError(f"{prefix}.size={values['size']!r}: must be 3 or 5")


SPEC = RefinementSpec(
    name="median",
    summary="median filter of the map's valid pixels (3 x 3 or 5 x 5); holes do not vote",
    apply=apply,
    options={"size": Option(3, "median only: filter size, 3 or 5", kind="int", lo=3, hi=5, unit="px")},
    check=_check,
    memory=lambda h, w, ndisp: 8 * h * w,
    # the 0.3 spellings, deprecated
    legacy={"median_size": "size"},
    order=6,
    seconds_per_mp=0.05,  # measured <= 0.02 core-s/MP
)
