"""Matching costs: the shared machinery (slices, volumes, window aggregation); the disparity
selection that consumes the slices (winner takes all, the parabola) is :mod:`stereomatch.disparity`.

Each cost is one module of this package (``sad``, ``mse``, ``ncc``, ``census``) exporting a
:class:`stereomatch.spec.CostSpec` ``SPEC``, registered under the ``stereomatch.costs``
entry-point group; a third-party cost registers the same way.

Conventions, stated once for every method:

* **Reference and sign.** The left image is the reference; a left pixel x matches the right
  pixel ``x_right = x - d`` for d = 0 .. ndisp - 1.
* **Layout.** A cost volume is ``(D, H, W)`` float32, so each disparity slice is a contiguous
  image that OpenCV filters directly. Methods that only need the winner stream over disparities
  (:func:`cost_slices`) and never hold the volume.
* **Features.** Costs compare feature stacks ``(C, H, W)``: a gray image is C = 1; gradient
  (GF) and HOG descriptors have more channels. A window's cost pools the window *and* the
  channels, so every cost is defined the same way for images and descriptors.
* **Costs, all minimised.** Over a window N of n pixels (and C channels):

  - ``sad`` — paper eq. (1), the sum of |I1 - I2|, here divided by n·C (the window *mean*, so
    costs of different windows are comparable; the winner is the same);
  - ``mse`` — paper eq. (2), the mean of (I1 - I2)^2;
  - ``ncc`` — paper eq. (3), the non-zero-mean normalised cross-correlation
    ``sum(I1 I2) / sqrt(sum(I1^2) sum(I2^2))``, as the cost ``1 - NCC`` in [0, 2]; the zero-mean
    ZNCC (invariant to gain *and* bias) with ``zero_mean=True``. An ``eps`` guard makes a flat
    (ZNCC) or black (NCC) window give NCC = 0, cost 1: defined, never NaN.

* **Border policy.** Where ``x - d < 0`` the right view does not exist; it is extended by
  repeating its first column (edge replication), the same for every method and cost. Window
  sums at the image border use reflected borders (``cv2.BORDER_REFLECT``) and stay means of n
  pixels.
* **Window sums** are box filters, so a window's cost does not grow with its size.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import cv2
import numpy as np

# Disparity selection lives in its own module; the names stay importable from here.
from ..disparity import slice_contrast, subpixel_parabola, winner_take_all  # noqa: F401

__all__ = [
    "slice_contrast",
    "as_features",
    "check_window",
    "box_mean",
    "shift_right",
    "cost_slices",
    "cost_volume",
    "winner_take_all",
    "subpixel_parabola",
    "match_windowed",
    "prepare",
    "combine",
    "difference_slices",
]

_BORDER = cv2.BORDER_REFLECT


def check_window(window, name: str = "window") -> int:
    """A window side: a positive odd int."""
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1 or window % 2 == 0:
        raise ValueError(f"{name} must be a positive odd int, got {window!r}")
    return int(window)


def as_features(image: np.ndarray) -> np.ndarray:
    """View an (H, W) image or (C, H, W) stack as a C-contiguous (C, H, W) float32 stack."""
    arr = np.asarray(image)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3:
        raise ValueError(f"features must be (H, W) or (C, H, W), got shape {arr.shape}")
    return np.ascontiguousarray(arr, dtype=np.float32)


def box_mean(image: np.ndarray, window: int) -> np.ndarray:
    """Mean over a ``window`` × ``window`` square (identity for 1); (H, W) float32."""
    if window == 1:
        return image
    return cv2.boxFilter(image, -1, (window, window), normalize=True, borderType=_BORDER)


def shift_right(right: np.ndarray, d: int, out: np.ndarray | None = None) -> np.ndarray:
    """Right features seen from the left view at disparity d: ``out[..., x] = right[..., x - d]``,
    with the first column repeated where ``x - d < 0`` (the border policy)."""
    if out is None:
        out = np.empty_like(right)
    if d == 0:
        out[...] = right
        return out
    out[..., d:] = right[..., :-d]
    out[..., :d] = right[..., :1]
    return out


def _abs_diff_shifted(left: np.ndarray, right: np.ndarray, d: int, out: np.ndarray) -> None:
    """``out = |left - shift_right(right, d)|`` for (H, W) float32 images, without the shifted copy."""
    if d == 0:
        cv2.absdiff(left, right, dst=out)
        return
    cv2.absdiff(left[:, d:], right[:, :-d], dst=out[:, d:])
    np.abs(left[:, :d] - right[:, :1], out=out[:, :d])


def cost_slices(
    left: np.ndarray,
    right: np.ndarray,
    ndisp: int,
    cost,
    windows: Sequence[int] = (1,),
    weights: Sequence[float] | None = None,
    **params,
) -> Iterator[tuple[int, np.ndarray]]:
    """Yield ``(d, C_d)`` for d = 0 .. ndisp - 1, one disparity slice at a time.

    Parameters
    ----------
    left, right : (H, W) or (C, H, W) ndarray
        Reference and matching features (gray levels, gradients or descriptors).
    ndisp : int
        Number of disparities.
    cost : str or :class:`stereomatch.spec.Cost`
        A registered cost (``stereomatch.COSTS``), by name (``params`` are its options, e.g.
        NCC's ``zero_mean``) or bound to its options.
    windows : sequence of odd int
        Aggregation windows; with several, the slice is the weighted sum of the window means
        (DWAC). ``(1,)`` gives the pixelwise cost (not allowed for a cost whose
        ``min_window`` is larger, such as NCC).
    weights : sequence of float, optional
        Weights of ``windows`` (default: equal, summing to 1).

    Yields
    ------
    d : int
    C_d : (H, W) ndarray of float32
        Cost of matching left (y, x) with right (y, x - d). The array is reused between
        iterations: copy it to keep it.
    """
    if isinstance(cost, str):
        from ..discovery import bind_cost

        cost = bind_cost(cost, params)
    elif params:
        raise TypeError("cost options go with the cost's name, not with a bound Cost")
    return cost.slices(left, right, ndisp, windows, weights)


def prepare(left, right, windows: Sequence[int], weights: Sequence[float] | None):
    """Shared argument checks of a cost's ``slices``: features (C, H, W), windows and weights."""
    windows = [check_window(w) for w in windows]
    if weights is None:
        weights = [1.0 / len(windows)] * len(windows)
    if len(weights) != len(windows):
        raise ValueError(f"weights {list(weights)!r} must match windows {windows!r}")
    lf, rf = as_features(left), as_features(right)
    if lf.shape != rf.shape:
        raise ValueError(f"left and right features must have the same shape, got {lf.shape} and {rf.shape}")
    return lf, rf, windows, list(weights)


def prepare_gray(left, right, windows: Sequence[int], weights: Sequence[float] | None, name: str):
    """:func:`prepare` for a cost that compares gray images only: ``(left, right)`` as contiguous
    (H, W) float32, windows, weights; ``ValueError`` naming the cost for feature stacks."""
    lf, rf, windows, weights = prepare(left, right, windows, weights)
    if lf.shape[0] != 1:
        raise ValueError(f"{name} compares gray images, not feature stacks")
    return np.ascontiguousarray(lf[0], np.float32), np.ascontiguousarray(rf[0], np.float32), windows, weights


def difference_slices(left, right, ndisp: int, windows, weights, squared: bool):
    """Slices of the channel-mean |difference| (SAD) or squared difference (MSE), window means."""
    lf, rf, windows, weights = prepare(left, right, windows, weights)
    nch = lf.shape[0]
    acc = np.empty(lf.shape[1:], np.float32)
    diff = np.empty(lf.shape[1:], np.float32)
    # one channel, one pixel window: the pixel cost is the slice (no copy of it per disparity)
    pixel = acc if nch == 1 and windows == [1] else np.empty(lf.shape[1:], np.float32)
    for d in range(ndisp):
        for ch in range(nch):
            out = pixel if ch == 0 else diff
            _abs_diff_shifted(lf[ch], rf[ch], d, out)
            if squared:
                cv2.multiply(out, out, dst=out)
            if ch:
                cv2.add(pixel, diff, dst=pixel)
        if nch > 1:
            pixel *= np.float32(1.0 / nch)
        if pixel is not acc:
            combine(acc, pixel, windows, weights)
        yield d, acc


def combine(acc: np.ndarray, pixel: np.ndarray, windows: Sequence[int], weights: Sequence[float]) -> None:
    if len(windows) == 1:
        if windows[0] == 1:
            acc[...] = pixel
        else:
            cv2.boxFilter(pixel, -1, (windows[0],) * 2, dst=acc, normalize=True, borderType=_BORDER)
        return
    acc.fill(0)
    for w, weight in zip(windows, weights):
        acc += np.float32(weight) * box_mean(pixel, w)


def cost_volume(left, right, ndisp: int, cost, **kwargs) -> np.ndarray:
    """The full ``(ndisp, H, W)`` float32 volume of :func:`cost_slices` (same arguments)."""
    lf = as_features(left)
    vol = np.empty((ndisp,) + lf.shape[1:], np.float32)
    for d, c in cost_slices(lf, right, ndisp, cost, **kwargs):
        vol[d] = c
    return vol


def match_windowed(
    left, right, ndisp: int, cost, *, windows: Sequence[int], weights=None, subpixel: bool = False
) -> np.ndarray:
    """Window cost of features, streamed over disparities, winner takes all.

    The shared core of BM, GF, HOG and DWAC: :func:`cost_slices` with ``windows`` (and
    ``weights``) fed to :func:`winner_take_all`. ``left``/``right`` are (H, W) images or
    (C, H, W) feature stacks; returns (H, W) float32.
    """
    slices = cost_slices(left, right, ndisp, cost, windows=windows, weights=weights)
    return winner_take_all(slices, as_features(left).shape[1:], subpixel=subpixel, fit=getattr(cost, "subpixel", None))
