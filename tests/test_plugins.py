"""Third-party methods: the example plugin seen through entry points, and a broken plugin."""

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from stereomatch import cli, io, registry

REPO = Path(__file__).resolve().parents[1]
PLUGIN = REPO / "examples" / "plugin"


def _dist_info(root: Path, name: str, entry_points: str) -> None:
    """What `pip install` would leave: a dist-info folder with METADATA and entry_points.txt."""
    info = root / f"{name.replace('-', '_')}-0.1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text(entry_points)


def _entry_points_of(pyproject: Path) -> str:
    """The example's entry points as an installed dist-info lists them (what pip writes)."""
    import tomllib

    groups = tomllib.loads(pyproject.read_text())["project"]["entry-points"]
    return "".join(f"[{g}]\n" + "".join(f"{k} = {v}\n" for k, v in eps.items()) for g, eps in groups.items())


@pytest.fixture
def plugin_path(tmp_path, monkeypatch):
    site = tmp_path / "site"
    _dist_info(site, "stereomatch-rank", _entry_points_of(PLUGIN / "pyproject.toml"))
    monkeypatch.syspath_prepend(str(PLUGIN))
    monkeypatch.syspath_prepend(str(site))
    registry._reload()
    yield os.pathsep.join([str(site), str(PLUGIN)])
    registry._reload()


def test_plugin_is_registered_and_matches(plugin_path):
    import stereomatch

    assert "rank" in stereomatch.METHODS and "rank" not in stereomatch.PAPER_METHODS
    assert registry.accepted_costs("rank") == ("sad", "mse")
    rng = np.random.default_rng(0)
    right = rng.uniform(0, 255, (40, 80))
    left = np.roll(right, 5, axis=1)
    d = stereomatch.match(left * 0.5 + 30, right, method="rank", cost="sad", ndisp=12)
    assert np.mean(d[:, 20:] == 5) > 0.95  # ranks ignore the gain and bias between the views
    with pytest.raises(ValueError, match="options.rank.rank_window=4"):
        stereomatch.match(left, right, method="rank", cost="sad", ndisp=12, rank_window=4)
    with pytest.raises(ValueError, match="does not run with cost 'ncc'"):
        stereomatch.match(left, right, method="rank", cost="ncc", ndisp=12)


