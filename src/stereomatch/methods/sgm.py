"""Semi-global matching after Hirschmüller (PAMI 2008), with his post-processing by default.

Pixel costs C(p, d) of the chosen cost (census by default in the extended configs; any cost
that builds slices) are aggregated along ``paths`` directions (4, 8 or 16) by

    L_r(p, d) = C(p, d) + min(L_r(p - r, d), L_r(p - r, d ± 1) + P1, min_k L_r(p - r, k) + P2)
                - min_k L_r(p - r, k),

summed over the directions, S(p, d) = Σ_r L_r(p, d), and the winner takes all on S (optional
sub-pixel parabola). P1 penalises a one-disparity step and P2 any larger jump; with
``p2_adapt`` P2 shrinks where the intensity changes along the path,
``P2(p) = max(P1 + 1, P2 · γ / (γ + |I(p) - I(p - r)|))`` with γ = ``p2_gamma`` grey levels,
so depth edges at intensity edges are cheap (Hirschmüller's P2 / |ΔI|, bounded). P1 and P2 are
in the cost's units; None takes ``p1_rel`` / ``p2_rel`` times the cost's declared range (its
``value_range``; a census string's is its number of bits), per cost in this module's
``cost_defaults`` (the tune grids centre on ``semiglobal.GRID_CENTRES``, sealed from the real
scenes: census 1/3 and 4/3 of the bits, 8 and 32 for a 24-bit string, Hirschmüller's values, the
other costs derived on generated scenes; the tuning on the 21 protocol scenes chose P2 twice that
with the refinement steps) and, for any other cost, the median of the built-in costs' fractions.

Storage. C is quantised to uint16 over the cost's range — an integer cost (census) with an
integer step chosen so that the sum of the path costs, each at most C_max + P2, fits uint16
(exact, 4 bytes per cell with S); a continuous cost with the finest uint16 step, its sums in
uint32 (6 bytes per cell) — held in the (H, W, D) layout (a pixel's disparities contiguous);
S likewise. Each direction keeps only the
previous one or two rows of L (a ring of three rows). Peak ≈ 4 bytes × H × W × D plus the
ring buffers; a request over ``memory_budget`` stops before any work, as BP's does.

Refinement (on by default here; the paper's six methods have none): the right disparity map
from the same S, ``d_R(x) = argmin_d S(x + d, d)``, for the left-right check, then the steps
of :data:`.semiglobal.REFINE` (:mod:`stereomatch.refinement`): occlusions told from mismatches,
speckles removed, region voting, the fill and a median.

Implementations: compiled numba kernels (rows or columns in parallel) and a plain-numpy
reference (``reference=True``) of the same recursion for tests on small inputs.
"""

from __future__ import annotations

import numba
import numpy as np

from ..scratch import empty as scratch_empty
from ..spec import MethodSpec, OptionError
from .semiglobal import (
    DIRECTIONS,
    MEMORY_OPTIONS,
    OPTIONS,
    PENALTIES,
    PENALTY_GRIDS,
    REFINE,
    REFINE_GRIDS,
    check_penalties,
    memory_model,
    quantisation,
    quantised_volume,
    run_budgeted,
)
from .semiglobal import path_start as _start
from .semiglobal import path_step as _step
from .semiglobal import penalties as _penalties
from .semiglobal import penalty2 as _penalty2


def penalties(cost, P1, P2, p1_rel, p2_rel):
    """P1 and P2 in the cost's units for SGM (:func:`.semiglobal.penalties` with SGM's values)."""
    return _penalties(SPEC, cost, P1, P2, p1_rel, p2_rel)


def _check(values, cost, prefix):
    if values["paths"] not in (4, 8, 16):
        raise OptionError(f"{prefix}.paths={values['paths']!r}: must be 4, 8 or 16")
    check_penalties(values, prefix)


def memory_needed(h: int, w: int, ndisp: int, s_bytes: int = 2) -> int:
    """Peak bytes: C in uint16 and S in uint16 (``s_bytes`` 2) or uint32 (4, when the penalties
    are so large that the path sums overflow 16 bits: :func:`sum_dtype`), the two-row rings
    of L per direction (int32), and ~40 bytes per pixel of images and maps."""
    return (2 + s_bytes) * h * w * ndisp + 3 * w * ndisp * 4 + 40 * h * w


