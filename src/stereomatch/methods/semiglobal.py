"""What the semi-global methods share (SGM, MGM): path directions, the options, the penalties
P1/P2 as fractions of the cost's range, the quantisation of the pixel cost, the adaptive P2, the
winners and the right map from the aggregated volume S.

A method's own module holds its path recursion and its ``MethodSpec``; this module knows no
method by name (the penalties' per-cost values come from the calling method's spec).
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types
from numba.extending import overload

from ..directions import DIRECTIONS  # the 16 paths (shared with the fill step)
from ..disparity import volume_maps, volume_winners
from ..scratch import empty as scratch_empty
from ..scratch import session as scratch_session
from ..spec import Option, OptionError

__all__ = ["DIRECTIONS", "REFINE", "REFINE_GRIDS", "OPTIONS", "PENALTIES", "GRID_CENTRES", "PENALTY_GRIDS",
           "FINE_LEVELS", "penalties", "quantisation", "quantised_volume", "penalty2", "winners",
           "winners_and_right_map", "run_budgeted", "check_penalties", "path_step", "path_start", "lane",
           "step_low", "step_end", "step_excess", "sums_fit_uint16", "memory_model", "MEMORY_OPTIONS"]  # fmt: skip


#: The semi-global methods' refinement (Hirschmüller 2008; Mei et al. 2011): the left-right
#: check telling occlusions from mismatches, speckle removal, region voting, the fill (occlusions
#: from the background, mismatches from the median along 16 directions), a median.
REFINE = ("lr_check", "speckle", "vote", "fill", "median")

#: The refinement knobs the tuning searches (each method's tune space): the speckle size (0:
#: none removed) and the median's size.
REFINE_GRIDS = {"speckle.size": (0, 20, 50), "median.size": (3, 5)}

OPTIONS = {
    "paths": Option(8, "aggregation directions: 4, 8 or 16", kind="int", lo=4, hi=16),
    "P1": Option(None, "penalty of a one-disparity step, cost units (None: p1_rel x the cost's range)", kind="float",
                 lo=0),
    "P2": Option(None, "penalty of a larger jump, cost units, >= P1 (None: p2_rel x the cost's range)", kind="float",
                 lo=0),
    "p1_rel": Option(None, "P1 as a fraction of the cost's declared range (None: the value for the cost)",
                     kind="float", lo=0, lo_open=True),
    "p2_rel": Option(None, "P2 as a fraction of the cost's declared range (None: the value for the cost)",
                     kind="float", lo=0, lo_open=True),
    "p2_adapt": Option(True, "shrink P2 where the intensity changes along the path", kind="bool"),
    "p2_gamma": Option(
        16.0, "intensity change that halves P2 (p2_adapt)", kind="float", lo=0, lo_open=True, unit="grey levels"
    ),
    "window": Option(None, "window of the pixel cost (odd; None: the cost's pixel window)", kind="window", unit="px"),
    "subpixel": Option(True, "sub-pixel refinement of the winner by the selection's fit", kind="bool"),
    "memory_budget": Option(
        None, "memory SGM may use (None: the machine's available memory)", kind="float", lo=0, lo_open=True,
        unit="bytes",
    ),
    "reference": Option(False, "use the plain-numpy reference aggregation (small inputs)", kind="bool",
                        hook=True),
}  # fmt: skip


@numba.njit(cache=True, inline="always")
def penalty2(p1, p2, gamma, adapt, i_here, i_prev):  # pragma: no cover - compiled
    if not adapt:
        return p2
    q = np.int32(p2 * gamma / (gamma + abs(i_here - i_prev)))
    return max(q, p1 + 1) if p2 > p1 else p2


def lane(v, like):
    """``v`` in the lanes of a path step that writes into ``like`` (compiled code only): uint16
    where ``like`` is a uint16 array (the sums fit 16 bits, :func:`sums_fit_uint16`, so every
    value of a step does: below C's levels plus P2, or twice P2 before MGM's halving), else int32.
    numba widens integer arithmetic to int64; truncating each result lets LLVM keep the
    disparity loop in 16 or 32-bit lanes (16 or 8 a vector with AVX2, and a native min, which
    AVX2 lacks for 64 bits): SGM's vertical path 0.50 -> 0.29-0.34 ns a cell in 16-bit lanes."""
    raise NotImplementedError("lane() is for compiled kernels")


@overload(lane, inline="always")
def _lane(v, like):  # pragma: no cover - compiled
    if isinstance(like, types.Array) and like.dtype == types.uint16:
        return lambda v, like: np.uint16(v)
    return lambda v, like: np.int32(v)


