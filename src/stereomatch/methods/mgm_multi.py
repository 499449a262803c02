"""Multiscale MGM (Facciolo's ``mgm_multi`` of s2p, 2016): MGM coarse to fine, each scale
searching only the disparities the scale below allows at each pixel.

The views are halved ``scales`` times (a Gaussian of σ 0.8 px, then the mean of each 2 × 2
block, so a coarse pixel sits between its four fine ones; s2p's σ). The coarsest scale runs MGM
over the whole range; each finer scale doubles the map below it and lets pixel p search

    [min − slack, max + slack],   min, max over the doubled map within ``radius`` coarse pixels,

(s2p's ``MULTISCALE_MINMAX_UPSAMPLE_RADIUS`` 4 and ``_SLACK`` 8). The full-resolution scale's
sums give the map, its sub-pixel fit and the right map as in MGM (:mod:`.mgm`).

How a range is kept: the cost of a disparity outside p's range is set to ``F = C_max + 2 P2 + 1``
(C_max the largest level of C; :func:`.semiglobal.forbidden_level`), which no path minimum ever
takes — a path value there is at least F, above any in-range value's C + P2 and above every
min + P2 — so the in-range sums are those of a recursion over the ranges alone, and the winner
is always in range (a test builds the range-limited recursion directly, with infinite costs
outside). C's levels leave room for F, so that the sums still fit uint16 (census); a continuous
cost gets a quarter of the finest step's levels for it. The whole (H, W, D) volume is still
aggregated: the range makes the search robust (a wrong match outside what the coarse scale saw
cannot win), not cheaper; s2p's per-pixel variable-depth volume, which would, is not built here.
"""

from __future__ import annotations

import cv2
import numba
import numpy as np
from scipy import ndimage

from ..spec import MethodSpec, Option
from . import more_global as mg
from . import semiglobal as sg

OPTIONS = {
    **mg.OPTIONS,
    # 1: the lower tune-side bad-2 of 1, 2 and 3 on both protocol splits at MGM's chosen values (in-sample)
    "scales": Option(1, "coarser scales below the full one (each halves the views)", kind="int", lo=0, hi=6),
    "radius": Option(4, "the range of a pixel spans the coarser map's values within this radius", kind="int", lo=0,
                     hi=32, unit="coarse px"),
    "slack": Option(8, "disparities added on each side of that span", kind="int", lo=0, hi=256,
                    unit="disparities"),
}  # fmt: skip

#: The smallest views a coarser scale is still made from (s2p: longer side > 100, shorter > 50).
MIN_SIDES = (50, 100)


def halve(img: np.ndarray) -> np.ndarray:
    """(H, W) -> (ceil(H/2), ceil(W/2)) float64: Gaussian σ 0.8, then each 2 × 2 block's mean
    (an odd side's last row or column repeated)."""
    h, w = img.shape
    padded = np.pad(np.asarray(img, np.float64), ((0, h % 2), (0, w % 2)), mode="edge")
    blurred = cv2.GaussianBlur(padded, (0, 0), 0.8, borderType=cv2.BORDER_REPLICATE)
    return 0.25 * (blurred[0::2, 0::2] + blurred[1::2, 0::2] + blurred[0::2, 1::2] + blurred[1::2, 1::2])


def ranges_from(coarse: np.ndarray, shape, ndisp: int, radius: int, slack: int) -> tuple[np.ndarray, np.ndarray]:
    """Each fine pixel's search range (lo, hi: (H, W) int32, inclusive) from the coarse
    scale's integer map (h, w): twice its min and max within ``radius`` coarse pixels, widened
    by ``slack``, clipped to [0, ndisp - 1], each coarse pixel's range given to its 2 × 2 fine ones."""
    size = 2 * radius + 1
    lo = 2 * ndimage.minimum_filter(coarse, size=size, mode="nearest").astype(np.int64) - slack
    hi = 2 * ndimage.maximum_filter(coarse, size=size, mode="nearest").astype(np.int64) + slack
    h, w = shape
    up = lambda a: np.repeat(np.repeat(a, 2, axis=0), 2, axis=1)[:h, :w]  # noqa: E731
    return (np.clip(up(lo), 0, ndisp - 1).astype(np.int32), np.clip(up(hi), 0, ndisp - 1).astype(np.int32))


@numba.njit(cache=True, parallel=True, nogil=True)
def _forbid(C, lo, hi, value):  # pragma: no cover - compiled
    h, w, n = C.shape
    for y in numba.prange(h):
        for x in range(w):
            for d in range(lo[y, x]):
                C[y, x, d] = value
            for d in range(hi[y, x] + 1, n):
                C[y, x, d] = value