# ----------------------------------------------------------------------------------------------
# compiled kernels
# ----------------------------------------------------------------------------------------------
@numba.njit(cache=True, parallel=True, nogil=True)
def _aggregate_row_pair(C, S, img, p1, p2, gamma, adapt):  # pragma: no cover - compiled
    """Both horizontal paths, rows in parallel: left to right writes S[y] (it may hold
    anything), right to left adds to it, while the row's C and S are still in cache (two
    separate passes read C twice and S once more from memory)."""
    H, W, D = C.shape
    for y in numba.prange(H):
        prev = np.empty(D, S.dtype)  # S's type: 16-bit lanes where the sums fit (semiglobal.lane)
        cur = np.empty(D, S.dtype)
        for dx in (1, -1):
            first = dx > 0
            x0 = 0 if first else W - 1
            m = _start(C[y, x0], prev, S[y, x0], D, first)
            for k in range(1, W):
                x = x0 + dx * k
                q2 = _penalty2(p1, p2, gamma, adapt, img[y, x], img[y, x - dx])
                m = _step(C[y, x], prev, m, cur, S[y, x], p1, q2, D, first)
                prev, cur = cur, prev


@numba.njit(cache=True, parallel=True, nogil=True)
def _aggregate_sweep(C, S, img, dx, dy, p1, p2, gamma, adapt):  # pragma: no cover - compiled
    """A path with a vertical step dy (±1 or ±2): rows in order, pixels of a row in parallel.

    L of the last three rows lives in a ring buffer (only rows y - 1 and y - 2 are read)."""
    H, W, D = C.shape
    ring = np.empty((3, W, D), S.dtype)
    ring_min = np.empty((3, W), np.int32)
    step = 1 if dy > 0 else -1
    y0 = 0 if dy > 0 else H - 1
    ady = abs(dy)
    for k in range(H):
        y = y0 + step * k
        slot = k % 3
        prev_slot = (k - ady) % 3
        for x in numba.prange(W):
            xp = x - dx
            cur = ring[slot, x]
            if k < ady or xp < 0 or xp >= W:
                m = _start(C[y, x], cur, S[y, x], D)
            else:
                q2 = _penalty2(p1, p2, gamma, adapt, img[y, x], img[y - dy, xp])
                m = _step(C[y, x], ring[prev_slot, xp], ring_min[prev_slot, xp], cur, S[y, x], p1, q2, D)
            ring_min[slot, x] = m


