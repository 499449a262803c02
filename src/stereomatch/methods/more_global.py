"""The more-global path recursion of MGM (Facciolo, de Franchis & Meinhardt, BMVC 2015) and its
kernels: for a direction r, with r⊥ the direction a quarter turn from it,

    L_r(p, d) = C(p, d) + ½ Σ_{q ∈ {p − r, p − r⊥}} [ min(L_r(q, d), L_r(q, d ± 1) + P1,
                                                          min_k L_r(q, k) + P2) − min_k L_r(q, k) ]

(a predecessor outside the image is left out, and the other one counts whole), summed over 4 or
8 directions into S. Integer arithmetic throughout (the half is a floor division), so the
compiled kernels and the numpy reference :func:`path_reference` agree exactly. Used by the
methods :mod:`.mgm` and :mod:`.mgm_multi`.

Order: the predecessors of a pixel must come first. :func:`_path` walks the pixels one after
another (rows or columns in :func:`scan` order). The method runs them in parallel
(:func:`_path_parallel`): an axis direction, whose wavefronts ``a x + b y = t`` of independent
pixels (:func:`wavefront`) are anti-diagonals, tile by tile (:func:`_path_tiles`: a tile
anti-diagonal at a time, each tile in scan order); a diagonal one, whose wavefronts are whole
rows or columns, a block of lines at a time in trapezoids and the triangles between them
(:func:`_path_diamonds`): two barriers per block instead of one per line — the same recursion on
the same values, so the same volume bit for bit (tests/test_mgm.py).
Storage: C (uint16), one direction's L and S: uint16 each where the path sums fit 16 bits (census;
:func:`.semiglobal.sums_fit_uint16`), else int32 and uint32: 6 or 10 bytes per cell.
"""

from __future__ import annotations

import numba
import numpy as np

from ..prefetch import prefetch_cells
from ..scratch import empty as scratch_empty
from ..spec import Option, OptionError
from . import semiglobal as sg
from .semiglobal import lane, step_end, step_excess, step_low

#: The 8 directions (dx, dy) of MGM; the first 4 are the 4-direction set.
DIRECTIONS = sg.DIRECTIONS[:8]

OPTIONS = {**sg.OPTIONS, "paths": Option(8, "aggregation directions: 4 or 8", kind="int", lo=4, hi=8)}


def check(values, cost, prefix):
    if values["paths"] not in (4, 8):
        raise OptionError(f"{prefix}.paths={values['paths']!r}: MGM takes 4 or 8 directions")
    sg.check_penalties(values, prefix)


def memory_needed(h: int, w: int, ndisp: int, narrow: bool = False) -> int:
    """Peak bytes: C (uint16), one direction's L and S (uint16 each where the cost's path sums
    fit, ``narrow``: :func:`.semiglobal.sums_fit_uint16`; else int32 and uint32), images and maps."""
    return (6 if narrow else 10) * h * w * ndisp + 40 * h * w


def perpendicular(dx: int, dy: int) -> tuple[int, int]:
    """r⊥: r turned a quarter turn (x right, y down)."""
    return -dy, dx


def scan(dx: int, dy: int, h: int, w: int):
    """(row_major, sign_outer, sign_inner): an order of the pixels in which p − r and p − r⊥ both
    come before p (lexicographic on (outer, inner), each walked in its sign's direction)."""
    preds = [(-dx, -dy), (-perpendicular(dx, dy)[0], -perpendicular(dx, dy)[1])]
    for row_major in (True, False):
        for so in (1, -1):
            for si in (1, -1):
                ok = True
                for ox, oy in preds:
                    o_out, o_in = (oy, ox) if row_major else (ox, oy)
                    if not (so * o_out < 0 or (o_out == 0 and si * o_in < 0)):
                        ok = False
                if ok:
                    return row_major, so, si
    raise ValueError(f"no scan order for direction {(dx, dy)}")  # pragma: no cover - every r has one


@numba.njit(cache=True, inline="always")
def _halved(c, ta, tb, like):  # pragma: no cover - compiled
    """C + (t_a + t_b) // 2 in ``like``'s :func:`~.semiglobal.lane`."""
    return lane(lane(c, like) + lane(lane(ta + tb, like) >> 1, like), like)


