"""Cross-based cost aggregation (Zhang, Lu & Lu, IEEE TCSVT 2009; CBCA in Pandora and in Mei et
al.'s AD-Census): each pixel's support region is an upright cross of arms that stop at a colour
edge, aggregated in O(1) per pixel with integral images.

Arms follow Zhang et al.'s single-threshold rule, not Mei et al.'s two-threshold rule with its
neighbour test (AD-Census, 2011). From pixel p, the arm towards one of the four neighbours'
directions e is the number of consecutive pixels q = p + i e (i = 1, 2, ...) with
``max_c |I_c(q) - I_c(p)| < cbca.intensity`` (the largest difference over the feature channels;
one channel for gray views), at most ``cbca.arm`` pixels and inside the image. Arms are computed on both views.
With ``cbca.colour`` the channels are the RGB colour views the caller passes (``match(...,
colour=(left_rgb, right_rgb))``), as Zhang et al. and Mei et al. define the arms: an arm then
stops at an isoluminant colour edge that the gray views do not show.

Support region at disparity d (Zhang et al.'s combined region). p = (y, x) in the left view
matches p' = (y, x - d) in the right (column 0 where x - d < 0, as the cost slices do). Each arm
is the smaller of p's and p''s. The region is the union, over the pixels q of p's vertical
segment, of q's horizontal segments; its aggregated cost is the mean of the slice over the
region (so the cost keeps its declared range). Two passes of running sums: along the rows
(horizontal segments), then along the columns (p's vertical segment). ``cbca.iterations``
repeats the aggregation on its own output, alternating the order (vertical segments first on
odd passes), as Mei et al. do (they use 4 passes).

Kernels: numba (rows in parallel) with a plain-numpy reference of the same definitions
(:func:`arms_reference`, :func:`aggregate_reference`) that the tests compare against a
brute-force flood.
"""

from __future__ import annotations

import numba
import numpy as np

from ..spec import AggregationSpec, Option
from ..support import MAX_ARM, arm_check, arms, arms_reference, colour_planes  # noqa: F401 - arms_reference re-exported

__all__ = ["arms", "arms_reference", "aggregate_slice", "aggregate_reference", "prepare", "arm_check", "SPEC"]


#: Columns of a band of :func:`_column_stages` (a band's ring of running sums stays in L1).
BAND = 64


@numba.njit(cache=True, inline="always")
def _along(run, x, left, right):  # pragma: no cover - compiled
    """The sum over x - left[x] .. x + right[x] from the running sums ``run`` of one row (run[x]:
    the sum of the first x values). Unsigned indices: numba then adds no test for a negative
    one, and the loops around run 1.5-2x faster."""
    return run[np.uint64(x + right[x] + 1)] - run[np.uint64(x - left[x])]


@numba.njit(cache=True, inline="always")
def _down(ring, t, vals, m):  # pragma: no cover - compiled
    """Row t + 1 of a band's running sums down the columns: row t's plus ``vals`` (the band's
    values in row t); rows live at ``t & m`` of ``ring``."""
    r0, r1 = np.uint64(t) & m, np.uint64(t + 1) & m
    for j in range(vals.size):
        ring[r1, j] = ring[r0, j] + vals[j]


@numba.njit(cache=True, inline="always")
def _segment(ring, y, up, down, j, m):  # pragma: no cover - compiled
    """The sum over rows y - up[j] .. y + down[j] of the band's column j (:func:`_down`)."""
    return ring[np.uint64(y + down[j] + 1) & m, j] - ring[np.uint64(y - up[j]) & m, j]