@numba.njit(cache=True, parallel=True, nogil=True)
def _aggregate_columns(C, S, img, dy, p1, p2, gamma, adapt, block):  # pragma: no cover - compiled
    """A vertical path (dy = +1 top to bottom, -1 bottom to top): blocks of ``block`` columns in
    parallel, each swept over all rows by one thread. Columns are independent along a vertical
    path, so no thread waits for another (a barrier per row would: :func:`_aggregate_sweep`)."""
    H, W, D = C.shape
    step = 1 if dy > 0 else -1
    y0 = 0 if dy > 0 else H - 1
    for b in numba.prange((W + block - 1) // block):
        xa = b * block
        n = min(W, xa + block) - xa
        prev = np.empty((n, D), S.dtype)
        cur = np.empty((n, D), S.dtype)
        prev_min = np.empty(n, np.int32)
        for i in range(n):
            prev_min[i] = _start(C[y0, xa + i], prev[i], S[y0, xa + i], D)
        for k in range(1, H):
            y = y0 + step * k
            for i in range(n):
                x = xa + i
                q2 = _penalty2(p1, p2, gamma, adapt, img[y, x], img[y - dy, x])
                prev_min[i] = _step(C[y, x], prev[i], prev_min[i], cur[i], S[y, x], p1, q2, D)
            prev, cur = cur, prev


def _column_block(width: int) -> int:
    """Columns per task of :func:`_aggregate_columns`: one wide block per thread (every column
    costs the same; narrower blocks measured slower: 19 ms at 64 columns, 15 ms at 371, for
    Motorcycle's 741 on 2 threads). The result does not depend on it."""
    return -(-width // numba.get_num_threads())


# ----------------------------------------------------------------------------------------------
# plain-numpy reference (small inputs)
# ----------------------------------------------------------------------------------------------
def aggregate_path_reference(C, img, dx, dy, p1, p2, gamma, adapt):
    """L_r of one direction (dx, dy) by the recursion above, pixel by pixel in numpy (int64)."""
    H, W, D = C.shape
    L = np.zeros((H, W, D), np.int64)
    ys = range(H) if dy >= 0 else range(H - 1, -1, -1)
    xs = list(range(W) if dx >= 0 else range(W - 1, -1, -1))
    for y in ys:
        for x in xs:
            yp, xp = y - dy, x - dx
            if not (0 <= yp < H and 0 <= xp < W) or (dy == 0 and dx == 0):
                L[y, x] = C[y, x]
                continue
            prev = L[yp, xp]
            m = prev.min()
            # the kernels' rule itself, run as plain Python (one rule, two callers)
            q2 = int(_penalty2.py_func(p1, p2, gamma, adapt, float(img[y, x]), float(img[yp, xp])))
            up = np.concatenate([prev[1:], [np.iinfo(np.int64).max // 4]]) + p1
            down = np.concatenate([[np.iinfo(np.int64).max // 4], prev[:-1]]) + p1
            L[y, x] = C[y, x] + np.minimum(np.minimum(prev, np.minimum(up, down)), m + q2) - m
    return L


# ----------------------------------------------------------------------------------------------
# driver
# ----------------------------------------------------------------------------------------------
def sgm_volume(left, right, *, cost, ndisp, paths, P1, P2, p2_adapt, p2_gamma, window, p1_rel=None, p2_rel=None,
               reference=False, fast=True, scratch=None):  # fmt: skip
    """The aggregated volume S (H, W, D) and the quantisation scale (S units per cost unit);
    C and S the arrays "C" and "S" of a :class:`~stereomatch.scratch.Scratch` where one is given."""
    p1, p2 = penalties(cost, P1, P2, p1_rel, p2_rel)
    levels, fits_uint16 = quantisation(cost, p2, paths)
    window = cost.spec.pixel_window if window is None else window
    C, scale = quantised_volume(left, right, ndisp, cost, window, levels, fast=fast, scratch=scratch)
    q1, q2 = int(round(p1 * scale)), int(round(p2 * scale))
    img = np.ascontiguousarray(left, np.float32)
    gamma = np.float32(p2_gamma)
    if reference:
        S = np.zeros(C.shape, np.int64)
        for dx, dy in DIRECTIONS[:paths]:
            S += aggregate_path_reference(C, img, dx, dy, q1, q2, float(p2_gamma), p2_adapt)
        return S, scale
    dtype = np.uint16 if fits_uint16 else np.uint32
    S = scratch_empty(scratch, "S", C.shape, dtype)  # written by the horizontal pair
    assert DIRECTIONS[:2] == ((1, 0), (-1, 0))  # every path set starts with the horizontal pair
    _aggregate_row_pair(C, S, img, np.int32(q1), np.int32(q2), gamma, p2_adapt)
    for dx, dy in DIRECTIONS[2:paths]:
        if dx == 0:
            _aggregate_columns(C, S, img, dy, np.int32(q1), np.int32(q2), gamma, p2_adapt, _column_block(C.shape[1]))
        else:
            _aggregate_sweep(C, S, img, dx, dy, np.int32(q1), np.int32(q2), gamma, p2_adapt)
    return S, scale


#: The memory model with the sums' width of the bound cost (a cost not known: uint32).
_model = memory_model(lambda: SPEC, lambda h, w, ndisp, narrow: memory_needed(h, w, ndisp, 2 if narrow else 4))


def _match(left, right, want_right, *, cost, ndisp, paths, P1, P2, p1_rel, p2_rel, p2_adapt, p2_gamma, window,
           subpixel, memory_budget, reference):  # fmt: skip
    h, w = left.shape
    return run_budgeted("sgm", (h, w), ndisp, _model(h, w, ndisp, cost, paths, P1, P2, p1_rel, p2_rel), memory_budget,
                    lambda ws: sgm_volume(left, right, cost=cost, ndisp=ndisp, paths=paths, P1=P1, P2=P2,
                                          p1_rel=p1_rel, p2_rel=p2_rel, p2_adapt=p2_adapt, p2_gamma=p2_gamma,
                                          window=window, reference=reference, scratch=ws),
                    want_right, subpixel, cost)  # fmt: skip


def match_sgm_both(left, right, **kw):
    """Left and right SGM disparities from one aggregated volume: two (H, W) float32 maps."""
    return _match(left, right, True, **kw)


def match_sgm(left, right, **kw):
    """SGM disparity; (H, W) float64 inputs, (H, W) float32 output (see :func:`stereomatch.match`).
    Without the left-right check the right map is not computed."""
    return _match(left, right, False, **kw)[0]


#: SGM's own per-cost choices, over semiglobal.PENALTIES (which stay the centres of the tune
#: grids): stereomatch.tuning on all 21 protocol scenes with the refinement steps
#: (benchmarks/results/defaults-all.json); "*" the medians over the costs.
_SGM_OWN_DEFAULTS = {
    "census": {"paths": 4, "p2_gamma": 8.0, "p2_rel": 2.666667, "speckle.size": 20, "median.size": 5},
    "sad": {"paths": 8, "p2_gamma": 32.0, "speckle.size": 20, "median.size": 5},
    "ncc": {"paths": 4, "p2_gamma": 8.0, "p1_rel": 0.000313, "p2_rel": 0.002344, "speckle.size": 50, "median.size": 5},
    "adcensus": {"paths": 16, "p2_gamma": 32.0, "p1_rel": 0.208, "speckle.size": 20, "median.size": 5},
    "*": {"speckle.size": 20, "median.size": 5},
}

SPEC = MethodSpec(
    name="sgm",
    summary="semi-global matching (Hirschmueller 2008): 4/8/16-path aggregation, P1/P2, LR check, fill, median",
    match=match_sgm,
    match_both=match_sgm_both,
    options=OPTIONS,
    check=_check,
    memory=_model,  # uint16 sums where the cost's fit (census), else uint32
    memory_options=MEMORY_OPTIONS,
    # measured (core-s, 2-core reference machine, without refinement; its speed varies 2x
    # between runs): census 2.3-2.8 per GD at 2990 x 2010, ndisp 800 in 8 strips after the
    # branch-free selection and the write-only first path (matching alone 7.5-8 s wall on
    # 2 cores; the ten full-geometry runs before them fitted 6), most of the spread first-touch
    # page faults of the fresh volumes (~0.5 core-s per GB); 3.5-4.6 at Motorcycle's ndisp 70,
    # where a per-pixel part (codes, maps) weighs; sad 12-16 per GD (not measured again)
    seconds_per_gd={"census": 3.0, "*": 12.0},
    seconds_per_mp=0.3,
    post_defaults={"refine": REFINE},
    # P1 and P2: fractions of the cost's declared range (semiglobal.PENALTIES), paths and p2_gamma
    # per cost (_SGM_OWN_DEFAULTS); the grids a quarter to 4x each cost's sealed centre (GRID_CENTRES)
    cost_defaults={c: {**v, **_SGM_OWN_DEFAULTS.get(c, {})} for c, v in PENALTIES.items()},
    tune_space={"p2_gamma": (8.0, 16.0, 32.0), "paths": (4, 8, 16), **PENALTY_GRIDS, **REFINE_GRIDS},
    # the combinations the evaluation protocol reports (their rank in its tables)
    protocol={
        "census": 0,
        "adcensus": 2,
        "+cbca-census": 4,
        "sad": 9,
        "ncc": 10,
        "+colour-adcensus": 12,
        "+cbca+colour-census": 13,
    },
    optimiser="semi-global path sums (P1, P2); the winner of the sums, the right map from the same sums",
    order=10,
)
