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
from .bp_messages import _EdgeLevels, _ReferenceLevels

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
    "subpixel": Option(False, "sub-pixel refinement on the final beliefs by the selection's fit", kind="bool"),
    "memory_budget": Option(
        None, "memory BP may use (None: the machine's available memory)", kind="float", lo=0, lo_open=True, unit="bytes"
    ),
    "reference": Option(False, "use the plain-numpy reference instead of the compiled kernels", kind="bool", hook=True),
}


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
    if subpixel:  # the selection's sub-pixel fit on the final beliefs
        return cost.subpixel(best, c_prev, c_best, c_next)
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
    optimiser="min-sum loopy belief propagation, coarse to fine; the winner of the beliefs",
    order=2,
)
