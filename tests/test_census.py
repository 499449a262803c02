"""Census: the transform by hand, Hamming by popcount, radiometric invariance, the option checks."""

import numpy as np
import pytest
from helpers import scene, scores

from stereomatch import match
from stereomatch.costs import census, cost_volume


def test_census_code_by_hand():
    img = np.array([[1, 2, 3], [4, 5, 6], [7, 8, 9]], np.float32)
    code = census.census_transform(img, 3, 3)[1, 1]
    # neighbours row by row, centre skipped: 1 2 3 4 | 6 7 8 9 -> darker than 5: 1 1 1 1 0 0 0 0
    assert int(code) == 0b11110000
    assert census.bits((9, 7)) == 62 and census.bits((5, 5)) == 24


@pytest.mark.parametrize("window", [(3, 3), (5, 5), (9, 7), (7, 9)])
def test_census_codes_follow_the_definition(rng, window):
    """Bit by bit in row-major window order (first neighbour highest), borders reflected as
    cv2.BORDER_REFLECT, also on an image smaller than the window in one axis."""
    for shape in ((11, 13), (4, 12)):
        img = rng.integers(0, 6, shape).astype(np.float32)  # ties: equal is not darker
        wh, ww = window
        pad = np.pad(img, ((wh // 2,) * 2, (ww // 2,) * 2), mode="symmetric")
        h, w = shape
        expect = np.zeros(shape, np.uint64)
        for dy in range(wh):
            for dx in range(ww):
                if (dy, dx) != (wh // 2, ww // 2):
                    darker = pad[dy : dy + h, dx : dx + w] < img
                    expect = (expect << np.uint64(1)) | darker.astype(np.uint64)
        np.testing.assert_array_equal(census.census_transform(img, wh, ww), expect)


@pytest.mark.parametrize("dtype, top", [(np.uint64, 2**62), (np.uint32, 2**32)])
def test_hamming_is_popcount_of_xor(rng, dtype, top):
    """Codes of 63 bits in uint64, of 32 bits in uint32 (the 32-bit popcount), all bits set too."""
    a = rng.integers(0, top, (4, 6), dtype=np.uint64).astype(dtype)
    b = rng.integers(0, top, (4, 6), dtype=np.uint64).astype(dtype)
    a[0, 0], b[0, 0] = top - 1, 0
    out = np.empty((4, 6), np.float32)
    census.hamming_slice(a, b, 0, out)
    expect = np.array([[bin(int(x) ^ int(y)).count("1") for x, y in zip(ra, rb)] for ra, rb in zip(a, b)])
    np.testing.assert_array_equal(out, expect)
    vol = np.empty((4, 6, 3), np.uint8)
    census.hamming_volume(a, b, 3, vol, np.uint64(1))
    np.testing.assert_array_equal(vol[:, :, 0], expect)
    scaled = np.empty((4, 6, 3), np.uint16)  # the scaled volume a quantising method writes at once
    census.hamming_volume(a, b, 3, scaled, np.uint64(170))
    np.testing.assert_array_equal(scaled, vol.astype(np.uint16) * 170)
    np.testing.assert_array_equal(vol[:, 2:, 2], [[bin(int(x) ^ int(y)).count("1") for x, y in zip(ra[2:], rb[:-2])]
                                                 for ra, rb in zip(a, b)])  # fmt: skip
    np.testing.assert_array_equal(vol[:, :2, 2], [[bin(int(x) ^ int(rb[0])).count("1") for x in ra[:2]]
                                                 for ra, rb in zip(a, b)])  # fmt: skip


def test_codes_of_short_strings_are_32_bit_with_the_same_bits():
    img = np.random.default_rng(3).uniform(0, 255, (9, 11)).astype(np.float32)
    for window, dtype in (((5, 5), np.uint32), ((3, 3), np.uint32), ((7, 7), np.uint64)):
        cl, _ = census.codes(img, img, window)
        assert cl.dtype == dtype
        np.testing.assert_array_equal(cl.astype(np.uint64), census.census_transform(img, *window))


def test_census_ignores_monotonic_changes():
    left, right, *_, nd = scene("occlusion")
    v1 = cost_volume(left, right, nd, "census")
    v2 = cost_volume(left, 0.5 * right + 40, nd, "census")  # gain and bias
    v3 = cost_volume(left, 255 * (right / 255) ** 0.7, nd, "census")  # gamma
    np.testing.assert_array_equal(v1, v2)
    np.testing.assert_array_equal(v1, v3)
    assert v1.min() >= 0 and v1.max() <= 24


@pytest.mark.parametrize("method", ["bm", "bmdp", "bp", "dwac", "sgm"])
def test_census_fixes_the_radiometric_scene(method):
    """On the gain/bias scene every cost-volume method with census beats itself with SAD."""
    _, sad = scores("occlusion-gainbias", method, "sad")
    _, cen = scores("occlusion-gainbias", method, "census")
    assert cen["bad1_nonocc"] < sad["bad1_nonocc"] / 2, (cen["bad1_nonocc"], sad["bad1_nonocc"])


def test_census_window_options():
    img = np.random.default_rng(0).uniform(0, 255, (30, 40))
    d = match(img, np.roll(img, -3, axis=1), method="bm", cost="census", ndisp=6, census_window=[7, 9])
    assert (d[5:-5, 10:-5] == 3).mean() > 0.95
    with pytest.raises(ValueError, match=r"options.bm.census.window=\[4, 4\]"):
        match(img, img, method="bm", cost="census", ndisp=4, census_window=[4, 4])
    with pytest.raises(ValueError, match=r"census.window=\[11, 11\]"):  # over 63 bits: not offered
        match(img, img, method="bm", cost="census", ndisp=4, census_window=[11, 11])
    small = img[:4, :40]
    with pytest.raises(ValueError, match="window larger than the 40x4 image"):
        match(small, small, method="bm", cost="census", ndisp=4, census_window=[9, 7], window=1)
    with pytest.raises(ValueError, match="does not run with cost 'census'"):
        match(img, img, method="gf", cost="census", ndisp=4)


def test_declared_range_follows_the_window():
    from stereomatch.registry import bind_cost, cost_spec

    for window, bits in (((3, 3), 8), ((5, 5), 24), ((7, 7), 48), ((9, 7), 62)):
        assert bind_cost("census", {"census_window": window}).range == (0.0, float(bits))
    assert cost_spec("census").nominal_range() == (0.0, 24.0)


@pytest.mark.parametrize("window", [(3, 3), (5, 5), (9, 7)])
def test_integer_volume_is_the_window_one_slices(rng, window):
    right = rng.uniform(0, 255, (16, 30))
    left = np.roll(right, 2, axis=1)
    vol = census.integer_volume(left, right, 6, window=window)
    generic = cost_volume(left, right, 6, "census", census_window=window)  # (D, H, W) float32
    assert vol.dtype == np.uint8 and np.array_equal(vol.transpose(2, 0, 1).astype(np.float32), generic)


def test_sgm_fast_census_path_equals_the_generic_one(rng):
    from stereomatch.methods import semiglobal, sgm
    from stereomatch.registry import bind_cost

    right = rng.uniform(0, 255, (16, 30))
    left = np.roll(right, 2, axis=1)
    cost = bind_cost("census", {"census_window": (5, 5)})
    levels, _ = sgm.quantisation(cost, 32.0, 16)
    fast = semiglobal.quantised_volume(left, right, 6, cost, 1, levels)
    slow = semiglobal.quantised_volume(left, right, 6, cost, 1, levels, fast=False)
    assert fast[1] == slow[1] and np.array_equal(fast[0], slow[0])


def test_adcensus_by_hand(rng):
    """AD-Census = (1 - exp(-AD/10)) + (1 - exp(-Hamming/30)), on views whose AD and Hamming
    distance are known without computing a census: a copy, a biased copy, an inverted copy."""
    from stereomatch.costs import cost_volume

    img = rng.permutation(40 * 60).reshape(40, 60).astype(np.float64) / (40 * 60) * 200 + 20  # no ties
    c = cost_volume(img, img, 1, "adcensus")[0]
    np.testing.assert_allclose(c, 0.0, atol=1e-6)  # identical: AD 0, Hamming 0
    c = cost_volume(img + 20, img, 1, "adcensus")[0]
    np.testing.assert_allclose(c, 1 - np.exp(-2.0), rtol=1e-5)  # a bias: AD 20, census unchanged
    c = cost_volume(255 - img, img, 1, "adcensus")[0]
    bits = 9 * 7 - 1  # every comparison flips in the inverted view
    want = (1 - np.exp(-np.abs(255 - 2 * img) / 10)) + (1 - np.exp(-bits / 30))
    np.testing.assert_allclose(c[4:-4, 4:-4], want[4:-4, 4:-4], rtol=1e-5)  # away from reflected borders
