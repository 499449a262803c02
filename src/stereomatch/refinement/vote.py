"""Iterative region voting (Mei, Sun, Zhou, Jiao, Wang & Zhang, ICCV Workshops 2011, Sec. 2.4):
an invalid pixel takes the disparity most of the valid pixels of its support region agree on.

The support region is the cross-based one of :mod:`stereomatch.support` on the left
view (arms bounded by ``vote.intensity`` and ``vote.arm``; on its RGB channels with
``vote.colour`` and the colour views, as Mei et al. define it): the union, over p's vertical
segment, of the horizontal segments. The valid disparities in it, rounded to integers, vote;
the winner d* fills p when there are more than ``vote.min`` votes (Mei et al.'s τ_S, 20) and d*
has more than ``vote.ratio`` (τ_H, 0.4) of them. ``vote.iterations`` passes, each reading the previous pass's map (so
the result does not depend on the order pixels are visited); filled pixels vote in the next
pass. Pixels left invalid keep their label for ``fill``.
"""

from __future__ import annotations

import cv2
import numba
import numpy as np

from ..spec import Option, RefinementSpec
from ..support import MAX_ARM, arm_check, arms, colour_planes

__all__ = ["vote", "vote_reference", "SPEC"]


@numba.njit(cache=True, inline="always")
def _count_row(bins, hist, qy, x0, x1, sign):  # pragma: no cover - compiled
    """Add (sign 1) or remove (-1) the votes of row ``qy``, columns [x0, x1] (the invalid pixels
    into the last bin, which never wins); the number of pixels, signed. Even and odd columns
    count into the two rows of ``hist`` (2, ndisp + 1): neighbours mostly agree, and repeated
    increments of one bin would wait on each other."""
    row = bins[qy]
    for qx in range(np.uint64(x0), np.uint64(x1 + 1)):  # unsigned: no negative-index tests
        hist[qx & np.uint64(1), np.uint64(row[qx])] += sign
    return sign * (x1 - x0 + 1)


@numba.njit(cache=True, parallel=True, nogil=True)
def _bins(disp, ndisp):  # pragma: no cover - compiled
    """Each pixel's vote: its disparity rounded and clipped to [0, ndisp - 1], ndisp where
    invalid (NaN); (H, W) int32. Rounded once per pass, not once per region that reads it."""
    h, w = disp.shape
    out = np.empty((h, w), np.int32)
    for y in numba.prange(h):
        for x in range(w):
            v = disp[y, x]
            out[y, x] = ndisp if np.isnan(v) else min(max(int(np.rint(v)), 0), ndisp - 1)
    return out


