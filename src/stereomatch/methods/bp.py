"""Belief propagation: min-sum loopy BP on the 4-connected grid (Felzenszwalb & Huttenlocher).

After P. F. Felzenszwalb and D. P. Huttenlocher, "Efficient Belief Propagation for Early
Vision", IJCV 70(1), 2006, with its three speed-ups:

1. **O(L) messages.** The smoothness cost is the truncated linear ``min(s |d_p - d_q|, disc)``
   (or, with ``smoothness='quadratic'``, the truncated quadratic ``min(s (d_p - d_q)^2,
   disc)``); a message ``m(d) = min_d' h(d') + V(d, d')`` is a distance transform — two passes
   for the linear cost, the lower envelope of parabolas for the quadratic — capped by
   ``min h + disc``, so it costs O(L) per pixel, not O(L^2).
2. **Checkerboard updates.** Pixels of one colour of the checkerboard send their messages
   from the messages the other colour sent, so one *iteration* here is two half-sweeps (one
   per colour; the reference code counts each half-sweep as an iteration). Messages are
   updated in place and normalised by subtracting their minimum.
3. **Multigrid.** Level k + 1's data cost is the sum of level k's over 2 × 2 blocks; BP runs
   ``iterations`` times at the coarsest level first, and each finer level's messages start
   from its parent's.

Data term: ``lam * min(C / κ, tau)`` with C the chosen cost from :mod:`stereomatch.costs` and
κ the pair's cost contrast, the mean over pixels of (mean_d C - min_d C) (computed in a first
streaming pass over the slices; :func:`stereomatch.disparity.slice_contrast`). So ``tau`` and
``lam`` are unitless, the same kind of number for every cost, and a dark or low-contrast pair
(whose SAD or NCC differences are all small) gets the same balance between data and smoothness
as a well-exposed one instead of silently over-smoothing (``adaptive=False``: κ = 1, tau and
lam in the cost's own units, as before the tuning). SAD
``|I1 - I2|`` and MSE ``(I1 - I2)^2`` per pixel (``window`` > 1 aggregates them over a small
window), NCC ``1 - NCC`` over a window of at least 5 × 5 (pixelwise NCC is undefined). Images
are smoothed by a Gaussian of ``sigma`` first, as in the reference code (off by default).

Defaults. The reference code's (iterations 5, levels 5, disc_k 1.7, data_k 15, lambda 0.07,
sigma 0.7, for 0–255 images and 16 labels) are all options (``iterations``, ``levels``,
``disc``, ``tau``, ``lam``, ``sigma``; its 5 iterations are one-colour half-sweeps, our 2
two-colour iterations per level about the same work). ``lam``, ``tau`` and ``disc`` were chosen
per cost by the leave-one-scene-out procedure of :mod:`stereomatch.tuning` on the five visible
MiddEval3 Q scenes (README, "How the defaults were chosen"): held-out mean bad-2 nonocc SAD
20.5 %, MSE 19.2 %, NCC 10.9 %, census 6.5 %.

Memory. Storage is float32: the data term in an (H, W, L) layout, a pixel's L costs side by
side like its messages (the cost slices arrive one disparity at a time: they are written in
blocks of :data:`_SLICE_BLOCK` slices, a cache line per pixel at a time; in the (L, H, W) layout
of the slices a half-sweep read each pixel's costs from L planes a few MB apart: 64 ms against
51 for a 741 x 500 x 70 half-sweep on 2 threads), and the messages in an *edge* layout: one (H, W, L) volume
for the vertical edges and one for the horizontal ones, a single slot per edge. Each edge joins
a pixel of each colour, and of its two messages only the one sent last is ever read again (the
receiver reads it in the next half-sweep, then overwrites it with its answer), so a pixel's new
message replaces, in place, the one it has just read from that neighbour. What the usual four
incoming-message volumes per pixel would still hold is kept only where it is needed: in the
last half-sweep of a coarse level the senders' incoming messages (``kept``, half the pixels, a
quarter of the fine size) for the next level's start, and at the finest level the senders'
beliefs. Peak: 3 × H W L × 4 bytes (was 5 with four message volumes), reached when the finest
level starts; the labels are the same as with four volumes (the numpy reference keeps four and
the tests compare). The coarse data terms are summed from the cost slices as they stream (the
full-size data term is computed only after the coarse levels are done and their data freed), so
nothing grows with the number of iterations or levels. A request that would exceed
``memory_budget`` (bytes; default: the machine's available memory) stops before any work with
an error naming both.

Implementations: compiled numba kernels (``cache=True``, rows in parallel) and a plain-numpy
reference (``reference=True``) that gives the same labels (the same arithmetic per
message in float32, minimum normalisation, first-index ties), for tests on small inputs.
"""