@numba.njit(cache=True, inline="always")
def step_low(prev, d, p1, like):  # pragma: no cover - compiled
    """min(L(d - 1), L(d + 1)) + P1 for an inner disparity d, in ``like``'s :func:`lane`."""
    return lane(lane(min(lane(prev[d - 1], like), lane(prev[d + 1], like)), like) + p1, like)


@numba.njit(cache=True, inline="always")
def step_end(prev, k, p1, like):  # pragma: no cover - compiled
    """L(k) + P1 for the one neighbour k of an end of the disparity range, in ``like``'s
    :func:`lane` (the ends' :func:`step_low`)."""
    return lane(lane(prev[k], like) + p1, like)


@numba.njit(cache=True, inline="always")
def step_excess(prev_d, low, jump, prev_min, like):  # pragma: no cover - compiled
    """A predecessor's term of a path step, min(L(d), ``low``, ``jump``) - min L, in ``like``'s
    :func:`lane` (``low``: the neighbours' :func:`step_low`, or at an end of the range
    :func:`step_end`; ``jump``: min L + P2)."""
    return lane(lane(min(lane(prev_d, like), low, jump), like) - prev_min, like)


@numba.njit(cache=True, inline="always")
def path_step(cost, prev, prev_min, out, acc, p1, p2, ndisp, first=False):  # pragma: no cover - compiled
    """One path step for one pixel from one predecessor's ``prev`` = L(p - r, :) and its minimum
    (SGM's, and MGM's where one predecessor is inside the image): out[d] = C + min(L(d),
    L(d ± 1) + P1, min L + P2) - min L, added to the pixel's sums ``acc`` (S[y, x]) in the same
    loop (written, not added, on the ``first`` path: S need not be read while it holds zeros);
    returns min(out). Arithmetic in ``out``'s :func:`lane`."""
    jump = lane(prev_min + p2, out)
    if ndisp == 1:
        v = lane(lane(cost[0], out) + step_excess(prev[0], jump, jump, prev_min, out), out)
        out[0] = v
        acc[0] = v if first else acc[0] + v
        return v
    # the two ends apart, so that the loop over the inner disparities has no branch (it vectorises)
    v = lane(lane(cost[0], out) + step_excess(prev[0], step_end(prev, 1, p1, out), jump, prev_min, out), out)
    out[0] = v
    acc[0] = v if first else acc[0] + v
    best = v
    for d in range(1, ndisp - 1):
        v = lane(lane(cost[d], out) + step_excess(prev[d], step_low(prev, d, p1, out), jump, prev_min, out), out)
        out[d] = v
        acc[d] = v if first else acc[d] + v
        best = min(best, v)
    last = ndisp - 1
    v = lane(lane(cost[last], out) + step_excess(prev[last], step_end(prev, last - 1, p1, out), jump, prev_min, out),
             out)  # fmt: skip
    out[last] = v
    acc[last] = v if first else acc[last] + v
    return min(best, v)


@numba.njit(cache=True, inline="always")
def path_start(cost, out, acc, ndisp, first=False):  # pragma: no cover - compiled
    """A path's first pixel (no predecessor inside the image): L = C, added to its sums
    ``acc``; returns min(L)."""
    m = lane(cost[0], out)
    for d in range(ndisp):
        v = lane(cost[d], out)
        out[d] = v
        acc[d] = cost[d] if first else acc[d] + cost[d]
        m = min(m, v)
    return m


@numba.njit(cache=True, parallel=True, nogil=True)
def _scaled(vol, scale, out):  # pragma: no cover - compiled
    """out = vol * scale as uint16 (np.multiply's result, rows in parallel)."""
    H, W, D = vol.shape
    for y in numba.prange(H):
        for x in range(W):
            for d in range(D):
                out[y, x, d] = np.uint16(vol[y, x, d]) * scale


def quantised_volume(left, right, ndisp, cost, window, levels, fast=True, scratch=None):
    """C as (H, W, D) uint16 with ``levels`` steps over the cost's range, and the step size.

    An integer cost that builds its whole pixel volume (:attr:`CostSpec.integer_volume`) is
    taken from it when the step is an integer (exact, no float slices); ``fast=False`` always
    goes through the slices (the tests compare the two). With a :class:`~stereomatch.scratch.Scratch`
    C is its array "C" (every cell written)."""
    lo, hi = cost.range
    scale = levels / (hi - lo)
    h, w = left.shape
    C = scratch_empty(scratch, "C", (h, w, ndisp), np.uint16)
    vol = cost.spec.integer_volume
    if fast and vol is not None and cost.aggregation is None and window == 1 and lo == 0 and float(scale).is_integer():
        if cost.spec.scaled_integer_volume is not None:  # the volume written once, already scaled
            cost.spec.scaled_integer_volume(left, right, ndisp, int(scale), C, **cost.params)
        else:
            _scaled(np.ascontiguousarray(vol(left, right, ndisp, **cost.params)), np.uint16(scale), C)
        return C, scale
    for d, c in cost.slices(left, right, ndisp, (window,)):
        C[:, :, d] = np.clip(np.rint((c - lo) * scale), 0, levels).astype(np.uint16)
    return C, scale


