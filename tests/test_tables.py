from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from stereomatch import PAPER_COSTS as COSTS
from stereomatch import PAPER_METHODS as METHODS
from stereomatch import tables


def _scores(corr, seconds=None):
    """One row per (scene, method, cost) from corr(scene, method, cost)."""
    rows = []
    for s in ("a", "b"):
        for m in METHODS:
            for c in COSTS:
                rows.append(
                    dict(
                        dataset="synthetic",
                        scene=s,
                        method=m,
                        cost=c,
                        corr=corr(s, m, c),
                        seconds=(seconds or {}).get(m, 1.0),
                    )
                )
    return pd.DataFrame(rows)


def test_table3_min_max_and_paper_difference():
    df = _scores(lambda s, m, c: 0.9 if s == "a" else 0.5)
    paper = pd.DataFrame([dict(method="BP", cost="SAD", min_corr=0.4, max_corr=0.95)])
    t3 = tables.table3(df, paper)
    bp = t3[t3["method"] == "BP"].iloc[0]
    assert bp["sad_min"] == 0.5 and bp["sad_max"] == 0.9
    assert bp["sad_diff_min"] == pytest.approx(0.1) and bp["sad_diff_max"] == pytest.approx(-0.05)
    assert np.isnan(t3[t3["method"] == "BM"].iloc[0]["sad_paper_min"])
    md = tables.table3_markdown(t3)
    assert "| BP | 0.500 | 0.900 | 0.400 | 0.950 | 0.100 | -0.050 |" in md
    detail = md.split("## Per cost")[1]
    assert detail.count("\n| ") == 1 + 6  # header and six methods


def test_claims_known_answers():
    rank = {"sad": 0.03, "ncc": 0.02, "mse": 0.01}
    df = _scores(
        lambda s, m, c: (0.96 if m == "bp" else 0.8) + rank[c] - (0.2 if s == "b" else 0),
        seconds={"bp": 1.0, "hog": 5.0, "gf": 3.0},
    )
    res = [c["holds"] for c in tables.claims(df)]
    assert res[0] is True  # BP best for every cost
    assert res[1] is True  # SAD >= NCC >= MSE
    assert res[2] is False  # NCC is not below MSE here
    assert res[3] is True  # spread 0.2
    assert res[4] is True  # 0.99 >= 0.95
    assert res[5] is None  # no Motorcycle scene
    assert res[6] is False  # BMDP == BM here
    assert res[7] is True  # HOG 5x, GF 3x BP
    df2 = _scores(lambda s, m, c: 0.5 + {"sad": 0.03, "ncc": 0.0, "mse": 0.01}[c],
                  seconds={"bp": 1.0, "hog": 1.5, "gf": 3.0})  # fmt: skip
    res2 = [c["holds"] for c in tables.claims(df2)]
    assert res2[1] is False and res2[2] is True and res2[3] is False and res2[4] is False and res2[7] is False
    md = tables.claims_markdown(tables.claims(df2), len(df2), ["synthetic/a", "synthetic/b"])
    assert md.count("## ") == 8 and md.count("*The paper:*") == 8


def test_table2_values_on_a_hand_made_table():
    # corr = 0.1 * (method index) + 0.01 * (cost index) + (0.2 on scene b)
    mi = {m: i for i, m in enumerate(METHODS)}
    ci = {c: i for i, c in enumerate(COSTS)}
    df = _scores(lambda s, m, c: 0.1 * mi[m] + 0.01 * ci[c] + (0.2 if s == "b" else 0.0))
    t2 = tables.table2(df).set_index(["method", "cost"])
    assert len(t2) == 3 + 18
    assert list(t2.loc["all"].index) == list(COSTS)
    # overall per cost: 6 methods x 2 scenes = 12 maps
    sad = t2.loc[("all", "sad")]
    assert sad["n"] == 12 and sad["min"] == pytest.approx(0.0) and sad["max"] == pytest.approx(0.7)
    assert sad["mean"] == pytest.approx(np.mean([0.1 * i + b for i in range(6) for b in (0, 0.2)]))
    bp_ncc = t2.loc[("bp", "ncc")]
    assert bp_ncc["n"] == 2 and bp_ncc["min"] == pytest.approx(0.22) and bp_ncc["max"] == pytest.approx(0.42)
    assert bp_ncc["median"] == pytest.approx(0.32)


def test_references_and_extensions_stay_out_of_table3_and_claims():
    base = _scores(lambda s, m, c: 0.6 + 0.1 * (m == "bp"))
    extra = pd.DataFrame(
        [dict(dataset="synthetic", scene=s, method=m, cost=c, corr=0.99, seconds=0.01)
         for s in ("a", "b") for m, c in (("sgm", "census"), ("opencv_sgbm", "native"), ("bp", "census"))]
    )  # fmt: skip
    both = pd.concat([base, extra], ignore_index=True)
    pd.testing.assert_frame_equal(tables.table3(both), tables.table3(base))
    assert tables.claims(both) == tables.claims(base)


PAPER_CSV = Path(__file__).resolve().parents[1] / "workflow" / "data" / "paper_table3.csv"


def test_published_table3_values_land_in_their_cells():
    paper = tables.read_paper_table3(PAPER_CSV)
    assert len(paper) == 18 and paper[["min_corr", "max_corr"]].notna().all().all()  # 36 numbers
    t3 = tables.table3(_scores(lambda s, m, c: 0.5), paper).set_index("method")
    assert t3.loc["BP", "sad_paper_max"] == 0.964 and t3.loc["BP", "sad_paper_min"] == 0.347
    assert t3.loc["DWAC", "mse_paper_min"] == 0.043 and t3.loc["HOG", "ncc_paper_max"] == 0.91
    assert t3.loc["GF", "mse_paper_max"] == 0.854 and t3.loc["BMDP", "ncc_paper_min"] == 0.156
    assert t3.loc["BM", "sad_diff_max"] == pytest.approx(0.5 - 0.919)