@numba.njit(cache=True, inline="always")
def _step2(cost, la, ma, qa, lb, mb, qb, out, acc, p1, ndisp, first):  # pragma: no cover - compiled
    """One step from both predecessors: out[d] = C + (t_a(d) + t_b(d)) // 2 with each term
    t(d) = min(L(d), L(d ± 1) + P1, min L + P2') - min L (P2' that predecessor's adapted P2,
    :func:`~.semiglobal.step_excess`), added to ``acc`` (written on the ``first`` direction, a
    compile-time constant: S is not read while it holds nothing); returns min(out). The two ends apart,
    so that the loop over the inner disparities has no branch (it vectorises); arithmetic in
    ``out``'s lane (uint16 where the sums fit 16 bits, else int32)."""
    ja, jb = lane(ma + qa, out), lane(mb + qb, out)
    if ndisp == 1:
        v = _halved(cost[0], step_excess(la[0], ja, ja, ma, out), step_excess(lb[0], jb, jb, mb, out), out)
        out[0] = v
        acc[0] = v if first else acc[0] + v
        return v
    ta = step_excess(la[0], step_end(la, 1, p1, out), ja, ma, out)
    tb = step_excess(lb[0], step_end(lb, 1, p1, out), jb, mb, out)
    v = _halved(cost[0], ta, tb, out)
    out[0] = v
    acc[0] = v if first else acc[0] + v
    best = v
    for d in range(1, ndisp - 1):
        ta = step_excess(la[d], step_low(la, d, p1, out), ja, ma, out)
        tb = step_excess(lb[d], step_low(lb, d, p1, out), jb, mb, out)
        v = _halved(cost[d], ta, tb, out)
        out[d] = v
        acc[d] = v if first else acc[d] + v
        best = min(best, v)
    e = ndisp - 1
    ta = step_excess(la[e], step_end(la, e - 1, p1, out), ja, ma, out)
    tb = step_excess(lb[e], step_end(lb, e - 1, p1, out), jb, mb, out)
    v = _halved(cost[e], ta, tb, out)
    out[e] = v
    acc[e] = v if first else acc[e] + v
    return min(best, v)


@numba.njit(cache=True, inline="always")
def _pixel(C, img, L, S, mins, x, y, dx, dy, p1, p2, gamma, adapt, first=False):  # pragma: no cover - compiled
    """L_r(y, x, :) and its minimum from the two predecessors (already computed), added to S
    (no separate pass over the volume per direction); one predecessor inside the image counts
    whole (SGM's step), none leaves L = C. On the ``first`` direction (a compile-time constant)
    L is written into S instead of added to it. Arithmetic in L's lane (:func:`.semiglobal.lane`:
    uint16 where L is, else int32): every value is below C's levels plus P2, which uint16 holds
    where :func:`.semiglobal.sums_fit_uint16`."""
    H, W, D = C.shape
    px, py = -dy, dx
    ax, ay, bx, by = x - dx, y - dy, x - px, y - py
    has_a = 0 <= ax < W and 0 <= ay < H
    has_b = 0 <= bx < W and 0 <= by < H
    cost, out, acc = C[y, x], L[y, x], S[y, x]
    if has_a and has_b:
        qa = np.int32(sg.penalty2(p1, p2, gamma, adapt, img[y, x], img[ay, ax]))
        qb = np.int32(sg.penalty2(p1, p2, gamma, adapt, img[y, x], img[by, bx]))
        mins[y, x] = _step2(cost, L[ay, ax], mins[ay, ax], qa, L[by, bx], mins[by, bx], qb, out, acc, p1, D, first)
    elif has_a or has_b:
        qx, qy = (ax, ay) if has_a else (bx, by)
        q = np.int32(sg.penalty2(p1, p2, gamma, adapt, img[y, x], img[qy, qx]))
        mins[y, x] = sg.path_step(cost, L[qy, qx], mins[qy, qx], out, acc, p1, q, D, first)
    else:
        mins[y, x] = sg.path_start(cost, out, acc, D, first)


