"""MGM: its recursion against a recursive evaluation of the definition, the compiled kernel
against the numpy reference, and its bad input."""

import functools

import numpy as np
import pytest
from helpers import scores

from stereomatch import match
from stereomatch.methods import mgm
from stereomatch.methods import more_global as mg


def _oracle(C, img, dx, dy, p1, p2, gamma, adapt):
    """L_r straight from the definition, by recursion on the predecessors (no scan order)."""
    H, W, D = C.shape
    px, py = -dy, dx

    def term(prev, q2):
        m = min(prev)
        return [min([prev[d], prev[d - 1] + p1 if d > 0 else 1 << 40, prev[d + 1] + p1 if d < D - 1 else 1 << 40,
                     m + q2]) - m for d in range(D)]  # fmt: skip

    def q2_of(y, x, qy, qx):
        if not adapt:
            return p2
        q = int(p2 * gamma / (gamma + abs(float(img[y, x]) - float(img[qy, qx]))))
        return max(q, p1 + 1) if p2 > p1 else p2

    @functools.cache
    def L(y, x):
        preds = [(qy, qx) for qy, qx in ((y - dy, x - dx), (y - py, x - px)) if 0 <= qy < H and 0 <= qx < W]
        terms = [term(L(qy, qx), q2_of(y, x, qy, qx)) for qy, qx in preds]
        c = [int(v) for v in C[y, x]]
        if len(terms) == 2:
            return tuple(c[d] + (terms[0][d] + terms[1][d]) // 2 for d in range(D))
        if terms:
            return tuple(c[d] + terms[0][d] for d in range(D))
        return tuple(c)

    return np.array([[L(y, x) for x in range(W)] for y in range(H)], np.int64)


@pytest.mark.parametrize("direction", mg.DIRECTIONS)
@pytest.mark.parametrize("adapt", [False, True])
def test_recursion_against_the_definition_on_a_5x5x4_volume(rng, direction, adapt):
    C = rng.integers(0, 200, (5, 5, 4)).astype(np.uint16)
    img = rng.uniform(0, 255, (5, 5)).astype(np.float32)
    dx, dy = direction
    want = _oracle(C, img, dx, dy, 15, 60, 16.0, adapt)
    L = np.empty(C.shape, np.int32)
    pen = (np.int32(15), np.int32(60), np.float32(16.0), adapt)
    mg._path(C, img, L, np.zeros(C.shape, np.uint32), dx, dy, *mg.scan(dx, dy, 5, 5), *pen)
    np.testing.assert_array_equal(L, want)
    np.testing.assert_array_equal(mg.path_reference(C, img, dx, dy, 15, 60, 16.0, adapt), want)


@pytest.mark.parametrize("direction", mg.DIRECTIONS)
@pytest.mark.parametrize("adapt", [False, True])
def test_the_parallel_kernels_equal_the_sequential_kernel_bit_for_bit(rng, direction, adapt):
    C = rng.integers(0, 3000, (23, 37, 9)).astype(np.uint16)  # not square: both wavefront kinds
    img = rng.uniform(0, 255, (23, 37)).astype(np.float32)
    dx, dy = direction
    args = (np.int32(90), np.int32(700), np.float32(16.0), adapt)
    seq, par = np.empty(C.shape, np.int32), np.full(C.shape, -1, np.int32)
    s_seq, s_par = (np.full(C.shape, 7, np.uint32) for _ in range(2))  # each adds its L to S
    mg._path(C, img, seq, s_seq, dx, dy, *mg.scan(dx, dy, 23, 37), *args)
    a, b = mg.wavefront(dx, dy)
    mg._path_parallel(C, img, par, s_par, dx, dy, *args)
    np.testing.assert_array_equal(par, seq)
    np.testing.assert_array_equal(s_par, s_seq)
    np.testing.assert_array_equal(s_seq, seq + 7)
    if (dx, dy) in ((1, 1), (-1, -1), (1, -1), (-1, 1)):
        assert 0 in (a, b)  # the diagonal directions: a whole row or column at a time


@pytest.mark.parametrize("direction", [d for d in mg.DIRECTIONS if 0 in d])
@pytest.mark.parametrize("wide", [False, True])
def test_the_first_direction_writes_the_sums_it_would_add_to_zeros(rng, direction, wide):
    """The first direction writes S (whatever it held) instead of adding to a zeroed S: the same
    S and L bit for bit, in both lane widths."""
    C = rng.integers(0, 3000 if wide else 200, (23, 37, 9)).astype(np.uint16)
    img = rng.uniform(0, 255, (23, 37)).astype(np.float32)
    dx, dy = direction
    args = (np.int32(90 if wide else 9), np.int32(700 if wide else 70), np.float32(16.0), True)
    l_type, s_type = (np.int32, np.uint32) if wide else (np.uint16, np.uint16)
    want_l, got_l = np.empty(C.shape, l_type), np.empty(C.shape, l_type)
    want_s, got_s = np.zeros(C.shape, s_type), np.full(C.shape, 12345, s_type)
    mg._path_parallel(C, img, want_l, want_s, dx, dy, *args)
    mg._path_parallel(C, img, got_l, got_s, dx, dy, *args, True)
    np.testing.assert_array_equal(got_l, want_l)
    np.testing.assert_array_equal(got_s, want_s)


def test_a_diagonal_first_direction_is_refused():
    C = np.zeros((5, 5, 3), np.uint16)
    with pytest.raises(ValueError, match="axis direction"):
        mg._path_parallel(C, np.zeros((5, 5), np.float32), C.copy(), C.copy(), 1, 1, np.int32(1), np.int32(2),
                          np.float32(16.0), True, True)  # fmt: skip


def _against_the_sequential_kernel(rng, direction, parallel):
    """``parallel(C, img, L, S, dx, dy, args)`` on a random volume (23 x 37, 9 disparities: not
    square) gives the same L and S as :func:`mg._path`, pixel after pixel."""
    C = rng.integers(0, 3000, (23, 37, 9)).astype(np.uint16)
    img = rng.uniform(0, 255, (23, 37)).astype(np.float32)
    dx, dy = direction
    args = (np.int32(90), np.int32(700), np.float32(16.0), True)
    seq, par = np.empty(C.shape, np.int32), np.full(C.shape, -1, np.int32)
    s_seq, s_par = (np.full(C.shape, 7, np.uint32) for _ in range(2))
    mg._path(C, img, seq, s_seq, dx, dy, *mg.scan(dx, dy, 23, 37), *args)
    parallel(C, img, par, s_par, dx, dy, args)
    np.testing.assert_array_equal(par, seq)
    np.testing.assert_array_equal(s_par, s_seq)


@pytest.mark.parametrize("direction", [d for d in mg.DIRECTIONS if 0 in d])
@pytest.mark.parametrize("tile", [(1, 1), (5, 5), (8, 8), (64, 64), (2, 11), (8, 37), (3, 1)])
def test_tiled_axis_paths_equal_the_sequential_kernel_bit_for_bit(rng, direction, tile):
    """An axis direction tile by tile (square and oblong tiles that do and do not divide the
    image, one pixel, one tile for all, a whole row wide)."""

    def tiles(C, img, L, S, dx, dy, args):
        mg._path_tiles(C, img, L, S, dx, dy, *mg.wavefront(dx, dy), *mg.scan(dx, dy, 23, 37), *tile, *args, ())

    _against_the_sequential_kernel(rng, direction, tiles)


@pytest.mark.parametrize("direction", [d for d in mg.DIRECTIONS if 0 not in d])
@pytest.mark.parametrize("pieces, depth", [(1, 1), (1, 7), (2, 3), (3, 4), (4, 2), (5, 1)])
def test_diamond_blocks_of_diagonal_paths_equal_the_sequential_kernel_bit_for_bit(rng, direction, pieces, depth):
    """A diagonal direction a block of lines at a time, each block in trapezoids then the
    triangles between them (pieces as wide as the blocks are deep allow, a last piece narrower,
    one piece, one line per block)."""
    a, b = mg.wavefront(*direction)
    assert -(-(37 if b != 0 else 23) // pieces) >= 2 * depth or pieces == 1  # the kernel's condition

    def blocks(C, img, L, S, dx, dy, args):
        mg._path_diamonds(C, img, L, S, dx, dy, a, b, pieces, depth, *args)

    _against_the_sequential_kernel(rng, direction, blocks)


def test_diamond_shape_keeps_every_piece_wide_enough():
    for n in (1, 5, 37, 64, 65, 130, 741, 2990):
        pieces, depth = mg._diamond_shape(n)
        width = -(-n // pieces)
        last = n - (pieces - 1) * width
        assert depth >= 1 and (pieces == 1 or (width >= 2 * depth and last >= depth)), n


@pytest.mark.parametrize("paths", [4, 8])
@pytest.mark.parametrize("cost", ["census", "sad"])  # 16-bit L and S; 32-bit
def test_kernel_matches_the_reference(paths, cost):
    from helpers import scene

    from stereomatch.registry import bind_cost

    left, right, *_, nd = scene("occlusion", w=40, h=24, ndisp=8)
    kw = dict(cost=bind_cost(cost, {}), ndisp=nd, paths=paths, P1=None, P2=None, p1_rel=None, p2_rel=None,
              p2_adapt=True, p2_gamma=16.0, window=None)  # fmt: skip
    S, _ = mgm.mgm_volume(left, right, **kw)
    R, _ = mgm.mgm_volume(left, right, reference=True, **kw)
    assert S.dtype == (np.uint16 if cost == "census" else np.uint32)
    np.testing.assert_array_equal(S.astype(np.int64), R)


def test_mgm_recovers_a_textured_scene():
    _, m = scores("occlusion", "mgm", "census")
    assert m["bad1_nonocc"] < 10.0 and m["corr"] > 0.85


@pytest.mark.parametrize("paths, why", [(6, "MGM takes 4 or 8 directions"), (16, "must be int >= 4 and <= 8")])
def test_paths_other_than_4_or_8_are_refused(paths, why):
    img = np.random.default_rng(0).uniform(0, 255, (20, 40))
    with pytest.raises(ValueError, match=f"options.mgm.paths={paths}: {why}"):
        match(img, img, method="mgm", cost="census", ndisp=8, paths=paths)