from __future__ import annotations

import cv2
import numba
import numpy as np

from ..costs import cost_slices
from ..disparity import slice_contrast
from ..memory import check_budget
from ..spec import MethodSpec, Option

OPTIONS = {
    "iterations": Option(
        2, "BP iterations per level (each sweeps both checkerboard colours)", kind="int", lo=0, hi=1000
    ),
    "levels": Option(5, "multigrid levels (1: single scale)", kind="int", lo=1, hi=16),
    "disc": Option(15.0, "truncation of the smoothness cost (FH disc_k)", kind="float", lo=0, lo_open=True),
    "s": Option(
        1.0,
        "slope of the smoothness cost per disparity (per squared disparity if quadratic)",
        kind="float",
        lo=0,
        lo_open=True,
    ),
    "smoothness": Option(
        "linear",
        "'linear' (truncated linear) or 'quadratic' (truncated quadratic)",
        kind="str",
        choices=("linear", "quadratic"),
    ),
    "tau": Option(
        None,
        "data truncation (FH data_k) in units of the pair's cost contrast (None: the value for the cost)",
        kind="float",
        lo=0,
        lo_open=True,
    ),
    "lam": Option(
        None,
        "data weight (FH lambda) per unit of cost contrast (None: the value for the cost)",
        kind="float",
        lo=0,
        lo_open=True,
    ),  # fmt: skip
    "adaptive": Option(
        True, "tau and lam in units of the pair's cost contrast (false: in the cost's own units)", kind="bool"
    ),
    "sigma": Option(
        0.0, "Gaussian smoothing of the images before matching (0: none)", kind="float", lo=0, hi=50, unit="px"
    ),
    "window": Option(
        None, "window of the data cost (odd; None: the cost's pixel window, sad/mse 1, ncc 5)", kind="window", unit="px"
    ),
    "subpixel": Option(False, "parabola refinement on the final beliefs", kind="bool"),
    "memory_budget": Option(
        None, "memory BP may use (None: the machine's available memory)", kind="float", lo=0, lo_open=True, unit="bytes"
    ),
    "reference": Option(False, "use the plain-numpy reference instead of the compiled kernels", kind="bool", hook=True),
}


# ----------------------------------------------------------------------------------------------
# compiled kernels
# ----------------------------------------------------------------------------------------------
#: What the last half-sweep of a level keeps besides the edges (``_sweep``'s ``keep``).
KEEP_NOTHING, KEEP_MESSAGES, KEEP_BELIEFS = 0, 1, 2


@numba.njit(cache=True, nogil=True)
def _send(tot, m_in, out, f, h, s, disc, quadratic, v, z):  # pragma: no cover - compiled
    """out = DT(tot - m_in) capped at min + disc, minus its minimum (float32 arithmetic).

    The distance transform never goes below min h and equals it at the argmin, so the
    normalising minimum is min h itself.
    """
    n = tot.shape[0]
    hmin = np.float32(np.inf)
    for d in range(n):
        hd = tot[d] - m_in[d]
        f[d] = hd
        if hd < hmin:
            hmin = hd
    if not quadratic:
        for d in range(1, n):
            if f[d - 1] + s < f[d]:
                f[d] = f[d - 1] + s
        for d in range(n - 2, -1, -1):
            if f[d + 1] + s < f[d]:
                f[d] = f[d + 1] + s
    else:
        # lower envelope of the parabolas s (d - q)^2 + h(q), in float64 (Felzenszwalb & Huttenlocher)
        for d in range(n):
            h[d] = f[d]
        s64 = np.float64(s)
        k = 0
        v[0] = 0
        z[0] = -np.inf
        z[1] = np.inf
        for q in range(1, n):
            while True:
                p = v[k]
                sq = ((h[q] + s64 * q * q) - (h[p] + s64 * p * p)) / (2.0 * s64 * (q - p))
                if sq <= z[k]:
                    k -= 1
                else:
                    break
            k += 1
            v[k] = q
            z[k] = sq
            z[k + 1] = np.inf
        k = 0
        for d in range(n):
            while z[k + 1] < d:
                k += 1
            p = v[k]
            f[d] = np.float32(s64 * (d - p) * (d - p) + h[p])
    ceiling = hmin + disc
    for d in range(n):
        out[d] = (f[d] if f[d] < ceiling else ceiling) - hmin


