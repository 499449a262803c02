"""The disparity selection's sub-pixel fits (``selection``): exact where their cost model holds,
the same plumbing for every method that selects through :mod:`stereomatch.disparity`."""

from __future__ import annotations

import numpy as np
import pytest

from stereomatch import match
from stereomatch.disparity import subpixel_equiangular, subpixel_parabola, volume_winners
from stereomatch.registry import bind_cost, check_options


def _triples(true, cost):
    d0 = np.rint(true)
    return d0.astype(np.float32), *(cost(d0 + k - true).astype(np.float32) for k in (-1, 0, 1))


def test_equiangular_is_exact_for_a_cost_linear_in_the_distance_and_the_parabola_is_not():
    true = np.array([[3.0, 3.1, 3.25, 3.4, 2.6, 2.75, 2.9]])  # offsets in (-0.5, 0.5)
    disp, lo, best, hi = _triples(true, lambda e: 5.0 + 2.0 * np.abs(e))  # SAD-like V
    np.testing.assert_allclose(subpixel_equiangular(disp, lo, best, hi), true, atol=1e-6)
    err = np.abs(subpixel_parabola(disp, lo, best, hi) - true)
    assert err.max() > 0.05 and err[0, 0] < 1e-6  # pixel locking away from the integers
    disp, lo, best, hi = _triples(true, lambda e: 5.0 + 2.0 * e * e)  # MSE-like: the parabola's case
    np.testing.assert_allclose(subpixel_parabola(disp, lo, best, hi), true, atol=1e-6)


def test_equiangular_keeps_the_integer_where_it_cannot_fit():
    disp = np.array([[0.0, 4.0, 2.0]], np.float32)
    lo = np.array([[np.inf, 3.0, 1.0]], np.float32)  # an end of the range; a flat triple; a maximum
    best = np.array([[1.0, 3.0, 2.0]], np.float32)
    hi = np.array([[2.0, 3.0, 1.0]], np.float32)
    np.testing.assert_array_equal(subpixel_equiangular(disp, lo, best, hi), disp)


@pytest.mark.parametrize("selection, fit", [("parabola", subpixel_parabola), ("equiangular", subpixel_equiangular)])
def test_a_held_volume_method_refines_its_winners_by_the_chosen_fit(selection, fit):
    """sgm's map is the chosen fit applied to the winners of its own sums."""
    from helpers import scene

    from stereomatch.methods import sgm

    left, right, *_ = scene("slanted", w=64, h=40, ndisp=12)
    values = check_options("sgm", {"selection": selection}, cost="sad")
    kw = {k: values[k] for k in ("paths", "P1", "P2", "p1_rel", "p2_rel", "p2_adapt", "p2_gamma", "window")}
    S, _ = sgm.sgm_volume(left, right, cost=bind_cost("sad", values), ndisp=12, **kw)
    best, c_prev, c_best, c_next, _ = volume_winners(S, False)
    want = fit(best, c_prev, c_best, c_next)
    got = match(left, right, method="sgm", cost="sad", ndisp=12, refine=[], selection=selection)
    np.testing.assert_array_equal(got, want)


def test_the_fit_changes_only_the_offsets_of_a_streaming_winner():
    from helpers import scene

    left, right, *_ = scene("slanted", w=64, h=40, ndisp=12)
    kw = dict(method="bm", cost="sad", ndisp=12, subpixel=True)
    a = match(left, right, **kw)
    b = match(left, right, **kw, selection="equiangular")
    winners = match(left, right, **dict(kw, subpixel=False))
    assert not np.array_equal(a, b)
    assert np.abs(a - winners).max() <= 0.5 and np.abs(b - winners).max() <= 0.5  # the same winners, refined


def test_an_unknown_selection_is_refused_naming_the_choices():
    with pytest.raises(ValueError, match="selection"):
        check_options("bm", {"selection": "cubic"}, cost="sad")


def test_a_method_that_selects_its_own_disparities_refuses_another_fit():
    with pytest.raises(ValueError, match="selection='equiangular': method patchmatch selects its own"):
        check_options("patchmatch", {"selection": "equiangular"}, cost="native")
    check_options("patchmatch", {}, cost="native")  # its default is accepted (and unused)
