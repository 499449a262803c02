"""PatchMatch Stereo (Bleyer, Rhemann & Rother, BMVC 2011): a slanted support plane per pixel.

Every pixel p carries a plane ``d = a x + b y + c``; its cost is the adaptive-support-weight sum
over a window W_p around p,

    m(p, f) = Σ_{q ∈ W_p} w(p, q) ρ(q, q - d_f(q)),   w(p, q) = exp(-|I_p - I_q| / γ),
    ρ(q, q') = (1 - α) min(|I_q - I'_{q'}|, τ_col) + α min(|∇I_q - ∇I'_{q'}|, τ_grad),

(with ``lab`` the weight's distance is the CIELab ΔE of the colour views instead, as Yoon & Kweon's
adaptive support weights measure it, CVPR 2005 / PAMI 2006), with the right view and its
x-gradient sampled at the sub-pixel q' by linear interpolation
(the paper's cost: on the colour views where :func:`stereomatch.match` is given them, each
difference the mean over the channels; else on gray levels). A slanted plane
fits slanted and curved surfaces, which fronto-parallel windows (BM, SGM's pixel costs) cut
into steps; the disparity is the plane's value at p, so it is sub-pixel by construction.

The search, for ``iterations`` rounds:

1. **Random initialisation**: a random disparity in the search range and a random unit normal
   (its slant limited to :data:`MAX_SLANT`).
2. **Spatial propagation**: each pixel tries the planes of its neighbours at distance 1 and 3
   in the four axis directions and keeps the one that costs less at it.
3. **Plane refinement**: random changes of the pixel's disparity and normal, their range
   halved every round (from half the search range and a unit normal), kept where they cost less.

Bleyer et al. sweep the image sequentially; here the pixels are updated in red-black
(checkerboard) order as Gipuma does (Galliani, Lasinger & Schindler, ICCV 2015): all pixels of
one colour at once, in parallel, reading only the other colour's planes, so the result does
not depend on the number of threads. Random numbers are a hash of (seed, round, pixel, draw):
the same inputs give the same map, bit for bit.

4. **View propagation** (``view_propagation``, on by default): where the refinement chain
   asks for the right view's map (its left-right check), both views are searched together —
   the right view as the mirrored pair, with the same draws a separate run would make — and
   after each round every pixel's plane is offered, transformed into the other view's frame
   (the same surface: a right plane d = a' x + b' y + c' of the mirrored frame is the left
   plane (-a', b', c' + a' (W - 1)) / (1 - a')), to the pixel of the other view it matches,
   which keeps it where it costs less there. Each row of one view sends only to the same row
   of the other, so the rows go in parallel and the result stays independent of the threads.
   Without view propagation the two maps are those of two separate runs, bit for bit.

What fails the left-right check is filled by the chain (``fill``: the background's disparity
along the row) and smoothed by its median.

Costs: ``native`` only (the cost above is part of the method).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..spec import MethodSpec, Option
from .semiglobal import REFINE

#: The largest |a|, |b| of a plane (px of disparity per px): normals closer to the image plane
#: than this are drawn again (Bleyer et al. bound the normal the same way).
MAX_SLANT = 3.0
#: The smallest disparity change the refinement still tries (px); its rounds stop halving there.
MIN_STEP = 0.05

OPTIONS = {
    "window": Option(21, "side of the support window (odd)", kind="window", unit="px"),
    "stride": Option(2, "sample every stride-th pixel of the window (Gipuma's sparse support)", kind="int",
                     lo=1, hi=8),
    "gamma": Option(10.0, "support weight falloff: exp(-|I_p - I_q| / gamma)", kind="float", lo=0.0,
                    lo_open=True, unit="gray levels"),
    "alpha": Option(0.9, "weight of the gradient term in the pixel cost", kind="float", lo=0.0, hi=1.0),
    "tau_col": Option(10.0, "truncation of the intensity difference", kind="float", lo=0.0, lo_open=True,
                      unit="gray levels"),
    "tau_grad": Option(2.0, "truncation of the gradient difference", kind="float", lo=0.0, lo_open=True,
                       unit="gray levels / px"),
    "iterations": Option(6, "rounds of propagation and refinement (each: red, then black pixels)", kind="int",
                         lo=1, hi=64),
    "refine_draws": Option(3, "random plane changes tried per pixel and round", kind="int", lo=0, hi=32),
    "seed": Option(0, "seed of the random initialisation and changes", kind="int", lo=0),
    "lab": Option(False, "support weights from the CIELab distance of the colour views (Yoon & Kweon 2006) "
                  "instead of their mean channel difference", kind="bool"),
    "view_propagation": Option(True, "offer each plane to the pixel it matches in the other view, where both views "
                               "are searched (the left-right check)", kind="bool"),
}  # fmt: skip


def memory_needed(h: int, w: int, ndisp: int) -> int:
    """Peak bytes: for each of the two views searched together (the left-right check), the
    planes (3 float64) and costs (float64) per pixel, four float64 images and the maps."""
    return 2 * (32 + 16 + 48) * h * w


# ----------------------------------------------------------------------------------------------
# compiled kernels
# ----------------------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _uniform(seed, a, b, c):  # pragma: no cover - compiled
    """A uniform draw in [0, 1) from the hash of four integers (splitmix64)."""
    z = np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15)
    for v in (a, b, c):
        z ^= np.uint64(v) + np.uint64(0x9E3779B97F4A7C15) + (z << np.uint64(6)) + (z >> np.uint64(2))
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return np.float64(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@numba.njit(cache=True, inline="always")
def _plane_cost(
    I, G, Ir, Gr, Iw, euclid, wlut, x, y, a, b, c, r, stride, alpha, tau_c, tau_g, dmax
):  # pragma: no cover
    """m(p, f) of the plane (a, b, c) at p = (x, y); inf when d_f(p) leaves [0, dmax]. ``I``,
    ``Ir``: (H, W, C) views (C = 1 gray, 3 colour: differences are channel means); the weights
    compare ``Iw`` (H, W, K): the mean channel difference, or with ``euclid`` the Euclidean
    distance (CIELab's ΔE)."""
    H, W, C = I.shape
    dp = a * x + b * y + c
    if dp < 0.0 or dp > dmax:
        return np.inf
    inv = 1.0 / C
    K = Iw.shape[2]
    kinv = 1.0 / K
    far = (1.0 - alpha) * tau_c + alpha * tau_g  # a sample outside the right view: the worst cost
    total = 0.0
    for yy in range(max(0, y - r), min(H, y + r + 1), stride):
        for xx in range(max(0, x - r), min(W, x + r + 1), stride):
            dist = 0.0
            if euclid:
                for ch in range(K):
                    dist += (Iw[y, x, ch] - Iw[yy, xx, ch]) ** 2
                dist = math.sqrt(dist)
            else:
                for ch in range(K):
                    dist += abs(Iw[y, x, ch] - Iw[yy, xx, ch])
                dist *= kinv
            w = wlut[min(255, int(dist + 0.5))]
            xr = xx - (a * xx + b * yy + c)
            if xr < 0.0 or xr > W - 1:
                total += w * far
                continue
            x0 = int(xr)
            if x0 >= W - 1:
                x0 = W - 2
            f = xr - x0
            diff = 0.0
            for ch in range(C):
                diff += abs(I[yy, xx, ch] - ((1.0 - f) * Ir[yy, x0, ch] + f * Ir[yy, x0 + 1, ch]))
            gr = (1.0 - f) * Gr[yy, x0] + f * Gr[yy, x0 + 1]
            total += w * ((1.0 - alpha) * min(diff * inv, tau_c) + alpha * min(abs(G[yy, xx] - gr), tau_g))
    return total


@numba.njit(cache=True, inline="always")
def _plane_from(x, y, z, nx, ny, nz):  # pragma: no cover - compiled
    """(a, b, c) of the plane through (x, y, z) with normal (nx, ny, nz), nz > 0."""
    return -nx / nz, -ny / nz, (nx * x + ny * y + nz * z) / nz


@numba.njit(cache=True, inline="always")
def _random_normal(seed, i, k, t, max_slant):  # pragma: no cover - compiled
    """A random unit normal with |nx/nz|, |ny/nz| <= max_slant (drawn again until it is)."""
    for j in range(64):
        nx = 2.0 * _uniform(seed, i, k, 4 * t + j * 1000 + 1) - 1.0
        ny = 2.0 * _uniform(seed, i, k, 4 * t + j * 1000 + 2) - 1.0
        nz = _uniform(seed, i, k, 4 * t + j * 1000 + 3)
        if nz > 0.0 and abs(nx) <= max_slant * nz and abs(ny) <= max_slant * nz:
            n = math.sqrt(nx * nx + ny * ny + nz * nz)
            return nx / n, ny / n, nz / n
    return 0.0, 0.0, 1.0


@numba.njit(cache=True, parallel=True, nogil=True)
def _init(
    I, G, Ir, Gr, Iw, euclid, wlut, planes, costs, r, stride, alpha, tau_c, tau_g, dmax, seed, max_slant
):  # pragma: no cover
    H, W = I.shape[0], I.shape[1]
    for y in numba.prange(H):
        for x in range(W):
            i = y * W + x
            z = _uniform(seed, i, 0, 0) * dmax
            nx, ny, nz = _random_normal(seed, i, 0, 1, max_slant)
            a, b, c = _plane_from(x, y, z, nx, ny, nz)
            planes[y, x, 0], planes[y, x, 1], planes[y, x, 2] = a, b, c
            costs[y, x] = _plane_cost(
                I, G, Ir, Gr, Iw, euclid, wlut, x, y, a, b, c, r, stride, alpha, tau_c, tau_g, dmax
            )


@numba.njit(cache=True, parallel=True, nogil=True)
def _sweep(I, G, Ir, Gr, Iw, euclid, wlut, planes, costs, colour, rnd, r, stride, alpha, tau_c, tau_g, dmax, seed,
           draws, dz, dn, max_slant):  # pragma: no cover - compiled  # fmt: skip
    """Propagation then refinement for the pixels with (x + y) % 2 == colour, in parallel. They
    read the planes of the other colour only, so the order of the threads does not matter."""
    H, W = I.shape[0], I.shape[1]
    for y in numba.prange(H):
        for x in range((y + colour) % 2, W, 2):
            best = costs[y, x]
            a, b, c = planes[y, x, 0], planes[y, x, 1], planes[y, x, 2]
            for k in range(8):  # neighbours at distance 1 and 3: the other colour
                step = 1 if k < 4 else 3
                j = k % 4
                qx = x + (step if j == 0 else -step if j == 1 else 0)
                qy = y + (step if j == 2 else -step if j == 3 else 0)
                if qx < 0 or qx >= W or qy < 0 or qy >= H:
                    continue
                ca, cb, cc = planes[qy, qx, 0], planes[qy, qx, 1], planes[qy, qx, 2]
                if ca == a and cb == b and cc == c:
                    continue
                m = _plane_cost(I, G, Ir, Gr, Iw, euclid, wlut, x, y, ca, cb, cc, r, stride, alpha, tau_c, tau_g, dmax)
                if m < best:
                    best, a, b, c = m, ca, cb, cc
            i = y * W + x
            for t in range(draws):
                z = a * x + b * y + c
                n = math.sqrt(a * a + b * b + 1.0)
                nx, ny, nz = -a / n, -b / n, 1.0 / n
                u = rnd * 64 + t
                z2 = z + dz * (2.0 * _uniform(seed, i, u, 5) - 1.0)
                if t % 3 == 1:  # the normal alone, the disparity alone, then both
                    z2 = z
                mx, my, mz = nx, ny, nz
                if t % 3 != 2:
                    mx = nx + dn * (2.0 * _uniform(seed, i, u, 6) - 1.0)
                    my = ny + dn * (2.0 * _uniform(seed, i, u, 7) - 1.0)
                    mz = nz + dn * (2.0 * _uniform(seed, i, u, 8) - 1.0)
                if mz <= 0.0 or abs(mx) > max_slant * mz or abs(my) > max_slant * mz:
                    continue
                ca, cb, cc = _plane_from(x, y, z2, mx, my, mz)
                m = _plane_cost(I, G, Ir, Gr, Iw, euclid, wlut, x, y, ca, cb, cc, r, stride, alpha, tau_c, tau_g, dmax)
                if m < best:
                    best, a, b, c = m, ca, cb, cc
            planes[y, x, 0], planes[y, x, 1], planes[y, x, 2] = a, b, c
            costs[y, x] = best


@numba.njit(cache=True, inline="always")
def _other_view(a, b, c, w):  # pragma: no cover - compiled
    """The plane of one view's frame in the other's (left <-> mirrored right; the map is its own
    inverse); a plane that folds the other view (a >= 1) gives NaN."""
    den = 1.0 - a
    if den <= 0.0:
        return np.nan, np.nan, np.nan
    return -a / den, b / den, (c + a * (w - 1)) / den


@numba.njit(cache=True, parallel=True, nogil=True)
def _view_propagate(I, G, Ir, Gr, Iw, euclid, wlut, planes, costs, source, r, stride, alpha, tau_c, tau_g, dmax,
                    max_slant):  # pragma: no cover - compiled  # fmt: skip
    """Offer every plane of ``source`` (the other view's, in its own frame) to the pixel of this
    view it matches, transformed into this view's frame; kept where it costs less. A row of the
    other view matches only the same row here: one thread per row, each row in a fixed order."""
    H, W = I.shape[0], I.shape[1]
    for y in numba.prange(H):
        for xs in range(W):
            sa, sb, sc = source[y, xs, 0], source[y, xs, 1], source[y, xs, 2]
            x = int(np.rint(W - 1 - xs + sa * xs + sb * y + sc))  # the pixel it matches, in this frame
            if x < 0 or x >= W:
                continue
            a, b, c = _other_view(sa, sb, sc, W)
            if not (abs(a) <= max_slant and abs(b) <= max_slant):  # NaN too
                continue
            m = _plane_cost(I, G, Ir, Gr, Iw, euclid, wlut, x, y, a, b, c, r, stride, alpha, tau_c, tau_g, dmax)
            if m < costs[y, x]:
                planes[y, x, 0], planes[y, x, 1], planes[y, x, 2] = a, b, c
                costs[y, x] = m


@numba.njit(cache=True, parallel=True, nogil=True)
def _disparity(planes, out):  # pragma: no cover - compiled
    H, W = out.shape
    for y in numba.prange(H):
        for x in range(W):
            out[y, x] = planes[y, x, 0] * x + planes[y, x, 1] * y + planes[y, x, 2]


def _gradient(img: np.ndarray) -> np.ndarray:
    """Central-difference x-gradient (gray levels / px), one-sided at the borders."""
    g = np.empty_like(img)
    g[:, 1:-1] = 0.5 * (img[:, 2:] - img[:, :-2])
    g[:, 0], g[:, -1] = img[:, 1] - img[:, 0], img[:, -1] - img[:, -2]
    return g


def lab_view(rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) sRGB in grey-level units (0-255) -> CIELab (D65; L 0-100, a and b about
    -128-127), float64 (scikit-image's exact conversion; OpenCV's float one differs by up to
    0.2)."""
    from skimage.color import rgb2lab

    return np.ascontiguousarray(rgb2lab(np.clip(np.asarray(rgb, np.float64) / 255.0, 0.0, 1.0)), np.float64)


class _View:
    """One view's side of the search: its images, weights, planes (H, W, 3: a, b, c) and costs
    (H, W), matched against the other view."""

    def __init__(self, gray, other, colour, gamma, lab=False):
        gl, gr = np.ascontiguousarray(gray, np.float64), np.ascontiguousarray(other, np.float64)
        G, Gr = _gradient(gl), _gradient(gr)
        if colour is None:
            I, Ir = gl[:, :, None], gr[:, :, None]
        else:
            I, Ir = (np.ascontiguousarray(c, np.float64) for c in colour)
        Iw = lab_view(colour[0]) if lab else I  # the support weights' colour space
        wlut = np.exp(-np.arange(256, dtype=np.float64) / gamma)
        self.images = (I, G, Ir, Gr, Iw, lab, wlut)
        self.planes = np.empty((*gl.shape, 3), np.float64)
        self.costs = np.empty(gl.shape, np.float64)


def search_views(views, ndisp, *, window, stride, gamma, alpha, tau_col, tau_grad, iterations, refine_draws, seed,
                 view_propagation=False, lab=False):  # fmt: skip
    """The search above on each of ``views`` ((gray, other, colour-or-None) triples: a view, the
    view it is matched against, their colour views), with view propagation between the first
    two when asked, support weights from CIELab with ``lab`` (each view's colour needed); each
    view's planes (H, W, 3: a, b, c) and costs (H, W)."""
    if lab and any(c is None for _, _, c in views):
        raise ValueError("method 'patchmatch': its lab option needs the colour views: match(..., colour=(left_rgb, "
                         "right_rgb))")  # fmt: skip
    sides = [_View(g, o, c, gamma, lab) for g, o, c in views]
    r, dmax = window // 2, float(ndisp - 1)
    args = (r, stride, alpha, tau_col, tau_grad, dmax)
    for v in sides:
        _init(*v.images, v.planes, v.costs, *args, seed, MAX_SLANT)
    dz, dn = dmax / 2.0, 1.0
    for it in range(iterations):
        for v in sides:
            for colour in (0, 1):
                _sweep(*v.images, v.planes, v.costs, colour, 2 * it + colour + 1, *args, seed, refine_draws,
                       max(dz, MIN_STEP), dn, MAX_SLANT)  # fmt: skip
        if view_propagation and len(sides) == 2:
            for v, other in (sides, sides[::-1]):
                _view_propagate(*v.images, v.planes, v.costs, other.planes, *args, MAX_SLANT)
        dz, dn = dz / 2.0, dn / 2.0
    return [(v.planes, v.costs) for v in sides]


def search(left, right, ndisp, *, colour=None, view_propagation=False, **options):
    """The planes (H, W, 3: a, b, c) and their costs (H, W) of the left view after the search
    above; with ``colour`` ((H, W, 3) views) the weights and the intensity term compare colours
    (channel means, so the same thresholds apply), the gradient term stays the gray views'."""
    return search_views([(left, right, colour)], ndisp, **options)[0]


def _map(planes, ndisp):
    out = np.empty(planes.shape[:2], np.float32)
    _disparity(planes, out)
    return np.clip(out, np.float32(0), np.float32(ndisp - 1))


def match_patchmatch(left, right, *, cost, ndisp, colour=None, **options):
    """PatchMatch Stereo disparity; (H, W) float64 inputs (and their colour, when given), (H, W)
    float32 output, sub-pixel."""
    planes, _ = search(left, right, ndisp, colour=colour, **options)
    return _map(planes, ndisp)


def match_patchmatch_both(left, right, *, cost, ndisp, colour=None, view_propagation=True, **options):
    """Both views' maps ((H, W) float32 each, the right one in the right view's frame) from one
    search of both views, with view propagation between them when ``view_propagation``."""
    flip = np.fliplr
    mirrored = None if colour is None else (flip(colour[1]).copy(), flip(colour[0]).copy())
    views = [(left, right, colour), (flip(right).copy(), flip(left).copy(), mirrored)]
    (pl, _), (pr, _) = search_views(views, ndisp, view_propagation=view_propagation, **options)
    return _map(pl, ndisp), np.ascontiguousarray(flip(_map(pr, ndisp)))


SPEC = MethodSpec(
    name="patchmatch",
    summary="PatchMatch Stereo (Bleyer et al. 2011): slanted support planes, adaptive weights, red-black search",
    match=match_patchmatch,
    match_both=match_patchmatch_both,
    match_both_runs=1.0,
    options=OPTIONS,
    costs=("native",),
    memory=memory_needed,
    seconds_per_gd=400.0,
    post_defaults={"refine": REFINE},
    tune_space={"gamma": (5.0, 10.0, 20.0), "alpha": (0.5, 0.9), "window": (15, 21)},
    # the combination the evaluation protocol reports (its rank in its tables)
    protocol={"native": 11},
    colour=True,
    optimiser="PatchMatch search over slanted planes (propagation, random refinement); each pixel's plane",
    order=13,
)