def sums_fit_uint16(spec, cost, paths, P1, P2, p1_rel, p2_rel, forbid: bool = False) -> bool:
    """Whether the path values and sums of ``cost`` with the method ``spec``'s penalties fit
    uint16 (:func:`quantisation`, with ``forbid`` as there): every path value is below C's
    levels + P2, so the sums of ``paths`` of them are below 65535. A cost not known (None):
    False, the wide case."""
    if cost is None:
        return False
    return quantisation(cost, penalties(spec, cost, P1, P2, p1_rel, p2_rel)[1], paths, forbid)[1]


#: The options a semi-global method's memory model reads (:func:`memory_model`).
MEMORY_OPTIONS = ("cost", "paths", "P1", "P2", "p1_rel", "p2_rel")


def memory_model(spec_of, volume_bytes, forbid: bool = False):
    """A semi-global method's memory model (:attr:`~stereomatch.spec.MethodSpec.memory` with
    :data:`MEMORY_OPTIONS`): ``volume_bytes(h, w, ndisp, narrow)`` with ``narrow`` whether its
    sums fit uint16 for the bound cost (:func:`sums_fit_uint16`, with ``forbid`` for a method
    that keeps per-pixel ranges; ``spec_of()`` the method's spec, defined after the model)."""

    def model(h, w, ndisp, cost=None, paths=8, P1=None, P2=None, p1_rel=None, p2_rel=None):
        return volume_bytes(h, w, ndisp, sums_fit_uint16(spec_of(), cost, paths, P1, P2, p1_rel, p2_rel, forbid))

    return model