def test_plugin_through_the_cli(plugin_path, tmp_path, capsys):
    scene = tmp_path / "s"
    assert cli.main(["fetch", "synthetic", "--scene", "slanted", "--dest", str(scene)]) == 0
    assert cli.main(["methods"]) == 0
    listing = capsys.readouterr().out
    assert "\nrank: rank transform" in listing and "\ncost bt: Birchfield-Tomasi" in listing
    assert cli.main(["match", str(scene / "im0.png"), str(scene / "im1.png"), "--method", "bp", "--cost", "bt",
                     "--ndisp", "32", "-o", str(tmp_path / "bt.pfm")]) == 0  # fmt: skip
    out = tmp_path / "d.pfm"
    assert (
        cli.main(
            [
                "match",
                str(scene / "im0.png"),
                str(scene / "im1.png"),
                "--method",
                "rank",
                "--cost",
                "sad",
                "--ndisp",
                "32",
                "--set",
                "rank_window=5",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    from stereomatch import metrics

    assert metrics.evaluate(io.read_pfm(out), io.read_pfm(scene / "disp0.pfm"))["corr"] > 0.8


def test_plugin_cost_by_hand():
    """Birchfield-Tomasi on one row, computed by hand: a half-pixel shift costs nothing."""
    sys.path.insert(0, str(PLUGIN))
    try:
        import stereomatch_bt as bt
    finally:
        sys.path.remove(str(PLUGIN))
    left = np.array([[10.0, 20.0, 30.0, 40.0]])
    right = np.array([[15.0, 25.0, 35.0, 45.0]])  # left shifted by half a pixel
    # intervals over [x - 1/2, x + 1/2]: left x=1 -> [15, 25]; right x=1 -> [20, 30]
    ((_, c0),) = ((d, c.copy()) for d, c in bt.slices(left, right, 1, (1,), None))
    # x=0: |10 - 15| reduced by the half-pixel intervals: left [10, 15] vs 15 -> 0
    np.testing.assert_allclose(c0, [[0, 0, 0, 0]])
    ((_, c1),) = ((d, c.copy()) for d, c in bt.slices(left, right + 20, 1, (1,), None))
    # right + 20 = 35 45 55 65: left 20 (interval [15, 25]) vs right 45 (interval [40, 50]):
    # min(max(0, 20 - 50, 40 - 20), max(0, 45 - 25, 15 - 45)) = 20; x=0: left 10 vs [35, 40] -> 25,
    # right 35 vs left [10, 15] -> 20: 20
    np.testing.assert_allclose(c1, [[20, 20, 20, 20]])


@pytest.mark.parametrize("method", ["bm", "bmdp", "bp", "sgm"])
def test_a_plugin_cost_runs_with_every_method_that_takes_any_cost(plugin_path, method):
    import stereomatch

    assert "bt" in stereomatch.COSTS and "bt" in registry.accepted_costs(method)
    rng = np.random.default_rng(0)
    right = rng.uniform(0, 255, (40, 80))
    left = np.roll(right, 5, axis=1)
    d = stereomatch.match(left, right, method=method, cost="bt", ndisp=12)
    assert np.mean(np.abs(d[5:-5, 20:-5] - 5) < 0.5) > 0.9  # the true disparity is 5 everywhere


def test_plugin_in_a_tiny_pipeline_run(plugin_path, tmp_path):
    cfg = {
        "scenes": [{"dataset": "synthetic", "scene": "slanted"}],
        "methods": ["bm", "rank", "bp", "sgm", "bmdp"],
        "costs": ["sad", "ncc", "bt"],
        "synthetic": {"width": 64, "height": 48, "ndisp": 12},
        "options": {"rank": {"rank_window": 5}},
    }
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    env = dict(os.environ, PYTHONPATH=plugin_path)
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "snakemake",
            "-s",
            str(REPO / "Snakefile"),
            "--directory",
            str(tmp_path),
            "--cores",
            "2",
            "--configfile",
            str(tmp_path / "c.yaml"),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    scores = pd.read_csv(tmp_path / "results/tables/scores.csv")
    # rank runs with the costs it accepts (sad), the others with all three, the plugin cost too
    want = [(m, c) for m in ("bm", "bmdp", "bp", "sgm") for c in ("bt", "ncc", "sad")] + [("rank", "sad")]
    assert sorted(zip(scores["method"], scores["cost"])) == sorted(want)
    assert scores.loc[scores["method"] == "rank", "corr"].iloc[0] > 0.8
    assert (scores.loc[scores["cost"] == "bt", "corr"] > 0.8).all()
    t3 = pd.read_csv(tmp_path / "results/tables/table3.csv")
    assert "RANK" not in set(t3["method"])  # the paper's table keeps the paper's methods


def test_broken_plugin_only_warns(tmp_path, monkeypatch):
    site = tmp_path / "site"
    _dist_info(
        site,
        "stereomatch-broken",
        "[stereomatch.methods]\nbroken = stereomatch_broken_mod:SPEC\n"
        "[stereomatch.costs]\nbad = stereomatch_broken_mod:COST\n",
    )
    (site / "stereomatch_broken_mod.py").write_text("raise ImportError('needs a library that is not installed')\n")
    monkeypatch.syspath_prepend(str(site))
    registry._reload()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            methods, costs = registry.METHODS, registry.COSTS
        msgs = [str(w.message) for w in caught]
        assert any("'broken' from package 'stereomatch-broken'" in m and "not installed" in m for m in msgs), msgs
        assert all("\n" not in m for m in msgs)
        assert "broken" not in methods and "bad" not in costs and {"bm", "bp"} <= set(methods)
        d = registry.match(np.zeros((20, 40)), np.zeros((20, 40)), method="bm", cost="sad", ndisp=4)
        assert d.shape == (20, 40)
    finally:
        registry._reload()


def test_plugin_cannot_take_a_builtin_name(tmp_path, monkeypatch):
    """A plugin registered as `bm` is skipped with one line naming its package; BM stays BM."""
    site = tmp_path / "site"
    _dist_info(site, "stereomatch-impostor", "[stereomatch.methods]\nbm = stereomatch_rank:SPEC\n")
    monkeypatch.syspath_prepend(str(PLUGIN))
    monkeypatch.syspath_prepend(str(site))
    registry._reload()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            spec = registry.method_spec("bm")
        msgs = [str(w.message) for w in caught if "impostor" in str(w.message)]
        assert msgs == ["stereomatch: skipping stereomatch.methods plugin 'bm' from package 'stereomatch-impostor': "
                        "'bm' is a built-in name; choose another"]  # fmt: skip
        assert spec.paper and spec.match.__module__ == "stereomatch.methods.bm"
        assert "bm" in registry.PAPER_METHODS
    finally:
        registry._reload()


def test_plugin_refinement_step_is_registered_and_runs(plugin_path):
    from stereomatch.refinement import MISMATCHED, RefineState, run

    assert "erode" in registry.refinement_specs()
    d = np.full((9, 9), 3.0, np.float32)
    d[4, 4] = np.nan
    state = RefineState.start(d, None, None, None, 8, None)
    run(state, ["erode"], {"erode_width": 1})
    assert np.isnan(state.disp[3:6, 3:6]).all() and np.count_nonzero(np.isnan(state.disp)) == 9
    assert (state.labels[3:6, 3:6] > 0).all() and state.labels[3, 3] == MISMATCHED
    rng = np.random.default_rng(0)
    right = rng.uniform(0, 255, (40, 80))
    left = np.roll(right, 5, axis=1)
    out = registry.match(left, right, method="bm", cost="sad", ndisp=12, refine=["lr_check", "erode", "fill"])
    assert not np.isnan(out).any() and np.mean(out[:, 20:] == 5) > 0.95
    with pytest.raises(ValueError, match="options.bm.erode.width=-1"):
        registry.match(left, right, method="bm", cost="sad", ndisp=12, refine=["erode"], erode_width=-1)


def test_plugin_optimiser_is_exact_on_a_row():
    """The example optimiser's dynamic programme finds each row's minimum energy (brute force)."""
    import itertools

    sys.path.insert(0, str(PLUGIN))
    try:
        from stereomatch_scanline import scanline_dp
    finally:
        sys.path.remove(str(PLUGIN))
    rng = np.random.default_rng(3)
    vol = rng.uniform(0, 1, (3, 2, 5))  # (D, H, W)
    p1, p2 = 0.2, 0.5

    def energy(row, path):
        jumps = [0.0 if a == b else (p1 if abs(a - b) == 1 else p2) for a, b in zip(path, path[1:])]
        return sum(vol[d, row, x] for x, d in enumerate(path)) + sum(jumps)

    got = scanline_dp(vol, p1, p2)
    for row in range(2):
        best = min(energy(row, p) for p in itertools.product(range(3), repeat=5))
        assert energy(row, tuple(got[row])) == pytest.approx(best)


def test_plugin_optimiser_runs_with_cbca_and_the_full_chain(plugin_path):
    """A new optimiser from one module and one entry-point line takes any aggregation step and
    any refinement chain: on the generated occlusion scene CBCA and SGM's chain improve its map,
    and the chain labels the pixels it filled."""
    from helpers import scene

    from stereomatch import match_result, metrics

    assert "scanline" in registry.METHODS
    left, right, gt, nonocc, nd = scene("occlusion")
    plain = match_result(left, right, method="scanline", cost="census", ndisp=nd)
    chain = ["lr_check", "speckle", "vote", "fill", "median"]
    full = match_result(left, right, method="scanline", cost="census", ndisp=nd, aggregation="cbca", refine=chain)
    e_plain, e_full = metrics.evaluate(plain.disparity, gt, nonocc), metrics.evaluate(full.disparity, gt, nonocc)
    assert e_full["bad2_nonocc"] < e_plain["bad2_nonocc"] and e_full["bad2_nonocc"] < 10
    assert e_full["density_all"] == 100 and (full.validity >= 4).any()  # filled pixels say so


def test_plugin_selection_is_registered_and_every_selecting_method_takes_it(plugin_path):
    """The example's sub-pixel fit (one module, one entry-point line): its option is namespaced,
    and methods that select through the shared selection (a streaming winner, a held volume,
    BP's beliefs) all round to its steps."""
    assert "fixedpoint" in registry.selection_specs()
    rng = np.random.default_rng(0)
    right = rng.uniform(0, 255, (30, 60))
    left = np.roll(right, 4, axis=1) + rng.normal(0, 6, right.shape)
    for method, cost in (("bm", "sad"), ("sgm", "census"), ("bp", "sad")):
        opts = {"subpixel": True, "selection": "fixedpoint", "fixedpoint.steps": 4}
        out = registry.match(left, right, method=method, cost=cost, ndisp=10, refine=[], **opts)
        ok = ~np.isnan(out)
        assert np.array_equal(out[ok] * 4, np.rint(out[ok] * 4)), method  # quarter pixels only
        free = registry.match(left, right, method=method, cost=cost, ndisp=10, refine=[], subpixel=True)
        assert np.abs(out - free)[ok].max() <= 0.125 + 1e-6, method  # the parabola's vertex, rounded
    with pytest.raises(ValueError, match="options.bm.fixedpoint.steps=0"):
        registry.match(
            left, right, method="bm", cost="sad", ndisp=10, **{"selection": "fixedpoint", "fixedpoint.steps": 0}
        )