#: Pixels whose linear distance transforms run side by side (the DT is a serial chain over the
#: labels): 64 float32 lanes are four AVX-512 vectors in flight. Measured on a 741 x 500 x 70
#: half-sweep, 2 threads: 16 lanes 72 ms, 32 62, 48 55, 64 51, 96 50 (with the (H, W, D) data).
_LANES = 64


@numba.njit(cache=True, inline="always")
def _slot(H, W, y, x, direction):  # pragma: no cover - compiled
    """(volume, row, column) in ``E`` of the edge from (y, x) towards ``direction`` (0 up,
    1 down, 2 left, 3 right); volume -1 past the border (nothing is sent from outside). Scalar
    indices for the hot loops: a view per pixel would update the array's reference count, an
    atomic that the threads contend for."""
    y, x = np.int64(y), np.int64(x)
    if direction == 0:
        return (np.int64(0), y - 1, x) if y > 0 else (np.int64(-1), y, x)
    if direction == 1:
        return (np.int64(0), y, x) if y < H - 1 else (np.int64(-1), y, x)
    if direction == 2:
        return (np.int64(1), y, x - 1) if x > 0 else (np.int64(-1), y, x)
    return (np.int64(1), y, x) if x < W - 1 else (np.int64(-1), y, x)


@numba.njit(cache=True, inline="always")
def _edge(E, zero, y, x, direction):  # pragma: no cover - compiled
    """The message on that edge as an (L,) view (``zero`` past the border), off the hot loops."""
    a, yy, xx = _slot(E.shape[1], E.shape[2], y, x, direction)
    return E[a, yy, xx] if a >= 0 else zero


@numba.njit(cache=True, inline="always")
def _belief(tot, best, cb, y, x):  # pragma: no cover - compiled
    """Label (first minimum) and its cost with its two neighbours' (inf past the ends)."""
    D = tot.shape[0]
    b = 0
    for d in range(1, D):
        if tot[d] < tot[b]:
            b = d
    best[y, x] = b
    cb[1, y, x] = tot[b]
    cb[0, y, x] = tot[b - 1] if b > 0 else np.inf
    cb[2, y, x] = tot[b + 1] if b < D - 1 else np.inf


