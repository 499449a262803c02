"""Cross-based cost aggregation: the crosses against a brute-force flood, the aggregation against
the region listed pixel by pixel, and the step through every method."""

import numpy as np
import pytest

from stereomatch import match
from stereomatch.aggregation.cbca import aggregate_reference, aggregate_slice, arms, arms_reference
from stereomatch.registry import bind_cost, check_options


def _flood_arms(img, tau, limit):
    """Brute force: from every pixel, step outwards in each of the four directions while the
    pixel stepped onto is inside the image, within ``limit`` and closer than ``tau`` in every
    channel to the start."""
    img = img[None] if img.ndim == 2 else img
    _, h, w = img.shape
    out = np.zeros((4, h, w), int)
    for y in range(h):
        for x in range(w):
            for a, (dy, dx) in enumerate(((0, -1), (0, 1), (-1, 0), (1, 0))):
                n = 0
                while n < limit:
                    qy, qx = y + (n + 1) * dy, x + (n + 1) * dx
                    if not (0 <= qy < h and 0 <= qx < w):
                        break
                    if max(abs(float(img[c, qy, qx]) - float(img[c, y, x])) for c in range(img.shape[0])) >= tau:
                        break
                    n += 1
                out[a, y, x] = n
    return out


@pytest.mark.parametrize("channels", [1, 3])
def test_crosses_match_a_brute_force_flood(channels):
    rng = np.random.default_rng(channels)
    img = rng.integers(0, 6, (channels, 12, 15)).astype(np.float32) * 10  # flat patches and edges
    img = img[0] if channels == 1 else img
    for tau, limit in ((15.0, 4), (25.0, 17), (5.0, 1)):
        expected = _flood_arms(img, tau, limit)
        np.testing.assert_array_equal(arms(img, tau, limit), expected)
        np.testing.assert_array_equal(arms_reference(img, tau, limit), expected)


def test_aggregation_matches_the_region_listed_pixel_by_pixel():
    rng = np.random.default_rng(7)
    left = rng.integers(0, 4, (11, 13)).astype(np.float32) * 30
    right = rng.integers(0, 4, (11, 13)).astype(np.float32) * 30
    al, ar = arms(left, 40.0, 4), arms(right, 40.0, 4)
    c = rng.uniform(0, 1, (11, 13)).astype(np.float32)
    for d in (0, 3):
        for iterations in (1, 2, 3):
            np.testing.assert_allclose(aggregate_slice(c, al, ar, d, iterations),
                                       aggregate_reference(c, al, ar, d, iterations), rtol=1e-6, atol=1e-6)  # fmt: skip


def test_aggregation_stays_inside_a_colour_edge():
    img = np.zeros((10, 20), np.float32)
    img[:, 10:] = 200
    c = np.where(img > 0, 0.0, 1.0).astype(np.float32)
    a = arms(img, 20.0, 17)
    out = aggregate_slice(c, a, a, 0, 2)
    np.testing.assert_array_equal(out, c)  # no support crosses the edge
    flat = np.full((10, 20), 0.25, np.float32)
    np.testing.assert_allclose(aggregate_slice(flat, a, a, 4, 3), flat, rtol=1e-6)


def test_any_method_takes_the_step():
    rng = np.random.default_rng(0)
    right = rng.uniform(0, 255, (40, 60))
    left = np.roll(right, 4, axis=1)
    for method, cost in (("bm", "sad"), ("sgm", "census"), ("bp", "ncc"), ("bmdp", "mse")):
        d = match(left, right, method=method, cost=cost, ndisp=8, aggregation="cbca")
        assert np.median(d[:, 10:]) == pytest.approx(4, abs=0.5), method
    bound = bind_cost("census", check_options("sgm", {"aggregation": "cbca"}))
    assert bound.aggregation.spec.name == "cbca" and not bound.integer


