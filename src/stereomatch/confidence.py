"""Per-pixel confidence of a disparity map, free of learning, and how to judge one.

Three measures, each in [0, 1] (1: trust the pixel):

* :func:`lr_agreement` — the left-right consistency ``exp(-|d_L(x) - d_R(x - d_L(x))|)``, the
  classic check (Hu & Mordohai 2012, "LRC"), made continuous;
* :func:`peak_ratio` — the peak ratio of the aggregated matching cost *at the chosen disparity*:
  ``1 - c(d) / min_{|d' - d| > 1} c(d')`` (Hu & Mordohai's PKRN, with the two neighbours of the
  peak left out so that a smooth cost curve does not count as ambiguous). It is 0 where another
  disparity matches at least as well (an ambiguous or a wrong choice), near 1 for a unique, deep
  minimum. Computed in one pass over the cost slices, without the volume;
* :func:`combined` — their product: a pixel is trusted only where both views agree *and* the
  cost has one clear minimum there.

:func:`sparsification` judges any of them against the ground truth: keep the most confident
pixels, a growing share at a time, and watch the error of what is kept; its area (AUC) beside
the oracle's (the pixels sorted by their true error) says how much of the achievable gain a
measure delivers (the evaluation of Hu & Mordohai and of the confidence benchmarks after them).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

__all__ = ["lr_agreement", "peak_ratio", "combined", "sparsification", "DENSITIES"]

#: Densities (kept share of the scored pixels) of a sparsification curve: 5 %, 10 %, … 100 %.
DENSITIES = tuple(np.round(np.arange(1, 21) / 20, 2))


def lr_agreement(disp: np.ndarray, right_map: np.ndarray) -> np.ndarray:
    """Left-right agreement ``exp(-|d - d_R(x - d)|)``.

    Parameters
    ----------
    disp, right_map : (H, W) ndarray of float
        The left map and the right view's map (``x_left = x_right + d``), px; NaN/inf invalid.

    Returns
    -------
    (H, W) ndarray of float32
        In [0, 1]; 0 where either is invalid or the match falls outside the right view.
    """
    h, w = disp.shape
    xs = np.broadcast_to(np.arange(w), (h, w))
    xr = np.rint(xs - np.nan_to_num(disp, nan=0.0, posinf=0.0, neginf=0.0)).astype(np.int64)
    inside = (xr >= 0) & (xr < w) & np.isfinite(disp)
    dr = right_map[np.arange(h)[:, None], np.clip(xr, 0, w - 1)]
    with np.errstate(invalid="ignore"):
        conf = np.exp(-np.abs(disp - dr))
    return np.where(inside & np.isfinite(conf), conf, 0.0).astype(np.float32)


def peak_ratio(slices: Iterable[tuple[int, np.ndarray]], disp: np.ndarray, lo: float = 0.0) -> np.ndarray:
    """Peak ratio of the matching cost at the chosen disparity (PKRN, neighbours left out).

    Parameters
    ----------
    slices : iterable of (d, (H, W) ndarray)
        The aggregated cost slices ``C_d`` for d = 0 .. ndisp - 1 (lower is better), as a bound
        cost's ``slices`` yields them; read once, in any order, each may be reused by the caller.
    disp : (H, W) ndarray of float
        The chosen disparities in 0 .. ndisp - 1 (px; NaN/inf invalid), rounded to the slice.
    lo : float
        The cost's lowest possible value (its ``range[0]``), so that ratios are of ``C - lo >= 0``.

    Returns
    -------
    (H, W) ndarray of float32
        ``clip(1 - (c(d) - lo) / (min_{|d' - d| > 1} c(d') - lo), 0, 1)``; 0 where ``disp`` is
        invalid or every disparity is within 1 of it, 1 where the rest costs more and c(d) = lo.
    """
    valid = np.isfinite(disp)
    d_int = np.where(valid, np.rint(np.nan_to_num(disp, nan=0.0, posinf=0.0, neginf=0.0)), -10).astype(np.int64)
    at = np.full(disp.shape, np.inf, np.float64)
    other = np.full(disp.shape, np.inf, np.float64)
    for d, c in slices:
        c = np.asarray(c, np.float64) - lo
        hit = d_int == d
        at[hit] = c[hit]
        far = np.abs(d_int - d) > 1
        np.minimum(other, np.where(far, c, np.inf), out=other)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(other > 0, 1.0 - np.maximum(at, 0.0) / other, 0.0)
    ok = valid & np.isfinite(at) & np.isfinite(other)
    return np.where(ok, np.clip(np.nan_to_num(ratio, nan=0.0), 0.0, 1.0), 0.0).astype(np.float32)


def combined(lr: np.ndarray, pkrn: np.ndarray) -> np.ndarray:
    """The product of :func:`lr_agreement` and :func:`peak_ratio`, (H, W) float32 in [0, 1]."""
    return (np.asarray(lr, np.float32) * np.asarray(pkrn, np.float32)).astype(np.float32)


def sparsification(error: np.ndarray, conf: np.ndarray, mask: np.ndarray | None = None,
                   densities=DENSITIES) -> dict[str, object]:  # fmt: skip
    """Sparsification curve of a confidence map and the oracle's.

    Parameters
    ----------
    error : (H, W) ndarray of float
        Per-pixel error to be averaged over the kept pixels: 0/1 for a bad-δ rate (multiply by
        100 for %), or ``|d - gt|`` in px for avgerr. NaN/inf pixels are not scored.
    conf : (H, W) ndarray of float
        The confidence (higher is kept first). Ties keep the raster order, so the curve is
        deterministic.
    mask : (H, W) ndarray of bool, optional
        The pixels scored (e.g. non-occluded with ground truth).
    densities : sequence of float
        Kept shares in (0, 1], increasing.

    Returns
    -------
    dict
        ``densities``, ``curve`` and ``oracle`` (mean error of the kept pixels at each density),
        ``auc`` and ``oracle_auc`` (trapezoid areas over the densities, same units as ``error``),
        and ``n`` (pixels scored).
    """
    error = np.asarray(error, np.float64)
    if np.shape(conf) != error.shape:
        raise ValueError(f"confidence {np.shape(conf)} and error {error.shape} must have the same shape")
    keep = np.isfinite(error) & np.isfinite(conf)
    if mask is not None:
        if np.asarray(mask).dtype != bool or np.shape(mask) != error.shape:
            raise ValueError("mask must be an (H, W) bool array of the error's shape")
        keep &= mask
    e, c = error[keep], np.asarray(conf, np.float64)[keep]
    dens = np.asarray(densities, np.float64)
    if e.size == 0:
        raise ValueError("no pixel to score: every pixel is masked, unknown or non-finite")
    if not (np.all(np.diff(dens) > 0) and dens[0] > 0 and dens[-1] <= 1):
        raise ValueError(f"densities must increase within (0, 1], got {list(densities)}")

    def curve(order):
        cum = np.cumsum(e[order])
        counts = np.maximum(1, np.ceil(dens * e.size).astype(np.int64))
        return cum[counts - 1] / counts

    by_conf = curve(np.argsort(-c, kind="stable"))
    oracle = curve(np.argsort(e, kind="stable"))
    return dict(densities=dens.tolist(), curve=by_conf.tolist(), oracle=oracle.tolist(),
                auc=_trapezoid(by_conf, dens), oracle_auc=_trapezoid(oracle, dens), n=int(e.size))  # fmt: skip


def _trapezoid(y: np.ndarray, x: np.ndarray) -> float:
    return float(np.sum((y[1:] + y[:-1]) * 0.5 * np.diff(x)))
