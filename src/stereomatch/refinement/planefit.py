"""Plane fitting per segment: slanted planes for what the method could not match.

The left view is cut into superpixels (SLIC, Achanta et al., TPAMI 2012, from scikit-image);
each segment with enough reliable pixels (those the map still holds as :data:`VALID`: after
``lr_check``, the ones that passed it) gets a plane ``d = a x + b y + c`` fitted robustly to
them (iteratively reweighted least squares, Huber then Tukey weights, of scale
``planefit.residual`` px). The plane then replaces

* every unreliable pixel of the segment (occluded, mismatched, invalid or filled before), and
* every pixel of a *textureless* segment (gray-level standard deviation below
  ``planefit.texture``), where the method's own disparities are guesses even when both views
  agree on them — the classic fix for large walls (segment-based stereo: Tao, Sawhney & Kumar
  2001; Klaus, Sormann & Karner 2006; Bleyer & Gelautz 2005).

A segment whose reliable pixels are fewer than ``planefit.min_support`` of it (or than 3) is left
alone: a plane from a handful of pixels is no better than the fill that follows. Filled pixels
keep their provenance (occluded / mismatched / invalid, then filled). Run it after
``lr_check`` and before ``fill``: ``refine: [lr_check, planefit, fill, median]``.
"""

from __future__ import annotations

import numpy as np

from ..spec import Option, OptionError, RefinementSpec
from . import VALID

__all__ = ["segments", "fit_plane", "plane_fit", "SPEC"]


def segments(left: np.ndarray, n: int, compactness: float) -> np.ndarray:
    """SLIC superpixels of the gray left view (gray levels 0..255): (H, W) int64 labels 0..k-1."""
    from skimage.segmentation import slic

    img = np.clip(np.asarray(left, np.float64) / 255.0, 0.0, 1.0)
    return slic(img, n_segments=n, compactness=compactness, channel_axis=None, start_label=0).astype(np.int64)


def fit_plane(x: np.ndarray, y: np.ndarray, d: np.ndarray, scale: float, iterations: int = 8) -> np.ndarray:
    """(a, b, c) of ``d ≈ a x + b y + c``, robustly: iteratively reweighted least squares with
    Huber weights of ``scale`` (px), then with Tukey's biweight (cut-off 3 ``scale``), which gives
    gross outliers no weight at all (Huber alone is pulled by a third of one-sided wrong matches).

    Parameters
    ----------
    x, y, d : (N,) ndarray of float, N >= 3
        Pixel coordinates and their disparities.

    Returns
    -------
    (3,) ndarray of float64
    """
    A = np.column_stack([x, y, np.ones_like(x)]).astype(np.float64)
    d = np.asarray(d, np.float64)
    w = np.ones_like(d)
    p = np.zeros(3)
    for k in range(2 * iterations):
        sw = np.sqrt(w)
        p, *_ = np.linalg.lstsq(A * sw[:, None], d * sw, rcond=None)
        r = np.abs(d - A @ p)
        if k < iterations:
            w = np.where(r <= scale, 1.0, scale / np.maximum(r, 1e-12))
        else:
            w = np.where(r < 3 * scale, (1 - (r / (3 * scale)) ** 2) ** 2, 0.0)
            if np.count_nonzero(w) < 3:  # nothing left to fit: keep the last plane
                break
    return p


def plane_fit(disp, labels, left, ndisp, *, segments_n=300, compactness=0.1, min_support=0.3, texture=4.0,
              residual=1.0):  # fmt: skip
    """The map with the planes of the module docstring: (H, W) float32 and the (H, W) bool mask
    of the pixels it replaced."""
    seg = segments(left, segments_n, compactness)
    out = np.asarray(disp, np.float32).copy()
    reliable = (labels == VALID) & np.isfinite(out)
    h, w = out.shape
    ys, xs = np.mgrid[0:h, 0:w]
    gray = np.asarray(left, np.float64)
    replaced = np.zeros((h, w), bool)
    order = np.argsort(seg, axis=None, kind="stable")
    bounds = np.searchsorted(seg.ravel()[order], np.arange(seg.max() + 2))
    for s in range(seg.max() + 1):
        idx = order[bounds[s] : bounds[s + 1]]
        if idx.size == 0:
            continue
        ok = reliable.ravel()[idx]
        if ok.sum() < max(3, min_support * idx.size):
            continue
        sx, sy = xs.ravel()[idx], ys.ravel()[idx]
        p = fit_plane(sx[ok], sy[ok], out.ravel()[idx][ok], residual)
        take = ~ok if gray.ravel()[idx].std() >= texture else np.ones(idx.size, bool)
        pick = idx[take]
        vals = np.clip(p[0] * xs.ravel()[pick] + p[1] * ys.ravel()[pick] + p[2], 0, ndisp - 1)
        out.ravel()[pick] = vals.astype(np.float32)
        replaced.ravel()[pick] = True
    return out, replaced


def apply(state, segments, compactness, min_support, texture, residual):
    """The refinement step: unreliable pixels (and textureless segments) take their segment's plane."""
    out, _ = plane_fit(state.disp, state.labels, state.left, state.ndisp, segments_n=segments, compactness=compactness,
                       min_support=min_support, texture=texture, residual=residual)  # fmt: skip
    state.replace(out)


def _check(values, shape, prefix):
    if shape is not None and values["segments"] > shape[0] * shape[1]:
        raise OptionError(f"{prefix}.segments={values['segments']!r}: more segments than the {shape[1]}x{shape[0]} "
                          "image has pixels")  # fmt: skip


SPEC = RefinementSpec(
    name="planefit",
    summary="SLIC segments of the left view; a robust plane per segment replaces its unreliable pixels "
    "(and all of a textureless one)",
    apply=apply,
    options={
        "segments": Option(300, "planefit only: SLIC segments of the left view", kind="int", lo=1, hi=1_000_000),
        "compactness": Option(
            0.1, "planefit only: SLIC compactness (gray levels scaled to [0, 1])", kind="float", lo=0.0, lo_open=True
        ),
        "min_support": Option(
            0.3, "planefit only: share of a segment's pixels that must be reliable", kind="float", lo=0.0, hi=1.0
        ),
        "texture": Option(
            4.0,
            "planefit only: a segment whose gray std is below this takes its plane everywhere (0: never)",
            kind="float",
            lo=0.0,
            unit="gray levels",
        ),
        "residual": Option(
            1.0, "planefit only: Huber scale of the robust fit", kind="float", lo=0.0, lo_open=True, unit="px"
        ),
    },  # fmt: skip
    check=_check,
    memory=lambda h, w, ndisp: 64 * h * w,
    seconds_per_mp=2.0,
    order=6,
)
