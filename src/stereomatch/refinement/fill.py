"""Filling of invalid pixels, occlusions and mismatches told apart: Hirschmüller's rule (PAMI
2008, Sec. 4.3). Not Mei et al.'s rule (ICCV Workshops 2011, which gives an occlusion the lowest
disparity found and a mismatch the one of the most similar colour).

From each invalid pixel, walk along ``fill.directions`` directions (8 or 16: the semi-global
path directions) to the first valid pixel of the map before filling. An *occluded* pixel belongs
to the farther surface: it takes the second-lowest of the disparities found (the lowest alone
when only one is found; Hirschmüller's choice, which ignores a single low outlier). A
*mismatched* pixel, or one the method left invalid, lies inside a surface: it takes the median
of the disparities found. A pixel whose walks all leave the image stays invalid.

``fill.directions`` 0 is the simpler rule along the row only: every invalid pixel takes the
smaller of the nearest valid disparities to its left and right.
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

from ..directions import DIRECTIONS
from ..metrics import fill_rows  # the ``fill.directions`` 0 rule is the scoring's hole rule
from ..spec import Option, OptionError, RefinementSpec
from . import OCCLUDED

__all__ = ["fill", "fill_reference", "fill_rows", "nearest_along", "SPEC"]


@numba.njit(cache=True, parallel=True, nogil=True)
def _fill(disp, labels, dirs, occluded):  # pragma: no cover - compiled
    h, w = disp.shape
    n = dirs.shape[0]
    out = disp.copy()
    for y in numba.prange(h):
        found = np.empty(n, np.float32)
        for x in range(w):
            if not np.isnan(disp[y, x]):
                continue
            m = 0
            for i in range(n):
                dx, dy = dirs[i, 0], dirs[i, 1]
                qy, qx = y + dy, x + dx
                while 0 <= qy < h and 0 <= qx < w:
                    v = disp[qy, qx]
                    if not np.isnan(v):
                        found[m] = v
                        m += 1
                        break
                    qy += dy
                    qx += dx
            if m == 0:
                continue
            vals = np.sort(found[:m])
            if labels[y, x] == occluded:
                out[y, x] = vals[1] if m > 1 else vals[0]
            elif m % 2:
                out[y, x] = vals[m // 2]
            else:
                out[y, x] = np.float32(0.5) * (vals[m // 2 - 1] + vals[m // 2])
    return out


def fill(disp, labels, directions: int = 16) -> np.ndarray:
    """Invalid (NaN) pixels of ``disp`` (H, W) filled by the rule of the module docstring from
    ``labels`` (H, W) uint8 (:mod:`stereomatch.refinement` labels); (H, W) float32."""
    dirs = np.array(DIRECTIONS[:directions], np.int64)
    return _fill(np.ascontiguousarray(disp, np.float32), np.ascontiguousarray(labels, np.uint8), dirs, OCCLUDED)


def nearest_along(disp: np.ndarray, directions: Sequence[tuple[int, int]]) -> np.ndarray:
    """For every pixel, the first valid disparity met walking from it along each direction
    (dx, dy): (H, W, n) float32, NaN where the walk leaves the image first (plain numpy,
    one step of every walk at a time)."""
    h, w = disp.shape
    out = np.full((h, w, len(directions)), np.nan, np.float32)
    ys, xs = np.mgrid[0:h, 0:w]
    for i, (dx, dy) in enumerate(directions):
        todo = np.ones((h, w), bool)
        k = 1
        while todo.any():
            qy, qx = ys + k * dy, xs + k * dx
            inside = (qy >= 0) & (qy < h) & (qx >= 0) & (qx < w)
            todo &= inside
            v = disp[np.clip(qy, 0, h - 1), np.clip(qx, 0, w - 1)]
            hit = todo & ~np.isnan(v)
            out[hit, i] = v[hit]
            todo &= ~hit
            k += 1
    return out


def fill_reference(disp, labels, directions: int = 16) -> np.ndarray:
    """:func:`fill` in plain numpy (:func:`nearest_along`)."""
    disp = np.asarray(disp, np.float32)
    found = nearest_along(disp, DIRECTIONS[:directions])
    out = disp.copy()
    for y, x in zip(*np.nonzero(np.isnan(disp))):
        vals = np.sort(found[y, x][~np.isnan(found[y, x])])
        if not len(vals):
            continue
        if labels[y, x] == OCCLUDED:
            out[y, x] = vals[1] if len(vals) > 1 else vals[0]
        else:
            out[y, x] = np.float32(np.median(vals))
    return out


def apply(state, directions):
    """The refinement step: fill; the filled pixels become valid."""
    state.replace(fill_rows(state.disp) if directions == 0 else fill(state.disp, state.labels, directions))


def _check(values, shape, prefix):
    if values["directions"] not in (0, 8, 16):
        raise OptionError(f"{prefix}.directions={values['directions']!r}: must be 0 (the row), 8 or 16")


SPEC = RefinementSpec(
    name="fill",
    summary="fill invalid pixels: occlusions from the background, mismatches from the median along 16 directions",
    apply=apply,
    options={
        "directions": Option(
            16,
            "fill only: directions searched for valid neighbours: 8 or 16 (0: the row's smaller neighbour)",
            kind="int",
            lo=0,
            hi=16,
        )
    },  # fmt: skip
    check=_check,
    # the 0.3 spellings, deprecated
    legacy={"fill_directions": "directions"},
    order=4,
    seconds_per_mp=0.05,  # measured <= 0.01 core-s/MP
)
