"""The figures speak one language: one colour and one order per method and cost, defined once
(figures.method_colours / cost_colours), and a title on every figure."""

from __future__ import annotations

import matplotlib.colors as mcolors
import numpy as np
import pandas as pd
import pytest

from stereomatch import COSTS, METHODS, PAPER_COSTS, PAPER_METHODS, figures


@pytest.fixture
def scores():
    rng = np.random.default_rng(0)
    combos = [(m, c) for m in PAPER_METHODS for c in PAPER_COSTS] + [("sgm", c) for c in (*PAPER_COSTS, "census")]
    rows = [dict(dataset="synthetic", scene=s, method=m, cost=c, corr=rng.uniform(0.3, 0.9),
                 seconds=rng.uniform(0.1, 2)) for s in ("a", "b", "c") for m, c in combos]  # fmt: skip
    return pd.DataFrame(rows)


def _legend_colours(fig) -> dict[str, str]:
    out = {}
    for leg in fig.legends:
        for handle, text in zip(leg.legend_handles, leg.get_texts()):
            colour = handle.get_facecolor() if hasattr(handle, "get_facecolor") else None
            if hasattr(handle, "get_color") and not isinstance(handle.get_color(), str | type(None)):
                colour = handle.get_color()
            elif hasattr(handle, "get_color") and isinstance(handle.get_color(), str):
                colour = handle.get_color()
            if colour is not None and len(np.atleast_2d(colour)):
                out[text.get_text()] = mcolors.to_hex(np.atleast_2d(colour)[0])
    return out


def test_one_colour_per_method_and_cost_in_every_figure(scores):
    want_m = {k: mcolors.to_hex(v) for k, v in figures.method_colours().items()}
    want_c = {k: mcolors.to_hex(v) for k, v in figures.cost_colours().items()}
    assert len(set(want_m.values())) == len(METHODS) and len(set(want_c.values())) == len(COSTS)
    per_image = _legend_colours(figures.accuracy_per_image(scores))
    cats = scores.assign(category=np.where(scores["scene"] == "a", "low", "high"), mean_corr=scores["corr"])
    by_cat = _legend_colours(figures.accuracy_by_category(cats))
    for seen in (per_image, by_cat):
        for label, colour in seen.items():
            assert colour == want_m[label], (label, colour)
    assert {"BM", "SGM"} <= set(per_image) and per_image == {k: v for k, v in by_cat.items() if k in per_image}
    ranges = _legend_colours(figures.correlation_ranges(scores, PAPER_METHODS, PAPER_COSTS))
    assert ranges == {c.upper(): want_c[c.upper()] for c in PAPER_COSTS}


def test_costs_in_the_registry_order_and_a_title_on_every_figure(scores):
    cats = scores.assign(category="low", mean_corr=scores["corr"]).sort_values("cost")  # MSE, NCC, SAD...
    fig = figures.accuracy_by_category(cats)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == [c.upper() for c in COSTS if c in set(scores["cost"])]
    gray = np.zeros((10, 12))
    for fig in (figures.accuracy_per_image(scores), figures.corr_heatmap(scores), figures.runtime_vs_accuracy(scores),
                figures.accuracy_by_category(cats), figures.correlation_ranges(scores, PAPER_METHODS, PAPER_COSTS),
                figures.left_montage([("a", gray)]),
                figures.disparity_grid(gray, gray, {"bm": gray}, gray, "t")):  # fmt: skip
        title = (getattr(fig, "_suptitle", None) and fig._suptitle.get_text()) or fig.axes[0].get_title()
        assert title, fig
