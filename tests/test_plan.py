"""stereomatch plan: maps and time from the resource model, before anything runs."""

import re
from pathlib import Path

import pytest

from stereomatch import cli, pipeline_config, plan
from stereomatch.registry import check_options, memory_needed, method_spec

SCHEMA = Path(__file__).resolve().parents[1] / "workflow" / "schemas" / "config.schema.yaml"


def _checked(cfg):
    pipeline_config.check(cfg, SCHEMA)
    return cfg


def test_estimate_counts_the_accepted_combinations():
    cfg = {"scenes": [{"dataset": "synthetic", "scene": "slanted"}, {"dataset": "synthetic", "scene": "occlusion",
                                                                    "scale": 0.5}],
           "synthetic": {"width": 200, "height": 100, "ndisp": 40}, "methods": ["bm", "gf"],
           "costs": ["sad", "census"]}  # fmt: skip
    est = plan.estimate(_checked(cfg), cores=2)
    assert est["per_method"]["bm"]["jobs"] == 4 and est["per_method"]["gf"]["jobs"] == 2  # GF takes no census
    gd = 200 * 100 * 40 / 1e9 + 100 * 50 * 20 / 1e9
    assert est["per_method"]["gf"]["matcher_s"] == pytest.approx(method_spec("gf").seconds_per_gd * gd)
    assert est["wall_s"] == pytest.approx(est["core_s"] / 2) and est["core_s"] > est["matcher_s"] > 0
    # the largest job's peak: the method's memory model with its steps, plus the interpreter
    v = check_options("bm", pipeline_config.job_options(cfg, "bm", "census"), cost="census")
    assert est["per_method"]["bm"]["peak_bytes"] == memory_needed("bm", v, 100, 200, 40, "census") + plan.PROCESS_BYTES


def test_merge_like_snakemake():
    base = {"scenes": [1, 2], "synthetic": {"width": 1, "height": 2}, "methods": ["bm"]}
    top = {"scenes": [3], "synthetic": {"width": 5}}
    assert plan.merge_configs(base, top) == {"scenes": [3], "synthetic": {"width": 5, "height": 2}, "methods": ["bm"]}


def test_cli_plan(tmp_path, capsys):
    (tmp_path / "c.yaml").write_text("scenes:\n  - {dataset: skimage, scene: Motorcycle}\nmethods: [bp]\n")
    assert cli.main(["plan", "--configfile", str(tmp_path / "c.yaml"), "--base", "none", "--schema", str(SCHEMA)]) == 0
    out = capsys.readouterr().out
    assert "1 scenes, 3 maps" in out and "| bp | 3 |" in out and "estimated wall time" in out
    assert "peak memory of its largest job" in out and re.search(r"\| bp \| 3 \| [^|]+ \| [0-9.]+ MiB \|", out)
    (tmp_path / "bad.yaml").write_text("scenes: [\n")
    assert cli.main(["plan", "--configfile", str(tmp_path / "bad.yaml"), "--schema", str(SCHEMA)]) == 2
    assert "bad.yaml: not a readable YAML config" in capsys.readouterr().err


def test_jobs_in_fresh_processes_cost_more_per_job():
    """A fresh process per job costs more than a fork, by the same amount for each added scene
    (the same jobs again), and the matchers' own time does not change."""

    def est(n, worker):
        scenes = [{"dataset": "synthetic", "scene": s} for s in ("slanted", "occlusion", "lowtexture")[:n]]
        return plan.estimate(_checked({"scenes": scenes, "methods": ["bm", "bp"], "costs": ["sad"], "worker": worker}))

    one, two, three = ({w: est(n, w) for w in (True, False)} for n in (1, 2, 3))
    assert one[False]["matcher_s"] == one[True]["matcher_s"] and one[False]["core_s"] > one[True]["core_s"]
    gap = [d[False]["core_s"] - d[True]["core_s"] for d in (one, two, three)]
    assert gap[0] < gap[1] < gap[2] and gap[2] - gap[1] == pytest.approx(gap[1] - gap[0])


@pytest.mark.parametrize(
    "text, message",
    [
        ("- a\n", "a config is a mapping of keys, not a list"),
        ("scenes: 5\n", "config key scenes = 5: 5 is not of type 'array'"),
        ("methods: []\n", "config key methods: [] should be non-empty"),
        ("scale: 1.0e9\n", "config key scale = '1.0e9': '1.0e9' is not of type 'number'"),
        ("scenes: [{dataset: synthetic, scene: slanted}, {dataset: synthetic, scene: slanted}]\n", "duplicate scene"),
        ("scenes: [{dataset: local, scene: '..'}]\ndownload: {base_urls: {local: /tmp}}\n", "scenes.0.scene = '..'"),
        ("scenes: [{dataset: local, scene: x}]\n", "download.base_urls.local: scene local/x needs it"),
        ("synthetic: {ndisp: 100000}\n", "synthetic.ndisp = 100000: must be below synthetic.width = 240"),
        ("synthetic: {width: 100000, height: 100000}\n", "needs about"),
    ],
    ids=["list", "scenes_int", "no_methods", "yaml_string", "duplicate", "dotdot", "no_base_url", "ndisp", "huge"],
)
def test_cli_plan_validates_like_the_workflow(tmp_path, capsys, text, message):
    (tmp_path / "c.yaml").write_text(text)
    assert cli.main(["plan", "--configfile", str(tmp_path / "c.yaml"), "--schema", str(SCHEMA),
                     "--base", str(SCHEMA.parents[2] / "config" / "config.yaml")]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err, err


@pytest.mark.parametrize(
    "method, opts, message",
    [
        ("sgm", {"aggregation": "cbca", "cbca_arm": 0}, r"options.sgm.cbca.arm=0: must be int >= 1"),
        ("bm", {"aggregation": "cbca", "cbca_arm": 500},
         r"options.bm \(scene synthetic/slanted\).cbca.arm=500: arm longer than the 200x100 image"),
        ("sgm", {"adcensus_lambda_census": 0.0}, r"options.sgm.adcensus.lambda_census=0.0"),
        ("bp", {"refine": ["lr_check", "smoothing"]}, r"options.bp.refine=\['lr_check', 'smoothing'\]: unknown step"),
        ("mgm", {"paths": 16}, r"options.mgm.paths=16"),
    ],
)  # fmt: skip
def test_bad_step_options_stop_the_config_before_any_job(method, opts, message, tmp_path, capsys):
    """The config check (the workflow's and `stereomatch plan`'s) names the option in one line."""
    cfg = {"scenes": [{"dataset": "synthetic", "scene": "slanted"}], "synthetic": {"width": 200, "height": 100,
           "ndisp": 40}, "methods": [method], "costs": ["census"], "options": {method: opts}}  # fmt: skip
    with pytest.raises(ValueError, match=message) as err:
        pipeline_config.check(cfg, SCHEMA)
    assert "\n" not in str(err.value)
    import yaml

    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    assert cli.main(["plan", "--configfile", str(tmp_path / "c.yaml"), "--base", "none", "--schema", str(SCHEMA)]) != 0
    assert re.search(message, capsys.readouterr().err)
