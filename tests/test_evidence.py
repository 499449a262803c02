"""Paired comparisons on known data: the interval, the verdict, the counts."""

import numpy as np
import pytest

from stereomatch import evidence


def test_a_constant_difference_has_a_point_interval_but_no_verdict_on_three_scenes():
    """Zero spread is no evidence by itself: three wins of three have sign-flip p = 2/8."""
    r = evidence.paired([5.0, 6.0, 7.0], [6.0, 7.0, 8.0])
    assert (r["mean"], r["lo"], r["hi"], r["wins"], r["losses"]) == (-1.0, -1.0, -1.0, 3, 0)
    assert r["p"] == pytest.approx(0.25) and r["verdict"] == "tie"


def test_a_difference_that_changes_sign_is_a_tie():
    rng = np.random.default_rng(3)
    a = rng.normal(10, 3, 16)
    b = a + rng.normal(0, 2, 16) * np.where(np.arange(16) % 2, 1, -1)
    r = evidence.paired(a, b)
    assert r["lo"] < 0 < r["hi"] and r["verdict"] == "tie"
    assert r["wins"] + r["losses"] + r["even"] == 16


def test_a_clear_loss_excludes_zero_and_the_interval_holds_the_mean():
    rng = np.random.default_rng(4)
    b = rng.uniform(5, 15, 12)
    a = b + 3 + rng.normal(0, 0.5, 12)
    r = evidence.paired(a, b)
    assert r["verdict"] == "worse" and 0 < r["lo"] < r["mean"] < r["hi"]
    assert r == evidence.paired(a, b)  # a fixed seed: the same interval every run


def test_summary_and_markdown_name_the_scenes():
    recs = [dict(label=who, scene=s, bad2=b, corr=0.9, density=100.0, seconds=0.1)
            for who, off in (("ours", 0.0), ("peer", 1.0))
            for s, b in (("x/A", 3.0 + off), ("x/B", 5.0 + off))]  # fmt: skip
    rows = evidence.summary(recs)
    assert [r["label"] for r in rows] == ["ours", "peer"] and rows[0]["bad2"] == pytest.approx(4.0)
    md = evidence.results_markdown(dict(name="s", description="d", tune=["y/C"], test=["x/A", "x/B"]), recs,
                                   ["ours"], ["peer"])  # fmt: skip
    assert "Tested on (2): x/A, x/B" in md
    assert "| ours | peer | -1.00 | [-1.00, -1.00] | 2 | 0.5000 | 0.5000 | 2 / 0 | tie |" in md
    assert "smallest possible p is 2 / 2^k" in md  # the rule is stated under the table


def test_five_wins_of_five_scenes_is_a_tie():
    """The issue's case: 5 / 5 wins, large differences, 5 scenes: exact sign-flip p = 2/32."""
    rng = np.random.default_rng(0)
    b = rng.uniform(5, 15, 5)
    r = evidence.paired(b - rng.uniform(2, 4, 5), b)
    assert r["wins"] == 5 and r["hi"] < 0
    assert r["p"] == pytest.approx(0.0625) and r["verdict"] == "tie"
    six = evidence.paired(np.r_[b, 9.0] - 3, np.r_[b, 9.0])  # six of six: p = 2/64 < 5 %
    assert six["p"] == pytest.approx(2 / 64) and six["verdict"] == "better"


def test_sign_flip_is_exact_against_brute_force():
    import itertools

    d = np.array([1.5, -0.2, 0.7, 2.0, -1.1, 0.4])
    obs = abs(d.sum())
    brute = np.mean([abs(np.dot(s, d)) >= obs - 1e-12 for s in itertools.product((-1, 1), repeat=d.size)])
    assert evidence.sign_flip(d) == pytest.approx(brute)
    fam = ["a", "a", "b", "b", "c", "c"]  # flipping whole families: 2^3 patterns of the family sums
    sums = np.array([1.3, 2.7, -0.7])
    brute = np.mean([abs(np.dot(s, sums)) >= abs(sums.sum()) - 1e-12 for s in itertools.product((-1, 1), repeat=3)])
    assert evidence.sign_flip(d, fam) == pytest.approx(brute)


def test_family_resampling_widens_the_interval_when_families_are_correlated():
    """Three families of four near-copies each (Baby1..4 style): resampled as independent scenes
    the interval is far too narrow; resampled by family it is honest."""
    rng = np.random.default_rng(1)
    effects = np.array([-3.0, -0.5, 1.0])
    d = np.repeat(effects, 4) + rng.normal(0, 0.05, 12)
    fam = np.repeat(["baby", "cloth", "lamp"], 4)
    scenes = evidence.cluster_interval(d)
    families = evidence.cluster_interval(d, fam)
    assert families[1] - families[0] > 2 * (scenes[1] - scenes[0])
    r = evidence.paired(d, np.zeros(12), clusters=fam)
    assert r["clusters"] == 3 and r["verdict"] == "tie" and r["p"] >= 0.25


def test_holm_adjusts_step_down():
    assert evidence.holm([0.01, 0.04, 0.03, float("nan")])[:3] == pytest.approx([0.03, 0.06, 0.06])
    assert np.isnan(evidence.holm([0.01, float("nan")])[1])


def test_comparisons_cluster_by_family_and_correct_over_the_split():
    recs = []
    for s, (o, p) in {"x/Baby1": (1, 3), "x/Baby2": (1, 3), "x/Baby3": (1, 3), "x/Art": (2, 4), "x/Books": (2, 4),
                      "x/Cloth1": (3, 5)}.items():  # fmt: skip
        recs += [dict(label="ours", scene=s, bad2=o), dict(label="peer", scene=s, bad2=p),
                 dict(label="other", scene=s, bad2=p + 0.1)]  # fmt: skip
    comp = evidence.comparisons(recs, ["ours", "other"], ["peer"])
    assert [c["clusters"] for c in comp] == [4, 4]  # the three Babies are one family
    assert comp[0]["p"] == pytest.approx(2 / 16) and comp[0]["p_adj"] == pytest.approx(min(1, 2 * 2 / 16))


def test_ratio_of_pooled_means_resamples_families_pairs_together():
    # ours is half the reference on every scene: every resample gives 0.5
    ref = [4.0, 6.0, 2.0, 8.0]
    assert evidence.ratio_interval([r / 2 for r in ref], ref, ["a", "a", "b", "c"]) == (0.5, 0.5, 0.5)
    # two families, ratios 0.5 and 1.0 with equal reference sums: a resample takes each family 0,
    # 1 or 2 times, so the bootstrap ratios are 0.5, 0.75 and 1.0 (probabilities 1/4, 1/2, 1/4)
    ratio, lo, hi = evidence.ratio_interval([1.0, 1.0, 4.0], [2.0, 2.0, 4.0], ["x", "x", "y"])
    assert ratio == pytest.approx(0.75) and (lo, hi) == (0.5, 1.0)
    # one family: nothing to resample
    assert evidence.ratio_interval([1.0, 2.0], [2.0, 2.0], ["z", "z"]) == (0.75, 0.75, 0.75)