def volume(left, right, *, cost, ndisp, paths, P1, P2, p1_rel, p2_rel, p2_adapt, p2_gamma, window, scales, radius,
           slack, ranges=None):  # fmt: skip
    """The aggregated volume S of the full-resolution scale (H, W, D; uint16 where the sums fit,
    else uint32) and its scale, with each pixel's range from the coarser scales (``ranges``:
    given instead, (lo, hi) inclusive; the tests)."""
    if ranges is None and scales > 0 and min(left.shape) > MIN_SIDES[0] and max(left.shape) > MIN_SIDES[1]:
        small = max(2, -(-ndisp // 2))
        coarse = coarse_map(halve(left), halve(right), cost=cost, ndisp=small, paths=paths, P1=P1, P2=P2,
                            p1_rel=p1_rel, p2_rel=p2_rel, p2_adapt=p2_adapt, p2_gamma=p2_gamma, window=window,
                            scales=scales - 1, radius=radius, slack=slack)  # fmt: skip
        ranges = ranges_from(coarse, left.shape, ndisp, radius, slack)
    p1, p2 = sg.penalties(SPEC, cost, P1, P2, p1_rel, p2_rel)
    levels, narrow = sg.quantisation(cost, p2, paths, forbid=True)
    C, scale = sg.quantised_volume(left, right, ndisp, cost, cost.spec.pixel_window if window is None else window,
                                   levels)  # fmt: skip
    q1, q2 = int(round(p1 * scale)), int(round(p2 * scale))
    if ranges is not None:
        _forbid(C, *(np.ascontiguousarray(r, np.int32) for r in ranges), np.uint16(sg.forbidden_level(levels, q2)))
    S = mg.aggregate(C, np.ascontiguousarray(left, np.float32), paths, q1, q2, p2_gamma, p2_adapt, narrow)
    return S, scale


def coarse_map(left, right, **kw) -> np.ndarray:
    """One coarser scale's integer winners (h, w) int32 (its own coarser scales first)."""
    S, _ = volume(left, right, **kw)
    return np.argmin(S, axis=2).astype(np.int32)


def memory_needed(h: int, w: int, ndisp: int, narrow: bool = False) -> int:
    """Peak bytes: MGM's at full resolution (the coarser scales are done before it starts) and
    the two range images."""
    return mg.memory_needed(h, w, ndisp, narrow) + 8 * h * w


#: The memory model with the sums' width of the bound cost, C holding the forbidden level.
_model = sg.memory_model(lambda: SPEC, memory_needed, forbid=True)


def _match(left, right, want_right, *, cost, ndisp, subpixel, memory_budget, reference, **kw):
    h, w = left.shape
    need = _model(h, w, ndisp, cost, kw["paths"], kw["P1"], kw["P2"], kw["p1_rel"], kw["p2_rel"])
    return sg.run_budgeted("mgm_multi", (h, w), ndisp, need, memory_budget,
                           lambda _scratch: volume(left, right, cost=cost, ndisp=ndisp, **kw), want_right, subpixel,
                           cost)  # fmt: skip


def match_mgm_multi_both(left, right, **kw):
    """Left and right multiscale-MGM disparities from one aggregated volume: two (H, W) float32 maps."""
    return _match(left, right, True, **kw)


def match_mgm_multi(left, right, **kw):
    """Multiscale-MGM disparity; (H, W) float64 inputs, (H, W) float32 output."""
    return _match(left, right, False, **kw)[0]


SPEC = MethodSpec(
    name="mgm_multi",
    summary="multiscale MGM (s2p's mgm_multi): MGM coarse to fine, each pixel's range from the scale below",
    match=match_mgm_multi,
    match_both=match_mgm_multi_both,
    options=OPTIONS,
    check=mg.check,
    memory=_model,
    memory_options=sg.MEMORY_OPTIONS,
    seconds_per_gd=40.0,  # MGM's 30 and a third more for the coarser scales
    post_defaults={"refine": sg.REFINE, "median.size": 5},
    cost_defaults=sg.PENALTIES,
    tune_space={
        "scales": (1, 2),
        "p2_gamma": (8.0, 16.0, 32.0),
        "paths": (4, 8),
        **sg.PENALTY_GRIDS,
        **sg.REFINE_GRIDS,
    },  # fmt: skip
    # the combination the evaluation protocol reports (its rank in its tables)
    protocol={"census": 14},
    optimiser="more-global path sums at each scale, each pixel's range from the scale below; the winner of the "
    "sums, the right map from them",
    order=12,
)