def _levels(hi_rel_p2: float, npaths: int) -> int:
    """Quantisation levels so that npaths * (C_max + P2) fits uint16 (at most 4096 levels)."""
    return int(max(16, min(4096, 65535 // (npaths * (1.0 + hi_rel_p2)) - 1)))


def penalties(spec, cost, P1, P2, p1_rel, p2_rel) -> tuple[float, float]:
    """P1 and P2 in the cost's units: as given, else their fractions of the cost's range (the
    method ``spec``'s values for the cost where ``p1_rel``/``p2_rel`` are None)."""
    lo, hi = cost.range
    per_cost = spec.cost_values(cost.name)
    p1 = (per_cost["p1_rel"] if p1_rel is None else p1_rel) * (hi - lo) if P1 is None else P1
    p2 = (per_cost["p2_rel"] if p2_rel is None else p2_rel) * (hi - lo) if P2 is None else P2
    if p2 < p1:
        raise OptionError(f"options.{spec.name}.P2={p2!r}: must be >= P1={p1!r} (after the cost's defaults)")
    return p1, p2


#: C's levels for a cost with continuous values: the finest uint16 step. NCC's best matches sit
#: within 1e-3 of 0 (median 2.6e-4 on Teddy at quarter size); 4096 levels over its range of 2
#: made a third of the pixels tie and took bad-2 from 9 % to 27 % with the winner alone.
FINE_LEVELS = 65535


def quantisation(cost, p2: float, paths: int, forbid: bool = False) -> tuple[int, bool]:
    """Levels of C over the cost's range, and whether the path sums S fit uint16 (else uint32).

    An integer pixel cost (census) takes an integer step that keeps it exact and sums that fit
    uint16 where they can; a continuous one the finest uint16 step (:data:`FINE_LEVELS`), its
    sums in uint32. With ``forbid`` C must also hold :func:`forbidden_level` (every path value
    then stays below levels + 3 P2 + 1 instead of levels + P2)."""
    lo, hi = cost.range
    k = 3 if forbid else 1
    if cost.integer:
        levels = _levels(k * p2 / (hi - lo), paths)
        levels = max(int(hi - lo), int(levels // (hi - lo) * (hi - lo)))
    else:
        levels = FINE_LEVELS // 4 if forbid else FINE_LEVELS
    q2 = int(round(p2 * levels / (hi - lo)))
    return levels, paths * (levels + k * q2 + int(forbid)) < 65535


def forbidden_level(levels: int, q2: int) -> int:
    """A cost no path minimum ever takes: above C's levels + 2 P2, so a path value there (at
    least this) exceeds every in-range value (at most C + P2) and every min + P2 (C's uint16
    bounds it; :func:`quantisation` with ``forbid`` leaves room for it)."""
    return min(65535, levels + 2 * q2 + 1)


#: P1 and P2 as fractions of each cost's declared range, the defaults where a method sets none
#: (in-sample for the real sets; the protocol's grids centre on :data:`GRID_CENTRES` instead):
#: census Hirschmüller's 8 and 32 per 24 bits, the others chosen by hand on the scikit-image
#: Motorcycle (sad 8 and 96 of 255 grey levels, mse 100 and 2000 of 255^2); ncc and adcensus
#: chosen on all 21 protocol scenes (benchmarks/results/defaults-all.json; NCC's best matches
#: sit near 0, so its penalties are small); "*" the medians, for any other cost.
PENALTIES = {
    "sad": {"p1_rel": 8.0 / 255, "p2_rel": 96.0 / 255},
    "mse": {"p1_rel": 100.0 / 255**2, "p2_rel": 2000.0 / 255**2},
    "ncc": {"p1_rel": 0.00125, "p2_rel": 0.009375},
    "census": {"p1_rel": 1.0 / 3, "p2_rel": 4.0 / 3},
    "adcensus": {"p1_rel": 0.104, "p2_rel": 1.04},
    "*": {"p1_rel": 8.0 / 255, "p2_rel": 96.0 / 255},
}


def _grid(value: float, factors: tuple) -> tuple:
    return tuple(round(f * value, 6) for f in factors)


#: The centres of the penalty grids the protocol searches, sealed from every real scene: census
#: Hirschmüller's 8 and 32 per 24 bits (the literature), the other costs derived on generated
#: scenes only by benchmarks/derive_grid_centres.py (its output: benchmarks/results/
#: grid-centres.json, which a test compares with these); "*" the census fractions.
GRID_CENTRES = {
    "sad": {"p1_rel": 0.0417, "p2_rel": 1.33},
    "mse": {"p1_rel": 0.0208, "p2_rel": 0.0417},
    "ncc": {"p1_rel": 0.00521, "p2_rel": 0.00521},
    "census": {"p1_rel": 1.0 / 3, "p2_rel": 4.0 / 3},
    "adcensus": {"p1_rel": 0.333, "p2_rel": 1.33},
    "*": {"p1_rel": 1.0 / 3, "p2_rel": 4.0 / 3},
}

#: The penalty grids of the tune space: a quarter to 4x each cost's grid centre (the middle).
PENALTY_GRIDS = {
    "p1_rel": {c: _grid(v["p1_rel"], (0.25, 0.5, 1.0, 2.0, 4.0)) for c, v in GRID_CENTRES.items()},
    "p2_rel": {c: _grid(v["p2_rel"], (0.25, 0.5, 1.0, 2.0, 4.0)) for c, v in GRID_CENTRES.items()},
}


def check_penalties(values, prefix) -> None:
    """P2 >= P1, given absolutely or as fractions (a method's ``check``)."""
    p1, p2 = values["P1"], values["P2"]
    if p1 is not None and p2 is not None and p2 < p1:
        raise OptionError(f"{prefix}.P2={p2!r}: must be >= P1={p1!r}")
    r1, r2 = values["p1_rel"], values["p2_rel"]
    if p1 is None and p2 is None and r1 is not None and r2 is not None and r2 < r1 * (1 - 1e-6):
        raise OptionError(f"{prefix}.p2_rel={r2!r}: must be >= p1_rel={r1!r}")


def run_budgeted(method: str, shape, ndisp: int, need: int, memory_budget, volume, want_right: bool, subpixel: bool,
             cost=None):  # fmt: skip
    """A semi-global method's whole run: the budget check for ``need`` bytes (plus what the
    cost's aggregation step holds) before any work, then ``volume(scratch)`` (the aggregated S
    and its scale; ``scratch`` a :class:`~stereomatch.scratch.Scratch` for its volumes, kept for
    the next call), then the disparity selection :func:`stereomatch.disparity.volume_maps`
    (fresh maps: nothing of the scratch volumes leaves the session)."""
    from ..memory import check_budget

    if cost is not None and cost.aggregation is not None:
        need += cost.aggregation.spec.memory(*shape)
    check_budget(method, shape, ndisp, need, memory_budget)
    with scratch_session() as ws:
        S, _ = volume(ws)
        return volume_maps(S, want_right, subpixel, None if cost is None else cost.subpixel)


#: The 0.4 names of :func:`stereomatch.disparity.volume_maps` and its kernel (the disparity
#: selection from a held volume is disparity.py's, shared by every method that holds one).
winners_and_right_map = volume_maps
winners = volume_winners