@pytest.mark.parametrize(
    "opts, message",
    [
        ({"aggregation": "cbca", "cbca_arm": 0}, "options.sgm.cbca.arm=0: must be int >= 1"),
        ({"aggregation": "cbca", "cbca_arm": -3}, "options.sgm.cbca.arm=-3"),
        ({"aggregation": "cbca", "cbca_arm": 80}, "options.sgm.cbca.arm=80: arm longer than the 40x30 image"),
        ({"aggregation": "cbca", "cbca_intensity": 0.0}, "options.sgm.cbca.intensity=0.0"),
        ({"aggregation": "boxes"}, "options.sgm.aggregation='boxes'"),
        ({"adcensus_lambda_ad": 0.0}, "options.sgm.adcensus.lambda_ad=0.0"),
        ({"adcensus_lambda_census": -1.0}, "options.sgm.adcensus.lambda_census=-1.0"),
    ],
)
def test_bad_aggregation_options_name_the_option(opts, message):
    img = np.random.default_rng(0).uniform(0, 255, (30, 40))
    with pytest.raises(ValueError, match=message):
        match(img, img, method="sgm", cost="adcensus", ndisp=4, **opts)


def test_cross_based_local_stereo_keeps_weak_texture_apart_from_edges():
    """On the generated low-texture scene, crosses that stop at colour edges and grow long
    inside flat regions do far better than BM's square window of the same cost."""
    from helpers import scores

    _, bm = scores("lowtexture", "bm", "census")
    _, cross = scores("lowtexture", "crossbased", "census")
    assert cross["bad1_nonocc"] < 1 < 10 < bm["bad1_nonocc"]
    _, slanted = scores("slanted", "crossbased", "census")
    assert slanted["bad1_nonocc"] < 3 and slanted["density_all"] == 100
    assert check_options("crossbased", {})["aggregation"] == "cbca"


def test_the_budget_check_counts_the_aggregation_step():
    img = np.random.default_rng(0).uniform(0, 255, (30, 40))
    from stereomatch.methods.sgm import memory_needed

    volume = memory_needed(30, 40, 4, 4)
    match(img, img, method="sgm", cost="census", ndisp=4, memory_budget=volume + 10)
    with pytest.raises(MemoryError, match="sgm on 40x30 with ndisp 4 needs"):
        match(img, img, method="sgm", cost="census", ndisp=4, memory_budget=volume + 10, aggregation="cbca")


def test_winners_of_both_views_from_one_stream_follow_the_definition(rng):
    """The right view's winner is argmin_d C_d(r + d) (ties to the smaller d, no candidate past
    the image), with the parabola through its own neighbours; the left one is winner_take_all's."""
    from stereomatch.disparity import subpixel_parabola, winner_take_all, winners_both_views

    vol = rng.integers(0, 5, (7, 6, 11)).astype(np.float32) + (rng.random((7, 6, 11)) > 0.5).astype(np.float32) * 0.5
    for sub in (False, True):
        left, right = winners_both_views(((d, vol[d]) for d in range(7)), (6, 11), subpixel=sub)
        np.testing.assert_array_equal(left, winner_take_all(((d, vol[d]) for d in range(7)), (6, 11), subpixel=sub))
        cand = np.full((7, 6, 11), np.inf, np.float32)  # cand[d, y, r] = C_d(y, r + d)
        for d in range(7):
            cand[d, :, : 11 - d] = vol[d, :, d:]
        arg = cand.argmin(0)  # numpy's argmin: the first of equal minima
        if not sub:
            np.testing.assert_array_equal(right, arg)
            continue
        ys, rs = np.indices(arg.shape)
        lo = np.where(arg > 0, cand[np.maximum(arg - 1, 0), ys, rs], np.inf)
        hi = np.where(arg < 6, cand[np.minimum(arg + 1, 6), ys, rs], np.inf)
        np.testing.assert_array_equal(right, subpixel_parabola(arg, lo, cand.min(0), hi))


