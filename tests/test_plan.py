"""stereomatch plan: maps and time from the resource model, before anything runs."""

import pytest

from stereomatch import cli, plan
from stereomatch.registry import method_spec


def test_estimate_counts_the_accepted_combinations():
    cfg = {"scenes": [{"dataset": "synthetic", "scene": "slanted"}, {"dataset": "synthetic", "scene": "occlusion",
                                                                    "scale": 0.5}],
           "synthetic": {"width": 200, "height": 100, "ndisp": 40}, "methods": ["bm", "gf"],
           "costs": ["sad", "census"]}  # fmt: skip
    est = plan.estimate(cfg, cores=2)
    assert est["per_method"]["bm"]["jobs"] == 4 and est["per_method"]["gf"]["jobs"] == 2  # GF takes no census
    gd = 200 * 100 * 40 / 1e9 + 100 * 50 * 20 / 1e9
    assert est["per_method"]["gf"]["matcher_s"] == pytest.approx(method_spec("gf").seconds_per_gd * gd)
    assert est["wall_s"] == pytest.approx(est["core_s"] / 2) and est["core_s"] > est["matcher_s"] > 0


def test_merge_like_snakemake():
    base = {"scenes": [1, 2], "synthetic": {"width": 1, "height": 2}, "methods": ["bm"]}
    top = {"scenes": [3], "synthetic": {"width": 5}}
    assert plan.merge_configs(base, top) == {"scenes": [3], "synthetic": {"width": 5, "height": 2}, "methods": ["bm"]}


def test_cli_plan(tmp_path, capsys):
    (tmp_path / "c.yaml").write_text("scenes:\n  - {dataset: skimage, scene: Motorcycle}\nmethods: [bp]\n")
    assert cli.main(["plan", "--configfile", str(tmp_path / "c.yaml"), "--base", "none"]) == 0
    out = capsys.readouterr().out
    assert "1 scenes, 3 maps" in out and "| bp | 3 |" in out and "estimated wall time" in out
    (tmp_path / "bad.yaml").write_text("scenes: [\n")
    assert cli.main(["plan", "--configfile", str(tmp_path / "bad.yaml")]) == 2
    assert "bad.yaml: not a readable YAML config" in capsys.readouterr().err


def test_jobs_in_fresh_processes_cost_more():
    cfg = {"scenes": [{"dataset": "synthetic", "scene": "slanted"}], "methods": ["bm", "bp"], "costs": ["sad"]}
    forked, fresh = plan.estimate(cfg), plan.estimate(dict(cfg, worker=False))
    assert fresh["matcher_s"] == forked["matcher_s"]
    extra = 2 * (plan.PROCESS_COSTS["match"] - plan.MATCH_JOB_S) + 2 * (plan.PROCESS_COSTS["score"] - plan.SCORE_JOB_S)
    extra += plan.PROCESS_COSTS["scene"] - plan.SCENE_JOB_S + plan.PROCESS_COSTS["aggregate"] - plan.AGGREGATE_S
    assert fresh["core_s"] - forked["core_s"] == pytest.approx(extra)
