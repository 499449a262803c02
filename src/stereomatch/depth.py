"""From disparity to depth and a point cloud, and a disparity map a person can look at.

Middlebury's geometry (``calib.txt``, :class:`stereomatch.io.Calib`): a left pixel (x, y) with
disparity d at full resolution lies at depth ``Z = baseline * f / (d + doffs)`` (millimetres,
the baseline's unit), and at ``X = (x - cx) * Z / f``, ``Y = (y - cy) * Z / f`` in the left
camera's frame (x right, y down, z forward). A map computed at a working ``scale`` (the paper's
resize) has disparities d_s = d * scale on a grid whose pixel centres sit at
``(x_s + 0.5) / scale - 0.5`` of the full-size image; both are converted back before the
formulas above, so a quarter-size map gives the same depths as the full-size one would.
"""

from __future__ import annotations

import os

import cv2
import numpy as np

from .io import Calib, atomic_write

__all__ = ["depth_from_disparity", "point_cloud", "write_ply", "colorize"]


def _full_size(disp: np.ndarray, scale: float) -> np.ndarray:
    if not (isinstance(scale, (int, float)) and np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a positive number, got {scale!r}")
    return np.asarray(disp, np.float64) / scale


def depth_from_disparity(disp: np.ndarray, calib: Calib, scale: float = 1.0) -> np.ndarray:
    """Depth of every pixel of a left disparity map.

    Parameters
    ----------
    disp : (H, W) ndarray
        Left disparity at the working resolution, pixels; NaN or ±inf invalid.
    calib : Calib
        The pair's calibration (full size).
    scale : float
        The working scale the map was computed at (its width / the calibration's width).

    Returns
    -------
    (H, W) ndarray of float32
        Z in the baseline's unit (millimetres for Middlebury); NaN where the disparity is
        invalid or ``d + doffs <= 0`` (at or beyond infinity).
    """
    d = _full_size(disp, scale) + calib.doffs
    f = float(calib.cam0[0, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(np.isfinite(d) & (d > 0), calib.baseline * f / d, np.nan)
    return z.astype(np.float32)


def point_cloud(disp: np.ndarray, calib: Calib, colour: np.ndarray | None = None,
                scale: float = 1.0) -> tuple[np.ndarray, np.ndarray | None]:  # fmt: skip
    """The valid pixels of a left disparity map as 3-D points in the left camera's frame.

    Parameters
    ----------
    disp : (H, W) ndarray
        Left disparity at the working resolution, pixels; NaN invalid.
    calib : Calib
    colour : (H, W) or (H, W, 3) ndarray of uint8, optional
        The left view at the same resolution (RGB, or gray), for the points' colours.
    scale : float
        The working scale (see :func:`depth_from_disparity`).

    Returns
    -------
    points : (N, 3) ndarray of float32
        X, Y, Z, in the baseline's unit, row by row (N = the pixels with a finite depth).
    colours : (N, 3) ndarray of uint8 or None
    """
    z = depth_from_disparity(disp, calib, scale).astype(np.float64)
    h, w = z.shape
    f, cx, cy = float(calib.cam0[0, 0]), float(calib.cam0[0, 2]), float(calib.cam0[1, 2])
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    xf, yf = (xs + 0.5) / scale - 0.5, (ys + 0.5) / scale - 0.5  # full-size pixel centres
    keep = np.isfinite(z)
    pts = np.stack([(xf - cx) * z / f, (yf - cy) * z / f, z], axis=-1)[keep].astype(np.float32)
    if colour is None:
        return pts, None
    c = np.asarray(colour)
    if c.shape[:2] != (h, w):
        raise ValueError(f"colour image {c.shape[:2]} differs from the map's size {(h, w)}")
    c = np.repeat(c[..., None], 3, axis=-1) if c.ndim == 2 else c[..., :3]
    return pts, np.ascontiguousarray(c[keep], np.uint8)


def write_ply(path: str | os.PathLike, points: np.ndarray, colours: np.ndarray | None = None) -> None:
    """Write points (N, 3) float32 (and colours (N, 3) uint8) as a binary little-endian PLY,
    atomically (MeshLab, CloudCompare and Open3D read it)."""
    pts = np.ascontiguousarray(points, "<f4")
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"{path}: points must be (N, 3), got {pts.shape}")
    props = ["property float x", "property float y", "property float z"]
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if colours is not None:
        col = np.ascontiguousarray(colours, np.uint8)
        if col.shape != pts.shape:
            raise ValueError(f"{path}: colours {col.shape} do not match points {pts.shape}")
        props += ["property uchar red", "property uchar green", "property uchar blue"]
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    rec = np.empty(len(pts), dtype=fields)
    rec["x"], rec["y"], rec["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    if colours is not None:
        rec["red"], rec["green"], rec["blue"] = col[:, 0], col[:, 1], col[:, 2]
    header = "\n".join(["ply", "format binary_little_endian 1.0", f"element vertex {len(pts)}", *props,
                        "end_header"]) + "\n"  # fmt: skip
    with atomic_write(path, "wb") as fh:
        fh.write(header.encode("ascii"))
        fh.write(rec.tobytes())


def colorize(disp: np.ndarray, lo: float, hi: float, bar: bool = True) -> np.ndarray:
    """A disparity map as an RGB image with one fixed colour map (OpenCV's TURBO: near is red,
    far is blue), ``lo``..``hi`` pixels mapped to its ends, invalid pixels black; with ``bar`` a
    colour bar under the map, labelled in pixels at both ends and the middle.

    Returns
    -------
    (H', W, 3) ndarray of uint8
        RGB; H' = H + the bar's height.
    """
    d = np.asarray(disp, np.float64)
    if not hi > lo:
        raise ValueError(f"colour range needs hi > lo, got [{lo}, {hi}]")
    valid = np.isfinite(d)
    t = np.clip((np.where(valid, d, lo) - lo) / (hi - lo), 0, 1)
    bgr = cv2.applyColorMap(np.rint(t * 255).astype(np.uint8), cv2.COLORMAP_TURBO)
    bgr[~valid] = 0
    if bar:
        w = d.shape[1]
        strip = cv2.applyColorMap(np.tile(np.linspace(0, 255, w).astype(np.uint8), (12, 1)), cv2.COLORMAP_TURBO)
        labels = np.full((18, w, 3), 255, np.uint8)
        for frac, align in ((0.0, 0), (0.5, 1), (1.0, 2)):
            text = f"{lo + frac * (hi - lo):g} px"
            (tw, _), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, 0.4, 1)
            x = [2, (w - tw) // 2, w - tw - 2][align]
            cv2.putText(labels, text, (max(0, x), 13), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        bgr = np.vstack([bgr, strip, labels])
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