@numba.njit(cache=True, parallel=True, nogil=True)
def _vote_pass(disp, a, ndisp, min_votes, ratio, recheck, threads):  # pragma: no cover - compiled
    """One pass over the invalid pixels where ``recheck`` (H, W) bool, or all of them (None).

    Column by column: the region of (y, x) is the rows [y - up, y + down] of the horizontal
    segments around column x, and those segments do not depend on y, so the votes of the rows a
    pixel shares with the previous one in its column are kept (a window sliding down). Each of
    the ``threads`` contiguous shares of the parallel loop takes every ``threads``-th column
    (the invalid pixels crowd where the occlusions are, so contiguous blocks of columns left one
    thread waiting on the other)."""
    h, w = disp.shape
    out = disp.copy()
    bins = _bins(disp, ndisp)
    share = -(-w // threads)
    for j in numba.prange(share * threads):
        x = (j % share) * threads + j // share
        if x >= w:
            continue
        hist = np.zeros((2, ndisp + 1), np.int32)
        total = 0  # pixels counted, valid or not (the valid ones: total less the last bins)
        lo, hi = 0, -1  # the rows counted in hist: none
        for y in range(h):
            if not np.isnan(disp[y, x]):
                continue
            if recheck is not None and not recheck[y, x]:
                continue
            y0, y1 = y - a[2, y, x], y + a[3, y, x]
            if y0 > hi or y1 < lo:  # no row in common: start afresh
                hist[:] = 0
                total = 0
                lo, hi = y0, y0 - 1
            while lo < y0:
                total += _count_row(bins, hist, lo, x - a[0, lo, x], x + a[1, lo, x], -1)
                lo += 1
            while lo > y0:
                lo -= 1
                total += _count_row(bins, hist, lo, x - a[0, lo, x], x + a[1, lo, x], 1)
            while hi > y1:
                total += _count_row(bins, hist, hi, x - a[0, hi, x], x + a[1, hi, x], -1)
                hi -= 1
            while hi < y1:
                hi += 1
                total += _count_row(bins, hist, hi, x - a[0, hi, x], x + a[1, hi, x], 1)
            valid = total - hist[0, ndisp] - hist[1, ndisp]
            if valid <= min_votes:  # Mei et al.: more than tau_S votes
                continue
            best, most = 0, hist[0, 0] + hist[1, 0]
            for k in range(1, ndisp):
                n = hist[0, k] + hist[1, k]
                if n > most:
                    best, most = k, n
            if most > ratio * valid:
                out[y, x] = best
    return out


def vote(disp, view, ndisp: int, intensity=20.0, arm=17, min_votes=20, ratio=0.4, iterations=5) -> np.ndarray:
    """Invalid (NaN) pixels of ``disp`` (H, W) filled by region voting on the (H, W) or
    (C, H, W) ``view``; (H, W) float32 (see the module docstring)."""
    a = arms(view, intensity, arm)
    out = np.ascontiguousarray(disp, np.float32)
    recheck = None
    # A pixel whose region holds no pixel the previous pass filled counts the same votes as
    # then, when they did not fill it: only pixels within an arm's reach of a new fill are redone.
    reach = np.ones((2 * arm + 1, 2 * arm + 1), np.uint8)
    for _ in range(iterations):
        nxt = _vote_pass(out, a, int(ndisp), int(min_votes), float(ratio), recheck, numba.get_num_threads())
        filled = np.isnan(out) & ~np.isnan(nxt)
        if not filled.any():
            break
        recheck = cv2.dilate(filled.view(np.uint8), reach).view(bool)
        out = nxt
    return out


def vote_reference(disp, view, ndisp: int, intensity=20.0, arm=17, min_votes=20, ratio=0.4, iterations=5):
    """:func:`vote` in plain numpy, pixel by pixel (small inputs)."""
    from ..support import arms_reference

    a = arms_reference(view, intensity, arm)
    cur = np.asarray(disp, np.float32).copy()
    h, w = cur.shape
    for _ in range(iterations):
        nxt = cur.copy()
        for y, x in zip(*np.nonzero(np.isnan(cur))):
            vals = [cur[qy, qx] for qy in range(y - a[2, y, x], y + a[3, y, x] + 1)
                    for qx in range(x - a[0, qy, x], x + a[1, qy, x] + 1) if not np.isnan(cur[qy, qx])]  # fmt: skip
            if len(vals) <= min_votes:
                continue
            counts = np.bincount(np.clip(np.rint(vals).astype(int), 0, ndisp - 1), minlength=ndisp)
            if counts.max() > ratio * len(vals):
                nxt[y, x] = np.argmax(counts)
        cur = nxt
    return cur


def apply(state, intensity, arm, min, ratio, iterations, colour=False):  # noqa: A002 - the option names
    """The refinement step: regions of the left view, or of its colour view with ``colour``."""
    view = colour_planes(state.colour, state.left.shape, "vote.colour")[0] if colour else state.left
    state.replace(vote(state.disp, view, state.ndisp, intensity, arm, min, ratio, iterations))


SPEC = RefinementSpec(
    name="vote",
    summary="iterative region voting (Mei et al. 2011): invalid pixels take their support region's majority",
    apply=apply,
    options={
        "intensity": Option(
            20.0,
            "vote only: largest intensity difference inside an arm",
            kind="float",
            lo=0,
            lo_open=True,
            unit="grey levels",
        ),
        "arm": Option(17, "vote only: longest arm of the support region", kind="int", lo=1, hi=MAX_ARM, unit="px"),
        "min": Option(
            20, "vote only: the votes must be more than this many (Mei et al.'s tau_S)", kind="int", lo=0, hi=10**6
        ),
        "ratio": Option(0.4, "vote only: share of the votes the winner needs (exclusive)", kind="float", lo=0, hi=1),
        "iterations": Option(5, "vote only: passes", kind="int", lo=1, hi=20),
        "colour": Option(False, "vote only: regions bounded on the RGB channels (needs the colour views)", kind="bool"),
    },  # fmt: skip
    check=arm_check("arm"),
    memory=lambda h, w, ndisp: 36 * h * w,  # the (4, H, W) int16 arms, two maps and the int32 votes
    # the 0.3 spellings, deprecated
    legacy={
        "vote_intensity": "intensity",
        "vote_arm": "arm",
        "vote_min": "min",
        "vote_ratio": "ratio",
        "vote_iterations": "iterations",
    },
    order=3,
    seconds_per_mp=0.8,  # measured 0.79 core-s/MP at 1436 x 992 (0.26 at Motorcycle's shorter arms)
)