@numba.njit(cache=True, nogil=True)
def _path(C, img, L, S, dx, dy, row_major, so, si, p1, p2, gamma, adapt):  # pragma: no cover - compiled
    """One direction, pixel after pixel in the :func:`scan` order (the sequential kernel)."""
    H, W, D = C.shape
    n_out, n_in = (H, W) if row_major else (W, H)
    mins = np.empty((H, W), np.int32)
    for a in range(n_out):
        o = a if so > 0 else n_out - 1 - a
        for b in range(n_in):
            i = b if si > 0 else n_in - 1 - b
            y, x = (o, i) if row_major else (i, o)
            _pixel(C, img, L, S, mins, x, y, dx, dy, p1, p2, gamma, adapt)


#: Rows of the tiles of :func:`_path_tiles` (the result does not depend on the tiles' shape).
TILE_ROWS = 8


def _tile_shape(width: int) -> tuple[int, int]:
    """(rows, columns) of :func:`_path_tiles`'s tiles for rows of ``width`` pixels: short and
    wide, four per thread across a row, so that a tile's pixels stream through memory a long run
    of each row at a time (32 x 32 squares, 32 runs of 4.5 kB each, measured 2-3x slower on
    Motorcycle: 30-43 ms a direction against 11-16) while the tile anti-diagonals keep every
    thread busy."""
    return TILE_ROWS, max(16, -(-width // (4 * numba.get_num_threads())))


#: Lines per block of :func:`_path_diamonds` (the result does not depend on it).
DEPTH = 32

#: Pixels ahead that :func:`_path_diamonds` asks for a column line's vectors (4, 8 and 16
#: measured alike on Motorcycle; 2 a little slower).
AHEAD = 8


def _diamond_shape(n: int) -> tuple[int, int]:
    """(pieces, lines per block) of :func:`_path_diamonds` for lines of ``n`` pixels: a few pieces
    per thread, each at least twice as wide as a block is deep (so that the narrowing trapezoids
    and the widening triangles between them tile each line), the last one included."""
    pieces = max(1, min(2 * numba.get_num_threads(), n // (2 * DEPTH)))
    width = -(-n // pieces)
    last = n - (pieces - 1) * width
    return pieces, max(1, min(DEPTH, width // 2, last if pieces > 1 else DEPTH))


def wavefront(dx: int, dy: int) -> tuple[int, int]:
    """(a, b) with a, b in {-1, 0, 1} such that both predecessors of p have a smaller
    ``t = a x + b y`` than p: the pixels of one value of t depend only on earlier values, so they
    can be computed at the same time. A whole row or column per t where one exists (the diagonal
    directions), else an anti-diagonal (the axis directions, whose two predecessors are a row
    neighbour and a column neighbour)."""
    px, py = perpendicular(dx, dy)
    preds = ((-dx, -dy), (-px, -py))
    for a, b in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)):
        if all(a * ox + b * oy < 0 for ox, oy in preds):
            return a, b
    raise ValueError(f"no wavefront for direction {(dx, dy)}")  # pragma: no cover - every r has one


@numba.njit(cache=True, parallel=True, nogil=True)
def _path_tiles(
    C, img, L, S, dx, dy, a, b, row_major, so, si, th, tw, p1, p2, gamma, adapt, first
):  # pragma: no cover - compiled
    """One axis direction, tile after tile: the image cut into ``th`` x ``tw`` (rows x columns)
    tiles taken a tile anti-diagonal ``a tx + b ty = t`` at a time, its tiles in parallel, each
    tile's pixels in the :func:`scan` order. An axis direction's two predecessors are a row and a
    column neighbour, so each lies in the same tile (earlier in the scan) or in a tile of a
    smaller t: the same L bit for bit as :func:`_path`, with one barrier per tile anti-diagonal
    instead of one per pixel anti-diagonal (what stalls beside another process). ``first``: ``()``,
    or ``(True,)`` on the first direction, which writes S instead of adding to it (no zeroed S
    to read): a tuple's length is known when the kernel is compiled, so each case has its own
    branch-free pixel loop (a run-time flag cost this loop its vectorisation: 2.2x slower). Always
    passed: left to a default, numba compiled the loop with less of it vectorised."""
    H, W, D = C.shape
    write = len(first) > 0
    mins = np.empty((H, W), np.int32)
    TX, TY = -(-W // tw), -(-H // th)
    t0 = min(0, a * (TX - 1)) + min(0, b * (TY - 1))
    t1 = max(0, a * (TX - 1)) + max(0, b * (TY - 1))
    for t in range(t0, t1 + 1):
        for k in numba.prange(TX):
            tx = np.int64(k)  # prange's index is unsigned: mixed with signed ints it would turn float
            ty = (t - a * tx) * b  # b = ±1
            if ty < 0 or ty >= TY:
                continue
            y0, y1 = ty * th, min(H, (ty + 1) * th)
            x0, x1 = tx * tw, min(W, (tx + 1) * tw)
            n_out, n_in = (y1 - y0, x1 - x0) if row_major else (x1 - x0, y1 - y0)
            for o in range(n_out):
                for i in range(n_in):
                    if row_major:
                        y = y0 + o if so > 0 else y1 - 1 - o
                        x = x0 + i if si > 0 else x1 - 1 - i
                    else:
                        x = x0 + o if so > 0 else x1 - 1 - o
                        y = y0 + i if si > 0 else y1 - 1 - i
                    _pixel(C, img, L, S, mins, x, y, dx, dy, p1, p2, gamma, adapt, write)


@numba.njit(cache=True, inline="always")
def _line_index(line, ln, lstep):  # pragma: no cover - compiled
    """The row or column of the ``line``-th of ``ln`` lines in processing order (``lstep`` ±1)."""
    return line if lstep > 0 else ln - 1 - line


@numba.njit(cache=True, inline="always")
def _line_pixel(C, img, L, S, mins, line, i, along_x, ln, lstep, dx, dy, p1, p2, gamma, adapt):  # pragma: no cover
    """Pixel ``i`` of the ``line``-th line in processing order (a row when ``along_x``)."""
    k = _line_index(line, ln, lstep)
    if along_x:
        _pixel(C, img, L, S, mins, i, k, dx, dy, p1, p2, gamma, adapt)
    else:
        _pixel(C, img, L, S, mins, k, i, dx, dy, p1, p2, gamma, adapt)


@numba.njit(cache=True, parallel=True, nogil=True)
def _path_diamonds(C, img, L, S, dx, dy, a, b, chunks, depth, p1, p2, gamma, adapt):  # pragma: no cover - compiled
    """One diagonal direction, ``depth`` lines at a time in two parallel phases instead of a
    barrier per line. A diagonal direction's two predecessors lie on the previous line (row or
    column, :func:`wavefront`), one position to either side, so a pixel's dependence spreads one
    position per line: phase A takes each of ``chunks`` pieces of the lines as a trapezoid that
    narrows by one position per line at the inner edges (everything it reads is its own or from
    before the block), phase B the triangles left between the pieces, which widen by one per line
    and read only phase A's pixels and their own. The same recursion on the same values as
    :func:`_path`: the same L bit for bit. Down a column the pixels lie a row apart, which no
    hardware prefetcher follows: phase A asks for the C, S and L vectors :data:`AHEAD` pixels
    ahead (:func:`~stereomatch.prefetch.prefetch_cells`; 42.6 -> 26.5 and 32.8 -> 18.9 ms for
    the two column-line directions on a Motorcycle-sized volume)."""
    H, W, D = C.shape
    mins = np.empty((H, W), np.int32)
    along_x = b != 0  # the lines are rows (a whole row a wavefront), else columns
    ln, n = (H, W) if along_x else (W, H)
    lstep = b if along_x else a
    width = -(-n // chunks)
    for l0 in range(0, ln, depth):
        rows = min(depth, ln - l0)
        for c in numba.prange(chunks):  # phase A: the trapezoids
            c0, c1 = c * width, min(n, (c + 1) * width)
            for r in range(rows):
                lo = c0 + r if c > 0 else 0
                hi = c1 - r if c1 < n else n
                if along_x:
                    for i in range(lo, hi):
                        _line_pixel(C, img, L, S, mins, l0 + r, i, True, ln, lstep, dx, dy, p1, p2, gamma, adapt)
                    continue
                k = _line_index(l0 + r, ln, lstep)
                for i in range(lo, hi):  # a column: its pixels a row apart
                    if i + AHEAD < hi:
                        prefetch_cells(C, i + AHEAD, k)
                        prefetch_cells(S, i + AHEAD, k)
                        prefetch_cells(L, i + AHEAD, k)
                    _line_pixel(C, img, L, S, mins, l0 + r, i, False, ln, lstep, dx, dy, p1, p2, gamma, adapt)
        for c in numba.prange(chunks - 1):  # phase B: the triangles at the inner edges
            edge = min(n, (c + 1) * width)
            for r in range(1, rows):
                for i in range(max(0, edge - r), min(n, edge + r)):
                    _line_pixel(C, img, L, S, mins, l0 + r, i, along_x, ln, lstep, dx, dy, p1, p2, gamma, adapt)


def _path_parallel(C, img, L, S, dx, dy, p1, p2, gamma, adapt, first=False):
    """One direction's L (added to S; written into it if ``first``, an axis direction's only) in
    parallel: an axis direction tile by tile (:func:`_path_tiles`), a diagonal one whose
    wavefronts are whole rows or columns (:func:`wavefront`) :data:`DEPTH` lines at a time
    (:func:`_path_diamonds`)."""
    a, b = wavefront(dx, dy)
    if dx == 0 or dy == 0:
        _path_tiles(C, img, L, S, dx, dy, a, b, *scan(dx, dy, *C.shape[:2]), *_tile_shape(C.shape[1]), p1, p2, gamma,
                    adapt, (True,) if first else ())  # fmt: skip
    else:
        if first:
            raise ValueError("the first direction of MGM's sums must be an axis direction")
        shape = _diamond_shape(C.shape[1] if b != 0 else C.shape[0])
        _path_diamonds(C, img, L, S, dx, dy, a, b, *shape, p1, p2, gamma, adapt)


def path_reference(C, img, dx, dy, p1, p2, gamma, adapt):
    """L_r of one direction by the recursion above, pixel by pixel in plain numpy (int64)."""
    H, W, D = C.shape
    row_major, so, si = scan(dx, dy, H, W)
    px, py = perpendicular(dx, dy)
    L = np.zeros((H, W, D), np.int64)
    n_out, n_in = (H, W) if row_major else (W, H)
    big = np.iinfo(np.int64).max // 4

    def term(q, qy, qx, y, x):
        prev = L[qy, qx]
        m = prev.min()
        q2 = int(sg.penalty2.py_func(p1, p2, gamma, adapt, float(img[y, x]), float(img[qy, qx])))  # the one rule
        up = np.concatenate([prev[1:], [big]]) + p1
        down = np.concatenate([[big], prev[:-1]]) + p1
        return np.minimum(np.minimum(prev, np.minimum(up, down)), m + q2) - m

    outer = range(n_out) if so > 0 else range(n_out - 1, -1, -1)
    for o in outer:
        inner = range(n_in) if si > 0 else range(n_in - 1, -1, -1)
        for i in inner:
            y, x = (o, i) if row_major else (i, o)
            preds = [(y - dy, x - dx), (y - py, x - px)]
            preds = [(qy, qx) for qy, qx in preds if 0 <= qy < H and 0 <= qx < W]
            c = C[y, x].astype(np.int64)
            if len(preds) == 2:
                L[y, x] = c + (term(0, *preds[0], y, x) + term(1, *preds[1], y, x)) // 2
            elif preds:
                L[y, x] = c + term(0, *preds[0], y, x)
            else:
                L[y, x] = c
    return L


def aggregate(C, img, paths: int, q1: int, q2: int, gamma: float, adapt: bool, narrow: bool,
              scratch=None) -> np.ndarray:  # fmt: skip
    """S = Σ_r L_r over the first ``paths`` directions (:data:`DIRECTIONS`), in parallel: (H, W, D)
    uint16 where ``narrow`` (every sum fits), else uint32; ``C`` (H, W, D) uint16, ``img`` (H, W)
    float32 (the adaptive P2's intensities). S and the path volume L are the arrays "S" and "L"
    of a :class:`~stereomatch.scratch.Scratch` where one is given."""
    s_type, l_type = (np.uint16, np.uint16) if narrow else (np.uint32, np.int32)
    S, L = scratch_empty(scratch, "S", C.shape, s_type), scratch_empty(scratch, "L", C.shape, l_type)
    for i, (dx, dy) in enumerate(DIRECTIONS[:paths]):  # the first (an axis direction) writes S, the others add
        _path_parallel(C, img, L, S, dx, dy, np.int32(q1), np.int32(q2), np.float32(gamma), adapt, i == 0)
    return S