def test_paper_layout_table_ours_above_the_papers():
    mi = {m: i for i, m in enumerate(METHODS)}
    df = _scores(lambda s, m, c: 0.1 * mi[m] + (0.05 if s == "b" else 0.0))
    t3 = tables.table3(df, tables.read_paper_table3(PAPER_CSV))
    md = tables.table3_markdown(t3)
    rows = [ln for ln in md.splitlines() if ln.startswith("| MSE") or ln.startswith("| NCC") or ln.startswith("| SAD")]
    expect = [[f"| {c}", who] for c in ("MSE", "NCC", "SAD") for who in ("ours", "paper")]
    assert [r.split(" | ")[0:2] for r in rows] == expect
    mse_ours = rows[0].strip("| ").split(" | ")[2:]
    assert mse_ours[:4] == ["0.000", "0.050", "0.100", "0.150"]  # BM min, max, BMDP min, max
    sad_paper = rows[5].strip("| ").split(" | ")[2:]
    assert sad_paper[4:6] == ["0.347", "0.964"]  # BP min, max
    tex = tables.table3_latex(t3)
    assert "SAD & ours" in tex and " & paper & 0.291 & 0.919" in tex


def test_scorecard_counts_values_within_tolerance():
    paper = tables.read_paper_table3(PAPER_CSV)
    # ours = the paper's + 0.03 on every max, + 0.2 on every min: 18 of 36 within 0.05
    df = []
    for _, r in paper.iterrows():
        for s, v in (("a", r["min_corr"] + 0.2), ("b", r["max_corr"] + 0.03)):
            df.append(dict(dataset="synthetic", scene=s, method=r["method"].lower(), cost=r["cost"].lower(), corr=v,
                           seconds=1.0, width=64, height=48, ndisp=12))  # fmt: skip
    df = pd.DataFrame(df)
    t3 = tables.table3(df, paper)
    card = tables.scorecard(t3)
    assert card["ok_max"].all() and not card["ok_min"].any()
    md = tables.reproduction_markdown(t3, tables.claims(df), df)
    assert "**18 of 36 values within ±0.05**" in md and "## What differs between this run and the paper" in md


def test_claims_cite_the_paper():
    res = tables.claims(_scores(lambda s, m, c: 0.7))
    assert len(res) == len(tables.CLAIMS) == 8
    assert all(r["source"] for r in res)
    assert res[5]["holds"] is None  # no Motorcycle scene


def test_dwac_motorcycle_claim():
    df = _scores(lambda s, m, c: 0.9 if m == "dwac" else 0.8)
    df.loc[df["scene"] == "a", "scene"] = "Motorcycle"
    res = tables.claims(df)
    assert res[5]["holds"] is True and "Motorcycle: DWAC 0.900" in res[5]["evidence"]


def test_a_map_without_corr_is_left_out_of_every_aggregate_and_said_so():
    """One NaN corr (a constant map) must not become BP's best map, nor a Table 3 extreme."""
    base = _scores(lambda s, m, c: 0.9 if (m, s) == ("bp", "a") else 0.6)
    df = base.copy()
    extra = df[(df["method"] == "bp") & (df["cost"] == "sad") & (df["scene"] == "a")].assign(scene="c", corr=np.nan)
    df = pd.concat([df, extra], ignore_index=True)
    checked = tables.claims(df)
    assert checked[4]["evidence"].startswith("BP best corr 0.900")  # not nan
    assert [c["holds"] for c in checked] == [c["holds"] for c in tables.claims(base)]
    t3 = tables.table3(df)
    assert t3[t3["method"] == "BP"].iloc[0]["sad_max"] == 0.9
    assert t3.attrs["left_out"] == ["synthetic/c bp-sad"]
    note = "1 map(s) without a corr"
    assert note in tables.table3_markdown(t3)
    assert note in tables.claims_markdown(checked, len(df), ["synthetic/a"])
    assert note in tables.reproduction_markdown(t3, checked, df.assign(width=8, height=8, ndisp=4))
    t2 = tables.table2(df).set_index(["method", "cost"])
    assert t2.loc[("bp", "sad"), "n"] == 2 and t2.loc[("bp", "sad"), "max"] == 0.9


def test_scorecard_states_options_that_differ_from_the_defaults():
    df = _scores(lambda s, m, c: 0.8).assign(width=8, height=8, ndisp=4)
    t3 = tables.table3(df)
    md = tables.reproduction_markdown(t3, tables.claims(df), df, options={"bm-sad": {"lr_threshold": 0.0}})
    assert "* bm-sad: lr_threshold = 0.0" in md
    assert "library defaults (`stereomatch methods`)" in tables.reproduction_markdown(t3, tables.claims(df), df)


def test_changed_options_compares_with_the_defaults_per_cost():
    from stereomatch import pipeline_config

    cfg = {"methods": ["bm"], "costs": ["sad", "ncc"], "defaults": "tuned", "options": {"bm": {"lr_threshold": 0.0}}}
    # reported by the options' names (lr_threshold, the 0.3 spelling, is lr_check.threshold)
    assert pipeline_config.changed_options(cfg) == {"bm-sad": {"lr_check.threshold": 0.0},
                                                    "bm-ncc": {"lr_check.threshold": 0.0}}  # fmt: skip
    cfg["options"] = {}
    assert pipeline_config.changed_options(cfg) == {}
