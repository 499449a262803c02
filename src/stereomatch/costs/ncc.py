"""NCC: the paper's eq. (3), normalised cross-correlation over a window, as the cost ``1 - NCC``.

The paper's NCC is not zero-mean: ``sum(I1 I2) / sqrt(sum(I1^2) sum(I2^2))`` (invariant to a
gain between the views); ``zero_mean=True`` gives ZNCC (invariant to gain and bias). Sums pool
the window and the channels. An ``eps`` guard (:data:`NCC_EPS`) makes a flat (ZNCC) or black
(NCC) window give NCC = 0, cost 1: defined, never NaN. Range [0, 2]; lower is better. A window
of at least 3 is needed (pixelwise NCC is undefined); pixelwise methods default to 5.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..spec import CostSpec, Option
from . import box_mean, prepare, shift_right

#: Guard added under the NCC square root, in (grey level)^4: negligible for any textured window.
NCC_EPS = 1e-3


def _accumulate_product_shifted(left: np.ndarray, right: np.ndarray, d: int, acc: np.ndarray, tmp: np.ndarray) -> None:
    """``acc += left * shift_right(right, d)`` for (H, W) float32 images, without the shifted copy."""
    if d == 0:
        cv2.accumulateProduct(left, right, acc)
        return
    cv2.accumulateProduct(left[:, d:], right[:, :-d], acc[:, d:])
    np.multiply(left[:, :d], right[:, :1], out=tmp[:, :d])
    acc[:, :d] += tmp[:, :d]


def _channel_mean(stack: np.ndarray) -> np.ndarray:
    return stack[0].copy() if stack.shape[0] == 1 else stack.sum(axis=0, dtype=np.float32) / stack.shape[0]


def slices(left, right, ndisp, windows, weights, zero_mean=False):
    """Window costs ``1 - NCC`` (see :func:`stereomatch.costs.cost_slices`)."""
    lf, rf, windows, weights = prepare(left, right, windows, weights)
    nch = lf.shape[0]
    # Left terms and the right energy are per-pixel channel means, computed once; per disparity
    # only the cross term needs all channels.
    l1, l2 = _channel_mean(lf), _channel_mean(lf * lf)
    r1, r2 = _channel_mean(rf), _channel_mean(rf * rf)
    left_terms = {w: (box_mean(l1, w), box_mean(l2, w)) for w in windows}
    shape = lf.shape[1:]
    acc, lr, tmp, r2_shift, r1_shift = (np.empty(shape, np.float32) for _ in range(5))
    inv = np.float32(1.0 / nch)
    for d in range(ndisp):
        lr.fill(0)
        for ch in range(nch):
            _accumulate_product_shifted(lf[ch], rf[ch], d, lr, tmp)
        if nch > 1:
            lr *= inv
        shift_right(r2, d, r2_shift)
        if zero_mean:
            shift_right(r1, d, r1_shift)
        acc.fill(0)
        for w, weight in zip(windows, weights):
            ml, el = left_terms[w]
            num, er = box_mean(lr, w), box_mean(r2_shift, w)
            if zero_mean:
                mr = box_mean(r1_shift, w)
                num = num - ml * mr
                den = np.maximum(el - ml * ml, 0) * np.maximum(er - mr * mr, 0)
            else:
                den = el * er
            den += np.float32(NCC_EPS)
            np.sqrt(den, out=den)
            ncc = np.divide(num, den, out=den)
            np.clip(ncc, -1.0, 1.0, out=ncc)
            acc += np.float32(weight)  # acc += weight * (1 - ncc)
            ncc *= np.float32(weight)
            acc -= ncc
        yield d, acc


SPEC = CostSpec(
    name="ncc",
    summary="1 - normalised cross-correlation over the window (ZNCC with zero_mean)",
    slices=slices,
    value_range=(0.0, 2.0),
    min_window=3,
    pixel_window=5,
    options={"zero_mean": Option(False, "ncc only: zero-mean ZNCC instead of the paper's NCC", kind="bool")},
    paper=True,
    # the 0.3 spellings, deprecated
    legacy={"zero_mean": "zero_mean"},
    order=2,
)
