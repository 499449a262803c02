"""What :func:`stereomatch.match` checks: the pair it is given (gray, same shape, finite, a
disparity count the width allows), the colour views beside it, and every map a method or a
refinement step returns (shape, real numbers, each NaN or in [0, ndisp), one valid pixel at
least), each refused in one line naming what was wrong and who returned it.
"""

from __future__ import annotations

import numba
import numpy as np


def check_pair(left, right, ndisp) -> tuple[np.ndarray, np.ndarray, int]:
    left, right = np.asarray(left), np.asarray(right)
    if left.ndim != 2 or right.ndim != 2:
        raise ValueError(f"left and right must be 2-D gray images, got shapes {left.shape} and {right.shape}")
    if left.shape != right.shape:
        raise ValueError(f"left and right must have the same shape, got {left.shape} and {right.shape}")
    if not (np.issubdtype(left.dtype, np.number) and np.issubdtype(right.dtype, np.number)):
        raise ValueError(f"left and right must be numeric, got {left.dtype} and {right.dtype}")
    for name, img in (("left", left), ("right", right)):
        if not np.isfinite(img).all():
            raise ValueError(f"{name} image contains NaN or inf ({np.count_nonzero(~np.isfinite(img))} pixels)")
    if isinstance(ndisp, bool) or not isinstance(ndisp, (int, np.integer)) or not 1 <= ndisp < left.shape[1]:
        raise ValueError(f"ndisp must be an int in [1, width={left.shape[1]}), got {ndisp!r}")
    return left.astype(np.float64, copy=False), right.astype(np.float64, copy=False), int(ndisp)


def checked_result(disp, who: str, shape: tuple[int, int], ndisp: int, what: str = "map") -> np.ndarray:
    """A method's or a step's result as float32 if it is a disparity map of ``shape``, else
    ``ValueError`` naming ``who`` (``"method 'bm'"``, ``"refinement step 'median'"``): (H, W),
    real numbers, each NaN (invalid) or in [0, ndisp), and at least one valid pixel."""
    if not isinstance(disp, np.ndarray):
        raise ValueError(f"{who} returned a {type(disp).__name__} as its {what}, not an (H, W) ndarray")
    if disp.shape != shape:
        raise ValueError(f"{who} returned a {what} of shape {disp.shape}, not the image's {shape}")
    if disp.dtype == bool or not (np.issubdtype(disp.dtype, np.integer) or np.issubdtype(disp.dtype, np.floating)):
        raise ValueError(f"{who} returned a {what} of dtype {disp.dtype}, not real numbers")
    disp = disp.astype(np.float32, copy=False)
    n_valid, n_bad, v = _tally(disp.reshape(-1) if disp.flags.c_contiguous else disp.ravel(), float(ndisp))
    if n_bad:
        raise ValueError(f"{who} returned {n_bad} disparities outside [0, ndisp={ndisp}) (e.g. {v:g}) in its {what}")
    if not n_valid:
        raise ValueError(f"{who} returned a {what} with no valid disparity (all NaN)")
    return disp


@numba.njit(cache=True, nogil=True)
def _tally(flat, ndisp):  # pragma: no cover - compiled
    """A map's float32 values: how many are valid (not NaN), how many of those lie outside
    [0, ndisp) (inf included), and the first of them (NaN where none). The counts in one
    branch-free pass (it vectorises); the first only where there is one."""
    top = np.float32(ndisp)
    n_valid, n_bad = 0, 0
    for i in range(flat.size):
        v = flat[i]
        n_valid += 1 if v == v else 0
        n_bad += 1 if (v < 0) | (v >= top) else 0  # False for NaN
    first = np.float32(np.nan)
    if n_bad:
        for v in flat:
            if v < 0 or v >= top:
                first = v
                break
    return n_valid, n_bad, first


def check_colour(colour, shape) -> tuple[np.ndarray, np.ndarray] | None:
    if colour is None:
        return None
    try:
        cl, cr = (np.asarray(c) for c in colour)
    except (TypeError, ValueError):
        raise ValueError("colour must be a (left, right) pair of (H, W, 3) arrays") from None
    for name, c in (("left", cl), ("right", cr)):
        if c.shape != (*shape, 3) or not np.issubdtype(c.dtype, np.number) or not np.isfinite(c).all():
            raise ValueError(f"colour {name} must be a finite (H, W, 3) array of the gray views' size {shape}, "
                             f"got {c.dtype} {c.shape}")  # fmt: skip
    return np.ascontiguousarray(cl, np.float64), np.ascontiguousarray(cr, np.float64)
