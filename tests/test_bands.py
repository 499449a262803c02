"""Strips (``bands``): a method matched one horizontal strip at a time, to bound its memory —
the same map as the whole image where the overlap covers the method's reach, near it elsewhere."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import scene

from stereomatch import match, match_result, metrics, registry


def test_strips_cover_every_row_once_and_reach_beyond_by_the_overlap():
    for h, n, o in ((10, 2, 2), (97, 5, 7), (5, 9, 3)):
        rows = registry.band_rows(h, n, o)
        kept = np.concatenate([np.arange(a, b) for _, _, a, b in rows])
        np.testing.assert_array_equal(kept, np.arange(h))
        assert all(lo == max(0, a - o) and hi == min(h, b + o) for lo, hi, a, b in rows)


def test_a_local_method_gives_the_same_map_once_the_overlap_covers_its_window():
    left, right, gt, nonocc, ndisp = scene("occlusion")
    kw = dict(method="bm", cost="sad", ndisp=ndisp, window=21)
    whole = match(left, right, **kw)
    np.testing.assert_array_equal(match(left, right, bands=4, band_overlap=10, **kw), whole)
    assert not np.array_equal(match(left, right, bands=4, band_overlap=3, **kw), whole)  # the window was cut


@pytest.mark.parametrize("method", ["sgm", "mgm", "bp"])
def test_a_global_method_in_strips_stays_within_a_point_of_the_whole(method):
    left, right, gt, nonocc, ndisp = scene("occlusion")
    kw = dict(method=method, cost="census", ndisp=ndisp)
    whole = metrics.evaluate(match(left, right, **kw), gt, nonocc)["bad2_nonocc"]
    strips = metrics.evaluate(match(left, right, bands=3, band_overlap=16, **kw), gt, nonocc)["bad2_nonocc"]
    assert abs(strips - whole) < 1.0


def test_the_right_map_and_the_chain_run_on_the_stitched_maps():
    left, right, gt, nonocc, ndisp = scene("occlusion")
    r = match_result(left, right, method="sgm", cost="census", ndisp=ndisp, bands=3, band_overlap=16,
                     confidence=True)  # fmt: skip
    assert r.right.shape == r.disparity.shape == left.shape and np.isfinite(r.disparity).all()
    mirrored = match_result(left, right, method="bm", cost="sad", ndisp=ndisp, bands=2, refine=["lr_check"])
    assert mirrored.right.shape == left.shape  # bm has no both-maps kernel: the mirrored run, in strips too


def test_strips_bring_the_largest_middeval3_geometry_under_8_gib():
    v1 = registry.check_options("sgm", {}, cost="census")
    v8 = registry.check_options("sgm", {"bands": 8}, cost="census")
    whole = registry.memory_needed("sgm", v1, 2010, 2990, 800)
    eight = registry.memory_needed("sgm", v8, 2010, 2990, 800)
    assert whole > 24 * 2**30 > 8 * 2**30 > eight
    assert registry.seconds_needed("sgm", v8, 2010, 2990, 800) > registry.seconds_needed("sgm", v1, 2010, 2990, 800)


def test_bad_strip_options_are_refused():
    left, right, gt, nonocc, ndisp = scene("occlusion")
    with pytest.raises(ValueError, match="bands=0"):
        match(left, right, method="sgm", cost="census", ndisp=ndisp, bands=0)
