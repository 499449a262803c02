"""Census: the census transform over a window, compared by the Hamming distance (Zabih & Woodfill).

Each pixel becomes a bit string, one bit per pixel of its ``census.window`` (h × w, centre
excluded): 1 where that neighbour is darker than the centre. Strings are packed into uint64
(at most 63 bits: 5 × 5 → 24, 7 × 7 → 48, 9 × 7 → 62; the matching takes them as uint32 where
they fit 32 bits, for a popcount in 32-bit lanes), and the cost of a disparity is the number of
differing bits, by popcount. It depends only on the *order* of grey levels around a
pixel, so a gain, bias or any monotonic change between the views (exposure, lighting) leaves
it unchanged — the radiometric changes that break SAD and MSE.

Range [0, bits] (the window mean of Hamming distances with ``windows``): it follows the
``census.window`` (24 bits for 5 × 5, 48 for 7 × 7); lower is better. The pixel cost is an
integer, and the whole pixel volume can be built at once (:func:`integer_volume`). Borders:
reflected (``cv2.BORDER_REFLECT``), as for the other costs; ``x - d < 0`` uses the first column
of the right view. Gray images only (not feature stacks).
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types
from numba.extending import overload

from ..spec import CostSpec, Option
from . import combine, prepare_gray

#: Census windows (height, width) allowed; bit strings must fit 63 bits.
WINDOWS = ((3, 3), (5, 5), (7, 7), (9, 7), (7, 9))


@numba.njit(cache=True, parallel=True, nogil=True)
def _census_padded(pad, h, w, wh, ww):  # pragma: no cover - compiled
    ry, rx = wh // 2, ww // 2
    out = np.zeros((h, w), np.uint64)
    for y in numba.prange(h):
        code = out[y]
        centre = pad[y + ry, rx : rx + w]
        # one neighbour at a time over the whole row: a branch-free loop over x that vectorises
        for dy in range(-ry, ry + 1):
            for dx in range(-rx, rx + 1):
                if dy == 0 and dx == 0:
                    continue
                nb = pad[y + ry + dy, rx + dx : rx + dx + w]
                for x in range(w):
                    code[x] = (code[x] << np.uint64(1)) | np.uint64(nb[x] < centre[x])
    return out


def census_transform(img, wh, ww):
    """(H, W) float32 -> (H, W) uint64 census codes over a wh x ww window (reflected borders):
    bit by bit in row-major window order, the first neighbour in the highest bit."""
    img = np.ascontiguousarray(img, np.float32)
    h, w = img.shape
    # numpy's "symmetric" is cv2.BORDER_REFLECT (-1 -> 0, h -> h - 1), also past a short axis
    pad = np.pad(img, ((wh // 2,) * 2, (ww // 2,) * 2), mode="symmetric")
    return _census_padded(pad, h, w, int(wh), int(ww))


def _popcount(v):
    """The number of set bits of a census code (compiled code only): 32-bit arithmetic for
    uint32 codes (:func:`codes` packs strings of at most 32 bits so: 8 lanes a vector and a
    native multiply, where AVX2 has neither for 64 bits), else 64-bit."""
    raise NotImplementedError("_popcount() is for compiled kernels")


@overload(_popcount, inline="always")
def _popcount_of(v):  # pragma: no cover - compiled
    if v == types.uint32:

        def count32(v):
            v = np.uint32(v - np.uint32((v >> np.uint32(1)) & np.uint32(0x55555555)))
            v = np.uint32((v & np.uint32(0x33333333)) + ((v >> np.uint32(2)) & np.uint32(0x33333333)))
            v = np.uint32((v + np.uint32(v >> np.uint32(4))) & np.uint32(0x0F0F0F0F))
            return np.uint32(np.uint32(v * np.uint32(0x01010101)) >> np.uint32(24))

        return count32

    def count64(v):
        v = v - ((v >> np.uint64(1)) & np.uint64(0x5555555555555555))
        v = (v & np.uint64(0x3333333333333333)) + ((v >> np.uint64(2)) & np.uint64(0x3333333333333333))
        v = (v + (v >> np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
        return (v * np.uint64(0x0101010101010101)) >> np.uint64(56)

    return count64


@numba.njit(cache=True, parallel=True, nogil=True)
def hamming_slice(cl, cr, d, out):  # pragma: no cover - compiled
    """out[y, x] = popcount(cl[y, x] ^ cr[y, max(x - d, 0)]) as float32."""
    h, w = cl.shape
    for y in numba.prange(h):
        for x in range(w):
            xr = x - d if x >= d else 0
            out[y, x] = np.float32(_popcount(cl[y, x] ^ cr[y, xr]))


@numba.njit(cache=True, parallel=True, nogil=True)
def hamming_volume(cl, cr, ndisp, out, scale):  # pragma: no cover - compiled
    """out[y, x, d] = scale * popcount(cl[y, x] ^ cr[y, max(x - d, 0)]) in out's unsigned
    dtype (``scale`` a uint64; uint8 at scale 1), (H, W, D) layout (SGM)."""
    h, w = cl.shape
    for y in numba.prange(h):
        right = cr[y]
        for x in range(w):
            a, cell = cl[y, x], out[y, x]
            inside = min(ndisp, x + 1)
            for d in range(inside):  # unsigned index: numba then tests none for a negative value
                cell[d] = _popcount(a ^ right[np.uint64(x - d)]) * scale
            for d in range(inside, ndisp):  # x - d < 0: the right view's first column
                cell[d] = _popcount(a ^ right[0]) * scale


def bits(window) -> int:
    """Bits of a census string over an (h, w) window (the centre is not compared)."""
    return window[0] * window[1] - 1


def codes(left, right, window):
    """Census codes of both gray views: two (H, W) uint32 arrays where the strings fit 32 bits
    (5 x 5 and smaller windows), else uint64."""
    lf, rf = (np.ascontiguousarray(np.asarray(a, np.float32)) for a in (left, right))
    cl, cr = census_transform(lf, *window), census_transform(rf, *window)
    if bits(window) <= 32:  # the same bits: a popcount in 32-bit lanes
        return cl.astype(np.uint32), cr.astype(np.uint32)
    return cl, cr


def integer_volume(left, right, ndisp, window=(5, 5)):
    """The (H, W, ndisp) uint8 Hamming distances of the two views' census codes: the window-1
    slices, all at once, disparities last."""
    out = np.empty((*np.shape(left), ndisp), np.uint8)
    scaled_integer_volume(left, right, ndisp, 1, out, window)
    return out


def scaled_integer_volume(left, right, ndisp, scale, out, window=(5, 5)):
    """:func:`integer_volume` times the integer ``scale``, written into ``out`` ((H, W, ndisp),
    uint16 or another unsigned dtype wide enough for ``scale`` x the bits)."""
    cl, cr = codes(left, right, window)
    hamming_volume(cl, cr, ndisp, out, np.uint64(scale))


def slices(left, right, ndisp, windows, weights, window=(5, 5)):
    """Window means of Hamming distances of census codes (see :func:`stereomatch.costs.cost_slices`)."""
    lg, rg, windows, weights = prepare_gray(left, right, windows, weights, "census")
    cl, cr = codes(lg, rg, window)
    acc = np.empty(lg.shape, np.float32)
    # one pixel window: the distances are the slice (no copy of it per disparity)
    pixel = acc if windows == [1] else np.empty(lg.shape, np.float32)
    for d in range(ndisp):
        hamming_slice(cl, cr, d, pixel)
        if pixel is not acc:
            combine(acc, pixel, windows, weights)
        yield d, acc


SPEC = CostSpec(
    name="census",
    summary="Hamming distance of census bit strings (5x5 default), bits",
    slices=slices,
    value_range=lambda params: (0.0, float(bits(params.get("window", (5, 5))))),
    features=False,
    integer=True,
    integer_volume=integer_volume,
    scaled_integer_volume=scaled_integer_volume,
    options={
        "window": Option(
            (5, 5), "census window [height, width] (odd sides, at most 63 bits)", kind="shape", choices=WINDOWS
        )
    },
    # the 0.3 spellings, deprecated
    legacy={"census_window": "window"},
    order=3,
)