@numba.njit(cache=True, parallel=True, nogil=True)
def _combined(al, ar, d, comb, area_h, area_v, lag, ring):  # pragma: no cover - compiled
    """The combined arms of slice d, comb[k, y, x] = min(al[k, y, x], ar[k, y, max(x - d, 0)]),
    and the regions' sizes: ``area_h`` horizontal segments first (summed over the vertical
    segment), ``area_v`` vertical first. They depend on d alone, so every pass of the slice
    reads them instead of both views' arms. Rows in parallel, then bands of :data:`BAND`
    columns whose running sums live in a ring of ``ring`` rows (``lag``: the longest vertical
    arm; see :func:`_column_stages`); integer sums, so the order does not matter."""
    _, h, w = al.shape
    e = min(d, w)
    for y in numba.prange(h):
        for k in range(4):  # loops over row views (they vectorise; np.minimum here ran 5x slower)
            a, r, out = al[k, y], ar[k, y], comb[k, y]
            for x in range(e):  # the right view's column 0 where x < d, as the cost slices
                out[x] = min(a[x], r[0])
            a, out = a[e:], out[e:]
            for x in range(w - e):
                out[x] = min(a[x], r[x])
        # area_v: the vertical lengths summed over the horizontal segment; the horizontal lengths
        # wait in area_h for the column sums below
        run = np.zeros(w + 1, np.int32)
        for x in range(w):
            run[x + 1] = run[x] + comb[2, y, x] + comb[3, y, x] + 1
        for x in range(w):
            area_v[y, x] = _along(run, x, comb[0, y], comb[1, y])
            area_h[y, x] = comb[0, y, x] + comb[1, y, x] + 1
    m = np.uint64(ring - 1)
    for b in numba.prange((w + BAND - 1) // BAND):  # area_h: the lengths summed over the vertical segment
        x0, x1 = b * BAND, min(w, b * BAND + BAND)
        sums = np.zeros((ring, BAND), np.int32)
        for t in range(h + lag):
            if t < h:
                _down(sums, t, area_h[t, x0:x1], m)
            yo = t - lag  # in place: row yo's own lengths were summed lag rows ago
            if 0 <= yo < h:
                up, down, out = comb[2, yo, x0:x1], comb[3, yo, x0:x1], area_h[yo, x0:x1]
                for j in range(x1 - x0):
                    out[j] = _segment(sums, yo, up, down, j, m)


@numba.njit(cache=True, inline="always")
def _runs(run_a, run_b, a, b):  # pragma: no cover - compiled
    """The running sums of two rows at once (run[x]: the sum of the first x values): two
    independent chains of additions, so each waits half as long on the one before (1.7x)."""
    for x in range(a.size):
        run_a[x + 1] = run_a[x] + a[x]
        run_b[x + 1] = run_b[x] + b[x]


@numba.njit(cache=True, inline="always")
def _row_segments(run, left, right, res):  # pragma: no cover - compiled
    """res[x]: the sum over x's horizontal segment, from the row's running sums ``run``."""
    for x in range(res.size):
        res[x] = _along(run, x, left, right)


@numba.njit(cache=True, inline="always")
def _row_means(run, left, right, size, res):  # pragma: no cover - compiled
    """res[x]: the mean over x's region, its segment's sum of segment sums over its size."""
    for x in range(res.size):
        res[x] = _along(run, x, left, right) / np.float64(size[x])


@numba.njit(cache=True, parallel=True, nogil=True)
def _row_stages(src, seg, comb, area_v, finish, start, out, chunks):  # pragma: no cover - compiled
    """The horizontal stages between two vertical ones, two rows at a time (pairs of rows in
    parallel, ``chunks`` blocks of them): with ``finish``, the horizontal sums of ``seg`` (a
    vertical-first pass's vertical segment sums) over p's horizontal segment, divided by the
    region's size ``area_v``, into ``out`` (float32: the pass's result); then with ``start``, the
    next pass's horizontal segment sums of those rows of ``out`` (of ``src`` without ``finish``)
    into ``seg``, in place: a row is read whole into its running sums before it is written. Each
    sum is the difference of float64 running sums from column 0, as
    :func:`aggregate_reference`'s definition reads."""
    h, w = out.shape
    pairs = (h + 1) // 2
    per = -(-pairs // chunks)
    for k in numba.prange(chunks):
        run_a, run_b = np.zeros(w + 1, np.float64), np.zeros(w + 1, np.float64)
        for p in range(k * per, min(pairs, (k + 1) * per)):
            ya = 2 * p
            yb = min(h - 1, ya + 1)  # the last row of an odd height twice (the same values)
            if finish:
                _runs(run_a, run_b, seg[ya], seg[yb])
                _row_means(run_a, comb[0, ya], comb[1, ya], area_v[ya], out[ya])
                _row_means(run_b, comb[0, yb], comb[1, yb], area_v[yb], out[yb])
            if start:
                first = out if finish else src
                _runs(run_a, run_b, first[ya], first[yb])
                _row_segments(run_a, comb[0, ya], comb[1, ya], seg[ya])
                _row_segments(run_b, comb[0, yb], comb[1, yb], seg[yb])


@numba.njit(cache=True, parallel=True, nogil=True)
def _column_stages(src, seg, comb, area_h, finish, start, out, lag, ring):  # pragma: no cover - compiled
    """The vertical stages between two horizontal ones, in bands of :data:`BAND` columns (bands in
    parallel, each band's rows in order): with ``finish``, the vertical sums of ``seg`` (a
    horizontal-first pass's horizontal segment sums) over p's vertical segment, divided by
    ``area_h``, into ``out`` (float32); then with ``start``, the next pass's vertical segment
    sums of ``out`` (of ``src`` without ``finish``) into ``seg``, in place. The running sums down
    each column live in a ring of ``ring`` rows (a power of two, at least 2 ``lag`` + 2): a row's
    sum over its segment is taken ``lag`` rows (the longest vertical arm) after its own running
    sum, once every row it reads is summed, so a band's sums stay in cache instead of an (H + 1,
    W) array going through memory. The same float64 running sums from row 0 as
    :func:`aggregate_reference`'s definition reads: bit for bit what whole columns give."""
    h, w = out.shape
    m = np.uint64(ring - 1)
    for b in numba.prange((w + BAND - 1) // BAND):
        x0, x1 = b * BAND, min(w, b * BAND + BAND)
        p1 = np.zeros((ring, BAND), np.float64)  # the finishing pass's running sums
        p2 = np.zeros((ring, BAND), np.float64)  # the starting pass's
        for t in range(h + 2 * lag):
            ys = t  # the row the starting stage adds now: one just finished, or src's row t
            if finish:
                if t < h:
                    _down(p1, t, seg[t, x0:x1], m)
                ys = t - lag  # every row this row's segment reads is summed
                if 0 <= ys < h:
                    up, down, area, res = comb[2, ys, x0:x1], comb[3, ys, x0:x1], area_h[ys, x0:x1], out[ys, x0:x1]
                    for j in range(x1 - x0):
                        res[j] = _segment(p1, ys, up, down, j, m) / np.float64(area[j])
            if start:
                if 0 <= ys < h:
                    _down(p2, ys, (out if finish else src)[ys, x0:x1], m)
                yz = ys - lag
                if 0 <= yz < h:
                    up, down, res = comb[2, yz, x0:x1], comb[3, yz, x0:x1], seg[yz, x0:x1]
                    for j in range(x1 - x0):
                        res[j] = _segment(p2, yz, up, down, j, m)


class _Workspace:
    """The buffers of one image size and arm type, allocated once and reused for every slice
    (fresh ones per slice cost more in page faults than the sums themselves). The combined arms
    keep the views' arm type (uint8 where every arm fits, :func:`_narrow`) and the region sizes
    uint16 where the largest, (2 a + 1)^2 for the longest arm a, fits: fewer bytes through the
    cache for every stage that reads them."""

    def __init__(self, arms_left: np.ndarray):
        _, h, w = arms_left.shape
        longest = int(arms_left.max(initial=0))
        # the longest vertical arm of the combined crosses (each at most the left view's): the
        # column stages' lag, and their rings' rows (a power of two above 2 lag + 1)
        self.lag = min(h, int(arms_left[2:].max(initial=0)))
        self.ring = 1 << max(1, (2 * self.lag + 1).bit_length())
        self.segment_sums = np.empty((h, w), np.float64)
        self.comb = np.empty((4, h, w), arms_left.dtype)
        sizes = np.uint16 if (2 * longest + 1) ** 2 <= np.iinfo(np.uint16).max else np.int32
        self.area_h = np.empty((h, w), sizes)
        self.area_v = np.empty((h, w), sizes)
        self.out = np.empty((h, w), np.float32)


def _narrow(arms_left: np.ndarray, arms_right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both views' arms as uint8 where every one is at most 255 px (the same lengths), else as
    they are."""
    if max(int(arms_left.max(initial=0)), int(arms_right.max(initial=0))) <= np.iinfo(np.uint8).max:
        return arms_left.astype(np.uint8), arms_right.astype(np.uint8)
    return arms_left, arms_right


def aggregate_slice(c, arms_left, arms_right, d: int, iterations: int = 1, work: _Workspace | None = None):
    """One slice C_d (H, W) aggregated over the combined crosses: (H, W) float32, the cost's
    units. ``arms_left``/``arms_right``: :func:`arms` of the two views. With ``work`` (the
    workspace of these arms) the result lives in its buffers (overwritten by the next call).

    A pass is two stages, its own segments' sums then the sums of those over p's other segment;
    pass i + 1 starts in the orientation pass i finishes in, so each finishing stage and the
    next pass's first one run as one kernel (:func:`_row_stages`, :func:`_column_stages`) on
    the rows or bands while they are in cache."""
    if work is None:
        arms_left, arms_right = _narrow(arms_left, arms_right)
        work = _Workspace(arms_left)
    src = np.ascontiguousarray(c, np.float32)
    lag, ring = work.lag, work.ring
    _combined(arms_left, arms_right, int(d), work.comb, work.area_h, work.area_v, lag, ring)
    chunks = 4 * numba.get_num_threads()
    seg, out = work.segment_sums, work.out
    _row_stages(src, seg, work.comb, work.area_v, False, True, out, chunks)  # pass 0 starts along the rows
    for i in range(iterations):
        more = i + 1 < iterations
        if i % 2 == 0:  # pass i finishes down the columns, where pass i + 1 starts
            _column_stages(src, seg, work.comb, work.area_h, True, more, out, lag, ring)
        else:
            _row_stages(src, seg, work.comb, work.area_v, True, more, out, chunks)
    return out


def aggregate_reference(c, arms_left, arms_right, d: int, iterations: int = 1) -> np.ndarray:
    """:func:`aggregate_slice` by the definition: for every pixel, the region listed pixel by
    pixel and its mean (plain numpy, small inputs)."""
    h, w = c.shape
    cur = np.asarray(c, np.float64)
    for i in range(iterations):
        nxt = np.empty((h, w))
        outer, inner = ((0, 1), (2, 3)) if i % 2 == 1 else ((2, 3), (0, 1))
        for y in range(h):
            for x in range(w):

                def arm(a, yy, xx):
                    return min(int(arms_left[a, yy, xx]), int(arms_right[a, yy, max(xx - d, 0)]))

                total, n = 0.0, 0
                for k in range(-arm(outer[0], y, x), arm(outer[1], y, x) + 1):
                    qy, qx = (y, x + k) if outer == (0, 1) else (y + k, x)
                    for m in range(-arm(inner[0], qy, qx), arm(inner[1], qy, qx) + 1):
                        ry, rx = (qy + m, qx) if inner == (2, 3) else (qy, qx + m)
                        total += cur[ry, rx]
                        n += 1
                nxt[y, x] = total / n
        cur = nxt
    return cur.astype(np.float32)


def prepare(left, right, intensity=20.0, arm=17, iterations=2, colour=False, views=None):
    """The aggregation of :class:`~stereomatch.spec.AggregationSpec`: arms of both views (of
    their colour ``views`` with ``colour``) once, then ``aggregate(d, C_d)`` per slice."""
    if colour:
        left, right = colour_planes(views, np.shape(left)[-2:], "cbca.colour")
    al, ar = _narrow(arms(left, intensity, arm), arms(right, intensity, arm))
    work = _Workspace(al)

    def aggregate(d, c):
        return aggregate_slice(c, al, ar, d, iterations, work)

    return aggregate


SPEC = AggregationSpec(
    name="cbca",
    summary="cross-based aggregation (Zhang et al. 2009): mean over colour-bounded upright crosses",
    prepare=prepare,
    options={
        "intensity": Option(
            20.0,
            "cbca only: largest intensity difference inside an arm (exclusive)",
            kind="float",
            lo=0,
            lo_open=True,
            unit="grey levels",
        ),
        "arm": Option(17, "cbca only: longest arm", kind="int", lo=1, hi=MAX_ARM, unit="px"),
        "iterations": Option(
            2, "cbca only: passes, alternating horizontal-first and vertical-first", kind="int", lo=1, hi=8
        ),
        "colour": Option(False, "cbca only: arms bounded on the RGB channels (needs the colour views)", kind="bool"),
    },  # fmt: skip
    colour=True,
    symmetric=True,  # the combined cross of (x, d) is min(arms of left x, arms of right x - d)
    # both views' (4, H, W) arms (int16; uint8 copies where they fit); a slice's combined arms,
    # region sizes (int16 arms: 8 + 8 B/px), its float64 sums and float32 result
    memory=lambda h, w: 16 * h * w + 28 * h * w,
    check=arm_check("arm"),
    seconds_per_gd=250.0,  # measured ~300 s/GD on a loaded 2-core machine (400 x 300 x 64)
    # the 0.3 spellings, deprecated
    legacy={"cbca_intensity": "intensity", "cbca_arm": "arm", "cbca_iterations": "iterations"},
    order=1,
)