def test_cross_based_right_map_from_one_pass_is_the_mirrored_runs_up_to_the_borders():
    """CBCA's crosses bound both views alike, so the right map taken from the left view's
    slices is the mirrored pair's own map away from the borders (not quite at them: x - d < 0
    clamps differently); a guided filter's (left-guided) is not, and is still run mirrored."""
    from helpers import scene

    from stereomatch.methods.pixel_aggregated import match_pixel_aggregated, match_pixel_aggregated_both

    left, right, *_, nd = scene("occlusion", w=80, h=40, ndisp=12)
    cost = bind_cost("census", {"aggregation": "cbca"})
    kw = dict(cost=cost, ndisp=nd, window=None, subpixel=True)
    one, right_map = match_pixel_aggregated_both(left, right, **kw)
    np.testing.assert_array_equal(one, match_pixel_aggregated(left, right, **kw))
    mirrored = np.fliplr(match_pixel_aggregated(np.fliplr(right).copy(), np.fliplr(left).copy(), **kw))
    inner = (slice(None), slice(nd, -nd))
    assert np.mean(np.abs(right_map[inner] - mirrored[inner]) < 1e-3) > 0.99
    guided = bind_cost("census", {"aggregation": "guided"})
    assert match_pixel_aggregated_both(left, right, **{**kw, "cost": guided})[1] is None


def _running_sums_reference(c, al, ar, d, iterations):
    """The aggregation as differences of float64 running sums from row 0 and column 0
    (``np.cumsum`` adds in order), the float32 result of each pass fed to the next: what the
    staged kernels must give bit for bit."""
    h, w = c.shape
    xs, ys = np.arange(w), np.arange(h)[:, None]
    comb = np.minimum(al, ar[:, :, np.maximum(xs - d, 0)]).astype(np.int64)
    left, right, up, down = comb

    def along_rows(v):
        run = np.concatenate([np.zeros((h, 1)), np.cumsum(v, axis=1)], axis=1)
        return run[ys, xs + right + 1] - run[ys, xs - left]

    def down_columns(v):
        run = np.concatenate([np.zeros((1, w)), np.cumsum(v, axis=0)], axis=0)
        return run[ys + down + 1, xs] - run[ys - up, xs]

    area_h = down_columns((left + right + 1).astype(np.float64))
    area_v = along_rows((up + down + 1).astype(np.float64))
    cur = c.astype(np.float32)
    for i in range(iterations):
        v = cur.astype(np.float64)
        if i % 2 == 0:
            cur = (down_columns(along_rows(v)) / area_h).astype(np.float32)
        else:
            cur = (along_rows(down_columns(v)) / area_v).astype(np.float32)
    return cur


@pytest.mark.parametrize("shape, limit", [((37, 150), 9), ((9, 70), 17), ((120, 40), 40)])
def test_staged_aggregation_equals_the_running_sums_bit_for_bit(shape, limit):
    """Fractional costs (the rounding shows), arms to the image's borders (a ring as deep as the
    image), uint8 arms and the int16 arms as they come, bands of several widths."""
    rng = np.random.default_rng(limit)
    left = rng.integers(0, 3, shape).astype(np.float32) * 10
    right = rng.integers(0, 3, shape).astype(np.float32) * 10
    al, ar = arms(left, 25.0, limit), arms(right, 25.0, limit)
    c = rng.uniform(0, 7, shape).astype(np.float32)
    for d in (0, 5):
        for iterations in (1, 2, 3, 4):
            expected = _running_sums_reference(c, al, ar, d, iterations)
            np.testing.assert_array_equal(aggregate_slice(c, al, ar, d, iterations), expected)
            from stereomatch.aggregation.cbca import _narrow, _Workspace

            work = _Workspace(al)  # int16 arms kept as they are
            np.testing.assert_array_equal(aggregate_slice(c, al, ar, d, iterations, work), expected)
            assert _narrow(al, ar)[0].dtype == np.uint8