@numba.njit(cache=True, parallel=True, nogil=True)
def _sweep(data, E, parity, s, disc, quadratic, keep, kept, best, cb):  # pragma: no cover - compiled
    """Pixels of one checkerboard colour send their four messages, in the edge layout.

    ``E[0, y, x]`` (``V``) holds the message on the edge (y, x)-(y + 1, x), ``E[1, y, x]``
    (``Hz``) the one on (y, x)-(y, x + 1): each edge joins one pixel of each colour, and of its two messages only
    the one the last half-sweep sent is ever read again, so one slot per edge suffices and a
    pixel's new message to a neighbour overwrites, in place, the one it just read from it.
    ``keep`` :data:`KEEP_MESSAGES` also copies each sender's four incoming messages into
    ``kept[direction, y, x // 2]`` (for the next finer level), :data:`KEEP_BELIEFS` its beliefs into
    ``best`` and ``cb``; :data:`KEEP_NOTHING` neither.
    """
    H, W, D = E.shape[1:]
    s32, disc32 = np.float32(s), np.float32(disc)
    zero = np.zeros(D, np.float32)
    K = _LANES
    for y in numba.prange(H):
        x0 = (y + parity) % 2
        npix = (W - x0 + 1) // 2
        if quadratic:
            tot1 = np.empty(D, np.float32)
            f1 = np.empty(D, np.float32)
            h = np.empty(D, np.float64)
            v = np.empty(D, np.int64)
            z = np.empty(D + 1, np.float64)
            for x in range(x0, W, 2):
                b, c = _edge(E, zero, y, x, 0), _edge(E, zero, y, x, 1)
                e, g = _edge(E, zero, y, x, 2), _edge(E, zero, y, x, 3)
                for d in range(D):
                    tot1[d] = data[y, x, d] + b[d] + c[d] + e[d] + g[d]
                if keep == KEEP_MESSAGES:
                    kept[0, y, x // 2], kept[1, y, x // 2], kept[2, y, x // 2], kept[3, y, x // 2] = b, c, e, g
                elif keep == KEEP_BELIEFS:
                    _belief(tot1, best, cb, y, x)
                if y > 0:
                    _send(tot1, b, b, f1, h, s32, disc32, True, v, z)
                if y < H - 1:
                    _send(tot1, c, c, f1, h, s32, disc32, True, v, z)
                if x > 0:
                    _send(tot1, e, e, f1, h, s32, disc32, True, v, z)
                if x < W - 1:
                    _send(tot1, g, g, f1, h, s32, disc32, True, v, z)
            continue
        # Linear smoothness: K pixels at a time. Each pixel's total (data + 4 messages) is built
        # in a (K, D) row, contiguous like the data and the messages (vectorised); the distance
        # transforms run in a (D, K) layout, K independent chains side by side, each with the
        # exact per-pixel arithmetic.
        tot = np.zeros((K, D), np.float32)
        f = np.zeros((D, K), np.float32)
        hmin = np.zeros(K, np.float32)
        col = np.empty(D, np.float32)
        for c0 in range(0, npix, K):
            kk = min(K, npix - c0)
            for k in range(kk):
                x = x0 + 2 * (c0 + k)
                for d in range(D):
                    tot[k, d] = data[y, x, d]
                for direction in range(4):  # tot = (((data + up) + down) + left) + right
                    a, yy, xx = _slot(H, W, y, x, direction)
                    if a >= 0:
                        for d in range(D):
                            tot[k, d] += E[a, yy, xx, d]
                    else:
                        for d in range(D):
                            tot[k, d] += np.float32(0.0)
                    if keep == KEEP_MESSAGES:
                        for d in range(D):
                            kept[direction, y, x // 2, d] = E[a, yy, xx, d] if a >= 0 else np.float32(0.0)
                if keep == KEEP_BELIEFS:
                    for d in range(D):
                        col[d] = tot[k, d]
                    _belief(col, best, cb, y, x)
            for direction in range(4):
                if (direction == 0 and y == 0) or (direction == 1 and y == H - 1):
                    continue
                for k in range(kk):
                    a, yy, xx = _slot(H, W, y, x0 + 2 * (c0 + k), direction)
                    m = np.float32(np.inf)
                    for d in range(D):
                        hd = tot[k, d] - (E[a, yy, xx, d] if a >= 0 else np.float32(0.0))
                        f[d, k] = hd
                        if hd < m:
                            m = hd
                    hmin[k] = m
                for d in range(1, D):
                    for k in range(K):
                        f[d, k] = min(f[d, k], f[d - 1, k] + s32)
                for d in range(D - 2, -1, -1):
                    for k in range(K):
                        f[d, k] = min(f[d, k], f[d + 1, k] + s32)
                for k in range(kk):
                    a, yy, xx = _slot(H, W, y, x0 + 2 * (c0 + k), direction)
                    if a < 0:
                        continue
                    cap_k = hmin[k] + disc32  # the slot just read is replaced in place
                    for d in range(D):
                        fd = f[d, k]
                        E[a, yy, xx, d] = (fd if fd < cap_k else cap_k) - hmin[k]


@numba.njit(cache=True, parallel=True, nogil=True)
def _beliefs(data, E, parity, best, cb):  # pragma: no cover - compiled
    """Beliefs of the pixels of colour ``parity`` (-1: every pixel) from the edge messages."""
    H, W, D = E.shape[1:]
    zero = np.zeros(D, np.float32)
    for y in numba.prange(H):
        tot = np.empty(D, np.float32)
        for x in range(W):
            if parity >= 0 and (y + x) % 2 != parity:
                continue
            mu, md = _edge(E, zero, y, x, 0), _edge(E, zero, y, x, 1)
            ml, mr = _edge(E, zero, y, x, 2), _edge(E, zero, y, x, 3)
            for d in range(D):
                tot[d] = (((data[y, x, d] + mu[d]) + md[d]) + ml[d]) + mr[d]
            _belief(tot, best, cb, y, x)


@numba.njit(cache=True, parallel=True, nogil=True)
def _refine(Ec, kept, h, w):  # pragma: no cover - compiled
    """Edge messages of the next finer (h, w) level: a pixel of colour 0 starts with its 2 x 2
    parent's incoming messages (from the coarse edges if the parent is of colour 0, else as
    ``kept`` kept them in the coarse level's last half-sweep); colour 1's are overwritten before
    they are read."""
    hc, wc, D = Ec.shape[1:]
    E = np.empty((2, h, w, D), np.float32)
    for y in numba.prange(h):  # scalar indices throughout, no views (see _slot)
        for x in range(w):
            for a in range(2):  # the vertical edge (y, x)-(y + 1, x), then the horizontal one
                if (y == h - 1) if a == 0 else (x == w - 1):
                    for d in range(D):
                        E[a, y, x, d] = np.float32(0.0)
                    continue
                if (y + x) % 2 == 0:  # (y, x) is colour 0: its message from below / the right
                    py, px, direction = y // 2, x // 2, 1 if a == 0 else 3
                elif a == 0:  # (y + 1, x) is colour 0: its message from above
                    py, px, direction = (y + 1) // 2, x // 2, 0
                else:  # (y, x + 1): from the left
                    py, px, direction = y // 2, (x + 1) // 2, 2
                if (py + px) % 2 == 0:
                    b, yy, xx = _slot(hc, wc, py, px, direction)
                    if b >= 0:
                        for d in range(D):
                            E[a, y, x, d] = Ec[b, yy, xx, d]
                    else:
                        for d in range(D):
                            E[a, y, x, d] = np.float32(0.0)
                else:
                    for d in range(D):
                        E[a, y, x, d] = kept[direction, py, px // 2, d]
    return E


# ----------------------------------------------------------------------------------------------
# plain-numpy reference (small inputs)
# ----------------------------------------------------------------------------------------------
def _dt_reference(h: np.ndarray, s: float, disc: float, quadratic: bool) -> np.ndarray:
    """Distance transform along the last axis of float32 ``h``: brute force (O(L^2), exact, in
    float64) for the quadratic cost, the same two passes as the kernel for the linear one."""
    s32, disc32 = np.float32(s), np.float32(disc)
    hmin = h.min(axis=-1, keepdims=True)
    if quadratic:
        d = np.arange(h.shape[-1], dtype=np.float64)
        f = (h.astype(np.float64)[..., None, :] + np.float64(s) * (d[:, None] - d[None, :]) ** 2).min(axis=-1)
        f = f.astype(np.float32)
    else:
        f = h.copy()
        for d in range(1, h.shape[-1]):
            f[..., d] = np.minimum(f[..., d], f[..., d - 1] + s32)
        for d in range(h.shape[-1] - 2, -1, -1):
            f[..., d] = np.minimum(f[..., d], f[..., d + 1] + s32)
    return np.minimum(f, hmin + disc32) - hmin


def _half_sweep_reference(data, mu, md, ml, mr, parity, s, disc, quadratic) -> None:
    H, W, _ = mu.shape
    yy, xx = np.mgrid[0:H, 0:W]
    colour = (yy + xx) % 2 == parity
    tot = data + mu + md + ml + mr
    # (incoming array excluded, target array, source slice, target slice)
    moves = [
        (mu, md, (slice(1, None), slice(None)), (slice(None, -1), slice(None))),
        (md, mu, (slice(None, -1), slice(None)), (slice(1, None), slice(None))),
        (ml, mr, (slice(None), slice(1, None)), (slice(None), slice(None, -1))),
        (mr, ml, (slice(None), slice(None, -1)), (slice(None), slice(1, None))),
    ]
    for excluded, target, src, dst in moves:
        msg = _dt_reference(tot[src] - excluded[src], s, disc, quadratic)
        sel = colour[src]
        target[dst][sel] = msg[sel]


def _beliefs_reference(data, mu, md, ml, mr):
    tot = data + mu + md + ml + mr
    best = np.argmin(tot, axis=-1).astype(np.int32)
    idx = best[..., None]
    pad = np.pad(tot, ((0, 0), (0, 0), (1, 1)), constant_values=np.inf)
    return (
        best,
        np.take_along_axis(pad, idx, -1)[..., 0],
        np.take_along_axis(tot, idx, -1)[..., 0],
        np.take_along_axis(pad, idx + 2, -1)[..., 0],
    )


# ----------------------------------------------------------------------------------------------
# one level after the other (compiled edge layout; numpy reference with four message arrays)
# ----------------------------------------------------------------------------------------------
class _EdgeLevels:
    """Compiled levels: the two edge-message volumes ``E`` (:func:`_sweep`), refined level to level."""

    def __init__(self, ndisp, iterations, args):
        self.ndisp, self.iterations, self.args = ndisp, iterations, args
        self.E = self.kept = None

    def start(self, shape):
        if self.E is None:
            self.E = np.zeros((2,) + shape + (self.ndisp,), np.float32)
        else:  # peak: the fine edges (2 volumes) + the coarse edges and kept (1/4 + 1/4)
            self.E = _refine(self.E, self.kept, *shape)
            self.kept = None

    def run(self, data, last):
        """``iterations`` at this level; the last one keeps what the next step needs: the senders'
        incoming messages (``kept``, for the finer level) or, at the finest level, their beliefs
        (the other colour's come from the edges after it). Returns the beliefs when ``last``."""
        h, w, D = data.shape
        wanted = KEEP_BELIEFS if last else KEEP_MESSAGES
        kept = np.zeros((4, h, (w + 1) // 2, D) if wanted == KEEP_MESSAGES else (4, 1, 1, 1), np.float32)
        best = np.zeros((h, w) if last else (1, 1), np.int32)
        cb = np.full((3, h, w) if last else (3, 1, 1), np.inf, np.float32)
        for it in range(self.iterations):
            for parity in (0, 1):
                keep = wanted if (it == self.iterations - 1 and parity == 1) else KEEP_NOTHING
                _sweep(data, self.E, parity, *self.args, keep, kept, best, cb)
        if not last:
            self.kept = kept
            return None
        _beliefs(data, self.E, 0 if self.iterations else -1, best, cb)
        return best, cb[0], cb[1], cb[2]


class _ReferenceLevels:
    """Plain-numpy levels: four incoming-message arrays per pixel, upsampled level to level."""

    def __init__(self, ndisp, iterations, args):
        self.ndisp, self.iterations, self.args = ndisp, iterations, args
        self.msgs = None

    def start(self, shape):
        if self.msgs is None:
            self.msgs = [np.zeros(shape + (self.ndisp,), np.float32) for _ in range(4)]
        else:
            h, w = shape
            self.msgs = [np.ascontiguousarray(m.repeat(2, 0).repeat(2, 1)[:h, :w]) for m in self.msgs]

    def run(self, data, last):
        for _ in range(self.iterations):
            for parity in (0, 1):
                _half_sweep_reference(data, *self.msgs, parity, *self.args)
        return _beliefs_reference(data, *self.msgs) if last else None


# ----------------------------------------------------------------------------------------------
# driver
# ----------------------------------------------------------------------------------------------
#: Cost slices written into the (H, W, L) data term together: 16 float32 = a 64-byte cache line.
_SLICE_BLOCK = 16


def memory_needed(shape: tuple[int, int], ndisp: int) -> int:
    """Peak bytes of :func:`match_bp`: the data term and two edge-message volumes (float32), or
    the same three volumes while a level is refined (fine edges, coarse edges and ``kept``), plus
    images, beliefs and the block of slices waiting to be written into the data term, and the
    buffers of the slice being computed (measured: 0.96-0.98 of this at 300 x 400 x 64)."""
    h, w = shape
    return 3 * h * w * ndisp * 4 + (24 + _SLICE_BLOCK) * h * w * 4


@numba.njit(cache=True, inline="always")
def _term(c, lam, tau):  # pragma: no cover - compiled
    """The data term of a cost ``c``: ``lam * min(c, tau)`` (float32 in, float32 out)."""
    return lam * np.minimum(c, tau)


@numba.njit(cache=True, parallel=True, nogil=True)
def _put_slices(data, block, d0, n, lam, tau):  # pragma: no cover - compiled
    """``data[y, x, d0 + j] = lam * min(block[j, y, x], tau)`` for j < n: a block of (H, W)
    cost slices into the (H, W, L) data term."""
    H, W = data.shape[:2]
    for y in numba.prange(H):
        for x in range(W):
            for j in range(n):
                data[y, x, d0 + j] = _term(block[j, y, x], lam, tau)


def _data_term(slices, shape, ndisp, lam, tau) -> np.ndarray:
    """The (H, W, ndisp) float32 data term ``lam * min(C_d, tau)`` of the streamed ``(d, C_d)``
    cost slices, d = 0, 1, ...; it holds one :data:`_SLICE_BLOCK` of slices besides the volume."""
    data = np.empty(shape + (ndisp,), np.float32)
    block = np.empty((min(_SLICE_BLOCK, ndisp),) + shape, np.float32)
    d0 = 0
    for d, c in slices:
        block[d - d0] = c
        if d - d0 == len(block) - 1:
            _put_slices(data, block, d0, len(block), lam, tau)
            d0 = d + 1
    if d0 < ndisp:
        _put_slices(data, block, d0, ndisp - d0, lam, tau)
    return data


def _level_shapes(shape: tuple[int, int], levels: int) -> list[tuple[int, int]]:
    shapes = [shape]
    for _ in range(levels - 1):
        h, w = shapes[-1]
        if h < 4 or w < 4:
            break
        shapes.append(((h + 1) // 2, (w + 1) // 2))
    return shapes


@numba.njit(cache=True, nogil=True)
def _sum_2x2(a, lam=None, tau=None):  # pragma: no cover - compiled
    """(ceil(h/2), ceil(w/2)) sums of 2 x 2 blocks of the (h, w) ``a``, zero past an odd edge;
    summed ((top-left + bottom-left) + top-right) + bottom-right in ``a``'s type, as numpy's
    strided adds of the zero-padded array did (which took 50 ms of a 0.8 s BP on Motorcycle).
    With ``lam`` and ``tau``: the sums of the data term ``lam * min(a, tau)`` (a cost slice's
    first coarse level, without the full-size term as an array)."""
    h, w = a.shape
    out = np.empty(((h + 1) // 2, (w + 1) // 2), a.dtype)
    zero = np.zeros(1, a.dtype)[0]
    for i in range(out.shape[0]):
        y0, y1 = 2 * i, 2 * i + 1
        for j in range(out.shape[1]):
            x0, x1 = 2 * j, 2 * j + 1
            if lam is None:
                v00, v10 = a[y0, x0], a[y1, x0] if y1 < h else zero
                v01, v11 = a[y0, x1] if x1 < w else zero, a[y1, x1] if y1 < h and x1 < w else zero
            else:
                v00 = _term(a[y0, x0], lam, tau)
                v10 = _term(a[y1, x0], lam, tau) if y1 < h else zero
                v01 = _term(a[y0, x1], lam, tau) if x1 < w else zero
                v11 = _term(a[y1, x1], lam, tau) if y1 < h and x1 < w else zero
            out[i, j] = ((v00 + v10) + v01) + v11
    return out


def match_bp(
    left: np.ndarray,
    right: np.ndarray,
    *,
    cost,
    ndisp: int,
    iterations: int,
    levels: int,
    disc: float,
    s: float,
    smoothness: str,
    tau,
    lam,
    adaptive: bool,
    sigma: float,
    window,
    subpixel: bool,
    memory_budget,
    reference: bool,
) -> np.ndarray:
    """BP disparity; (H, W) float64 inputs, (H, W) float32 output (see :func:`stereomatch.match`)."""
    quadratic = smoothness == "quadratic"
    per_cost = SPEC.cost_values(cost.name)
    tau = per_cost["tau"] if tau is None else tau
    lam = per_cost["lam"] if lam is None else lam
    window = cost.spec.pixel_window if window is None else window
    check_budget("bp", left.shape, ndisp, memory_needed(left.shape, ndisp), memory_budget)

    if sigma > 0:
        left, right = (
            cv2.GaussianBlur(np.asarray(im, np.float32), (0, 0), sigma, borderType=cv2.BORDER_REFLECT)
            for im in (left, right)
        )
    shapes = _level_shapes(left.shape, levels)

    def slices():  # streamed again for each pass (contrast, coarse levels, finest level)
        return cost_slices(left, right, ndisp, cost, windows=(window,))

    kappa = 1.0
    if adaptive:
        kappa = slice_contrast(slices())
        kappa = kappa if kappa > 0 else 1.0  # identical views: any scale will do
    lam32, tau32 = np.float32(lam / kappa), np.float32(tau * kappa)

    args = (np.float32(s), np.float32(disc), quadratic)
    levels_run = _ReferenceLevels(ndisp, iterations, args) if reference else _EdgeLevels(ndisp, iterations, args)
    if len(shapes) > 1:
        # Coarse data terms straight from the streamed slices: the full-size volume is not held.
        coarse = [np.empty((ndisp,) + shp, np.float32) for shp in shapes[1:]]
        for d, c in slices():
            cur = _sum_2x2(c, lam32, tau32)  # the data term's 2 x 2 sums, straight from the cost
            coarse[0][d] = cur
            for vol in coarse[1:]:
                cur = _sum_2x2(cur)
                vol[d] = cur
        for k in range(len(coarse) - 1, -1, -1):
            levels_run.start(shapes[k + 1])
            # (H, W, L) like the finest level's; a coarse level is small next to the peak
            levels_run.run(np.ascontiguousarray(coarse[k].transpose(1, 2, 0)), last=False)
            coarse[k] = None  # free this level's data before the finer level allocates
    levels_run.start(left.shape)  # the coarse messages are freed here, before the data term
    data = _data_term(slices(), left.shape, ndisp, lam32, tau32)
    best, c_prev, c_best, c_next = levels_run.run(data, last=True)
    if subpixel:
        from ..disparity import subpixel_parabola

        return subpixel_parabola(best, c_prev, c_best, c_next)
    return best.astype(np.float32)


SPEC = MethodSpec(
    name="bp",
    summary="min-sum loopy belief propagation (Felzenszwalb-Huttenlocher: O(L) messages, checkerboard, multigrid)",
    match=match_bp,
    options=OPTIONS,
    memory=lambda h, w, ndisp: memory_needed((h, w), ndisp),
    seconds_per_gd=50.0,  # measured: median 46, 37-72 s/GD (270 Q maps, two jobs side by side)
    # Chosen by stereomatch.tuning; tau and lam are in units of the pair's cost contrast, so the
    # "*" values (the medians of the four) serve any other cost.
    cost_defaults={
        "sad": {"tau": 3.0, "lam": 1.0, "disc": 10.0},
        "mse": {"tau": 1.5, "lam": 10.0, "disc": 10.0},
        "ncc": {"tau": 0.5, "lam": 10.0, "disc": 10.0},
        "census": {"tau": 6.0, "lam": 1.0, "disc": 5.0},
        "adcensus": {"tau": 3.0, "lam": 1.0, "disc": 5.0},
        "*": {"tau": 3.0, "lam": 1.0},
    },  # chosen on all 21 protocol scenes (benchmarks/results/defaults-all.json); "*": the medians
    tune_space={"lam": (0.5, 1.0, 2.5, 5.0, 10.0), "tau": (0.5, 1.0, 1.5, 3.0, 6.0), "disc": (5.0, 10.0, 15.0, 30.0)},
    paper=True,
    # the combinations the evaluation protocol reports (their rank in its tables)
    protocol={"census": 6, "adcensus": 7},
    order=2,
)
