"""The Snakemake workflow: formatting, lint, dry runs, a real run on a tiny config, partial reruns
(checked by dry-run job counts), bad configs and a failed download."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from loopback import Site

from stereomatch import PAPER_COSTS as COSTS
from stereomatch import PAPER_METHODS

METHODS = PAPER_METHODS  # what a config runs by default

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile")]

TINY = {
    "scenes": [
        {"dataset": "synthetic", "scene": "occlusion"},
        {"dataset": "synthetic", "scene": "lowtexture"},
        {"dataset": "skimage", "scene": "Motorcycle", "scale": 0.25},
    ],
    "synthetic": {"width": 64, "height": 48, "ndisp": 12, "seed": 0},
    "figures": {"grid_scenes": ["synthetic/occlusion"]},
    "middeval3_export": True,
}


def run_smk(workdir: Path, *args: str, config: dict | None = None, check: bool = True):
    cmd = SNAKEMAKE + ["--directory", str(workdir), "--cores", "2"]
    if config is not None:
        (workdir / "tiny.yaml").write_text(yaml.safe_dump(config))
        cmd += ["--configfile", str(workdir / "tiny.yaml")]
    p = subprocess.run(cmd + list(args), capture_output=True, text=True, timeout=900)
    if check and p.returncode:
        raise AssertionError(f"snakemake {' '.join(args)} failed:\n{p.stdout[-3000:]}\n{p.stderr[-5000:]}")
    return p


def job_counts(output: str) -> dict[str, int]:
    """The 'Job stats' table of a dry run, as rule -> count."""
    counts: dict[str, int] = {}
    if "Job stats:" not in output:
        return counts
    block = output.split("Job stats:", 1)[1]
    for line in block.splitlines()[3:]:
        m = re.match(r"^(\S+)\s+(\d+)$", line.strip())
        if not m:
            break
        if m.group(1) != "total":
            counts[m.group(1)] = int(m.group(2))
    return counts


def dry(workdir: Path, *args: str, config: dict | None = None) -> dict[str, int]:
    p = run_smk(workdir, "-n", *args, config=config)
    return job_counts(p.stdout + p.stderr)


def make_workdir(tmp_path_factory, name: str) -> Path:
    wd = tmp_path_factory.mktemp(name)
    # the Snakefile's default configfile, as in a user's checkout
    (wd / "config").mkdir()
    shutil.copy(REPO / "config" / "config.yaml", wd / "config" / "config.yaml")
    return wd


def test_snakefmt_check():
    p = subprocess.run(
        [sys.executable, "-m", "snakefmt", "--check", "Snakefile", "workflow/"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stdout + p.stderr


def test_lint():
    p = subprocess.run(SNAKEMAKE + ["--lint"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and "good condition" in p.stdout + p.stderr, p.stdout + p.stderr


def test_schema_names_no_method_or_cost():
    """Method and cost names come from the registry; the schema file lists none."""
    from stereomatch import METHODS as ALL
    from stereomatch import registry

    text = (REPO / "workflow/schemas/config.schema.yaml").read_text()
    schema = yaml.safe_load(text)
    props = schema["properties"]
    assert "enum" not in props["methods"]["items"] and "enum" not in props["costs"]["items"]
    for name in ALL + registry.COSTS:
        assert not re.search(rf"\b{name}\b", text), name
    from stereomatch import pipeline_config
    from stereomatch.datasets import DATASETS

    assert "enum" not in props["scenes"]["items"]["properties"]["dataset"]  # the library's list, filled in
    filled = pipeline_config.load_schema(REPO / "workflow/schemas/config.schema.yaml")
    assert filled["properties"]["scenes"]["items"]["properties"]["dataset"]["enum"] == list(DATASETS)


def test_dry_run_default_config(tmp_path_factory):
    wd = make_workdir(tmp_path_factory, "default")
    counts = dry(wd)
    assert counts["fetch_scene"] == 8 and sum(v for k, v in counts.items() if k.startswith("score_")) == 8 * 6
    assert all(counts[f"match_{m}"] == 8 * 3 and counts[f"score_{m}"] == 8 for m in METHODS)


def test_dry_run_extended_config(tmp_path_factory):
    wd = make_workdir(tmp_path_factory, "extended")
    counts = dry(wd, "--configfile", str(REPO / "config/extended.yaml"))
    n = 8  # the default config's scenes
    # paper methods x their costs (GF/HOG: no census, no AD-Census), sgm, mgm and crossbased x 5
    # costs, the references x native
    assert counts["match_bm"] == 5 * n and counts["match_gf"] == 3 * n and counts["match_sgm"] == 5 * n
    assert counts["match_mgm"] == 5 * n and counts["match_crossbased"] == 5 * n
    assert counts["match_opencv_sgbm"] == n and counts["match_opencv_bm"] == n
    # one scoring job per scene x method, for all of its costs
    assert sum(v for k, v in counts.items() if k.startswith("score_")) == n * 11


def test_dry_run_paper_config_needs_no_network(tmp_path_factory):
    wd = make_workdir(tmp_path_factory, "paper")
    p = run_smk(wd, "-n", "--configfile", str(REPO / "config" / "paper.yaml"))
    counts = job_counts(p.stdout)
    assert counts["fetch_scene"] == 1 + 23 * 2 + 24  # Tsukuba, 2014 perfect + imperfect, 2021
    assert counts["match_bp"] == (1 + 23 * 2 + 24) * 3
    assert counts["plot_paper_figure"] == 3
    # the paper's figure scenes, from its captions: Fig. 3 SAD uses Tsukuba, Motorcycle, chess3
    jobs = p.stdout.split("rule plot_paper_figure:")[1:]
    fig3 = next(j for j in jobs if "fig3_sad.png" in j)
    for scene in ("middlebury2001/tsukuba", "middlebury2014/Motorcycle-perfect", "middlebury2021/chess3"):
        assert f"resources/scenes/{scene}" in fig3
    fig5 = next(j for j in jobs if "fig5_ncc.png" in j)
    assert "middlebury2021/curule1" in fig5 and "middlebury2014/Pipes-perfect" in fig5


def test_dry_run_middeval3_q_config_offline(tmp_path_factory):
    wd = make_workdir(tmp_path_factory, "mq")
    counts = dry(wd, "--configfile", str(REPO / "config" / "middeval3-q.yaml"))
    assert counts["fetch_scene"] == 15 and counts["score_bp"] == 15 and counts["plot_paper_figure"] == 3


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    wd = make_workdir(tmp_path_factory, "tiny")
    before = dry(wd, "bp", config=TINY)
    run_smk(wd, config=TINY)
    return wd, before


def test_tiny_run_outputs(tiny_run):
    wd, _ = tiny_run
    t3 = pd.read_csv(wd / "results/tables/table3.csv")
    assert list(t3["method"]) == [m.upper() for m in METHODS]
    cells = t3[[f"{c}_{k}" for c in COSTS for k in ("min", "max")]]
    assert cells.notna().all().all() and cells.shape == (6, 6)  # 18 method x cost cells, min and max
    assert ((cells >= -1) & (cells <= 1)).all().all()
    scores = pd.read_csv(wd / "results/tables/scores.csv")
    assert len(scores) == 3 * 18
    for col in (
        "corr",
        "bad2_all",
        "bad2_nonocc",
        "avgerr_all",
        "rms_all",
        "A90_all",
        "density_all",
        "density_nonocc",
        "seconds",
        "max_rss_mb",
        "variant",
    ):
        assert col in scores.columns
    assert scores["corr"].between(-1, 1).all() and scores["bad2_all"].between(0, 100).all()
    assert (scores["density_all"] == 100).all()  # the paper's methods are dense
    assert (scores["seconds"] > 0).all() and (scores["max_rss_mb"] > 0).all()
    # Table 3's cells are the min and max of scores.csv per method x cost
    g = scores.groupby(["method", "cost"])["corr"].agg(["min", "max"])
    for _, r in t3.iterrows():
        for c in COSTS:
            assert r[f"{c}_min"] == pytest.approx(g.loc[(r["method"].lower(), c), "min"], abs=1e-4)
            assert r[f"{c}_max"] == pytest.approx(g.loc[(r["method"].lower(), c), "max"], abs=1e-4)
    # a score row is the metrics of its map, recomputed here from the files
    from stereomatch import io, metrics, tables

    pair = io.read_preprocessed(wd / "resources/preprocessed/synthetic/occlusion.npz")
    disp = io.read_pfm(wd / "results/disparity/synthetic/occlusion/bp-sad.pfm")
    row = scores[(scores["scene"] == "occlusion") & (scores["method"] == "bp") & (scores["cost"] == "sad")].iloc[0]
    ev = metrics.evaluate(disp, pair["gt"], pair["nonocc"])
    assert row["corr"] == pytest.approx(ev["corr"], abs=1e-5) and row["bad2_nonocc"] == pytest.approx(
        ev["bad2_nonocc"], rel=1e-5
    )
    # claims.md carries the verdicts of tables.claims on this scores table
    claims = (wd / "results/claims.md").read_text()
    for verdict in tables.claims(scores):
        assert verdict["claim"] in claims
        word = {True: "**holds**", False: "**does not hold**", None: "**not checked**"}[verdict["holds"]]
        section = claims.split(verdict["claim"], 1)[1].split("## ", 1)[0]
        assert word in section, (verdict, section)
    assert claims.count("**holds**") + claims.count("**does not hold**") + claims.count("**not checked**") == 8
    assert claims.count("*The paper:*") == 8
    import cv2

    for fig in ("accuracy_per_image", "corr_heatmap", "runtime_vs_accuracy"):
        img = cv2.imread(str(wd / f"results/figures/{fig}.png"))
        assert img is not None and img.shape[0] > 200 and img.shape[1] > 300 and img.std() > 10
    for c in COSTS:
        img = cv2.imread(str(wd / f"results/figures/grids/synthetic/occlusion/{c}.png"))
        assert img is not None and img.shape[1] > 400 and img.std() > 10
    md = (wd / "results/tables/table3.md").read_text()
    assert md.startswith("## In the paper's layout") and "| SAD | paper | 0.291 | 0.919 |" in md
    for name in (
        "fig1_left_images",
        "fig3_sad",
        "fig4_mse",
        "fig5_ncc",
        "fig6_correlation_ranges",
        "fig7_accuracy_per_image",
    ):
        img = cv2.imread(str(wd / f"results/figures/paper/{name}.png"))
        assert img is not None and img.shape[0] > 200 and img.std() > 10, name
    import hashlib

    digests: dict[str, str] = {}
    for png in sorted((wd / "results/figures").rglob("*.png")):  # no figure is another's copy
        digest = hashlib.sha256(png.read_bytes()).hexdigest()
        assert digest not in digests, f"{png} duplicates {digests[digest]}"
        digests[digest] = str(png)
    t1 = pd.read_csv(wd / "results/tables/table1.csv").set_index("dataset")
    assert t1.loc["synthetic", "pairs"] == 2 and t1.loc["skimage", "pairs"] == 1
    assert t1.loc["skimage", "resolution"] == "185x125"
    cats = pd.read_csv(wd / "results/tables/categories.csv").set_index("scene")
    assert sorted(cats["category"]) == ["high", "low", "medium"] and cats.loc["lowtexture", "category"] == "low"
    cc = pd.read_csv(wd / "results/tables/categories_corr.csv")
    assert len(cc) == 18 * 3 and cc["n"].eq(1).all()
    rep = (wd / "results/reproduction.md").read_text()
    assert "of 36 values within ±0.05" in rep and rep.count("| BP | ") == 3
    assert "\\begin{tabular}" in (wd / "results/tables/table3.tex").read_text()
    t2 = pd.read_csv(wd / "results/tables/table2.csv")
    assert set(t2["method"]) == {"all", *METHODS}
    assert t2[t2["method"] == "all"]["n"].tolist() == [3 * 6] * 3
    exported = wd / "results/middeval3/occlusion/disp0BP_SAD.pfm"
    np.testing.assert_array_equal(io.read_pfm(exported), disp)
    runtime = json.loads((wd / "results/disparity/synthetic/occlusion/bp-sad.json").read_text())
    assert float((wd / "results/middeval3/occlusion/timeBP_SAD.txt").read_text()) == pytest.approx(
        runtime["seconds"], rel=1e-3
    )
    # the downsized Motorcycle: 741 x 500 at scale 0.25
    moto = scores[scores["scene"] == "Motorcycle"].iloc[0]
    assert (moto["width"], moto["height"], moto["ndisp"]) == (185, 125, 18)


def test_html_report(tiny_run):
    wd, _ = tiny_run
    run_smk(wd, "--report", "report.html", config=TINY)
    html = (wd / "report.html").read_text(errors="replace")
    assert len(html) > 100_000 and "table3" in html and "claims" in html and "reproduction" in html


#: What the probe in the page reports: the results block's place on the first screen, and
#: every image decoded. Run by a real browser after the page has loaded (--dump-dom).
PROBE = """<script>
window.addEventListener("load", () => {
  const view = window.innerHeight, seen = (el) => {
    const r = el.getBoundingClientRect(), st = getComputedStyle(el);
    return r.top >= 0 && r.top < view && r.height > 0 && st.display !== "none" && st.visibility !== "hidden";
  };
  const results = document.getElementById("results");
  const table = results.querySelector("table");
  const out = {first_section: document.querySelector("main > section").id, height: view,
               heading: seen(document.getElementById("table3")), table: seen(table),
               table_text: table.innerText.slice(0, 400),
               images: [...document.images].length,
               broken: [...document.images].filter((i) => !(i.complete && i.naturalWidth > 0)).length};
  const pre = document.createElement("pre"); pre.id = "probe"; pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""


def test_report_opens_on_the_results_in_a_browser(tiny_run, tmp_path):
    """results/report.html (part of every run) rendered by headless Chromium: Table 3 is on the
    first screen, before any click, and every figure decodes."""
    wd, _ = tiny_run
    page = (wd / "results/report.html").read_text()
    assert page.index("id='results'") < page.index("<section>") and "<script" not in page  # static, results first
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        if os.environ.get("STEREOMATCH_REQUIRE_CHROMIUM"):
            raise AssertionError("chromium was installed (.ci/run) but is not on PATH")
        pytest.skip("no chromium on this machine (apt-get install chromium; .ci/run installs it)")
    probe = tmp_path / "report.html"
    probe.write_text(page.replace("</body>", PROBE + "</body>"))
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1280,800"]  # fmt: skip
    p = subprocess.run([chromium, *flags, "--dump-dom", probe.as_uri()], capture_output=True, text=True, timeout=120)
    m = re.search(r'<pre id="probe">(.*?)</pre>', p.stdout, re.S)
    assert m, p.stderr[-2000:]
    import html

    seen = json.loads(html.unescape(m.group(1)))
    assert seen["first_section"] == "results" and seen["heading"] and seen["table"], seen
    assert "BMDP" in seen["table_text"] and "paper" in seen["table_text"], seen
    n_png = len(list((wd / "results/figures").rglob("*.png")))
    assert seen["images"] == n_png and seen["broken"] == 0, (seen, n_png)


def test_target_per_method_runs_only_that_method(tiny_run):
    _, before = tiny_run
    assert before["match_bp"] == 9 and before["score_bp"] == 3
    assert not any(k.startswith(("match_", "score_")) and k not in ("match_bp", "score_bp") for k in before)


def test_nothing_to_do_after_run(tiny_run):
    wd, _ = tiny_run
    assert dry(wd, config=TINY) == {}


def test_forcerun_one_method_reruns_only_it_and_aggregates(tiny_run):
    wd, _ = tiny_run
    counts = dry(wd, "--forcerun", "match_bp", config=TINY)
    assert counts["match_bp"] == 9 and counts["score_bp"] == 3
    assert not any(k.startswith(("match_", "score_")) and k not in ("match_bp", "score_bp") for k in counts)
    assert counts["make_scores_table"] == 1 and counts["make_table3"] == 1
    assert "fetch_scene" not in counts and "preprocess_scene" not in counts


def test_option_change_reruns_only_that_method(tiny_run):
    wd, _ = tiny_run
    cfg = dict(TINY, options={"bp": {"iterations": 2}})
    counts = dry(wd, config=cfg)
    assert counts["match_bp"] == 9
    assert not any(k.startswith("match_") and k != "match_bp" for k in counts)
    assert "fetch_scene" not in counts


def test_adding_a_scene_runs_only_its_jobs(tiny_run):
    wd, _ = tiny_run
    cfg = dict(TINY, scenes=TINY["scenes"] + [{"dataset": "synthetic", "scene": "slanted"}])
    counts = dry(wd, config=cfg)
    assert counts["fetch_scene"] == 1 and counts["preprocess_scene"] == 1
    assert all(counts[f"match_{m}"] == 3 for m in METHODS)
    assert all(counts[f"score_{m}"] == 1 for m in METHODS)


@pytest.mark.parametrize(
    "change, message",
    [
        pytest.param(
            {"methods": ["bm", "nosuch"]}, "config key methods.1 = 'nosuch': not one of ['bm'", id="unknown_method"
        ),
        pytest.param({"costs": ["l7"]}, "config key costs.0 = 'l7'", id="unknown_cost"),
        pytest.param(
            {"options": {"bm": {"window": 4}}}, "config key options.bm.window=4: must be odd int >= 1", id="even_window"
        ),
        pytest.param({"options": {"bp": {"lam": float("inf")}}}, "options.bp.lam=inf", id="infinite_lam"),
        pytest.param(
            {"options": {"bp": {"memory_budget": "1e8"}}}, "options.bp.memory_budget='1e8'", id="yaml_string_number"
        ),
        pytest.param(
            {"options": {"bp": {"window": 1}}, "costs": ["ncc"]}, "options.bp.window=1: cost ncc needs", id="ncc_window"
        ),
        pytest.param(
            {"options": {"gf": {"window": 99}}}, "window=99: window larger than the 64x48 image", id="window_over_image"
        ),
        pytest.param({"figures": {"grid_scenes": ["synthetic/nope"]}}, "figures.grid_scenes", id="grid_scene"),
        pytest.param({"scenes": [{"dataset": "kitti", "scene": "x"}]}, "kitti", id="unknown_dataset"),
        pytest.param({"scale": 0}, "scale", id="zero_scale"),
        pytest.param({"scale": -1}, "scale", id="negative_scale"),
        pytest.param({"scenes": [{"dataset": "synthetic"}]}, "scene", id="missing_key"),
        pytest.param({"scenes": [{"dataset": "middlebury2014", "scene": "Teddy"}]}, "Teddy", id="unknown_scene"),
        pytest.param({"options": {"bm": {"colour": 1}}}, "colour", id="unknown_option"),
        pytest.param({"scenes": [{"dataset": "local", "scene": ".."}]}, "scenes.0.scene = '..'", id="dotdot"),
        pytest.param({"scenes": [{"dataset": "local", "scene": "."}]}, "config key scenes.0.scene = '.'", id="dot"),
        pytest.param({"synthetic": {"width": 64, "height": 48, "ndisp": 100}}, "synthetic.ndisp", id="ndisp_width"),
    ],
)
def test_bad_config_stops_before_any_job(tmp_path_factory, change, message):
    wd = make_workdir(tmp_path_factory, "bad")
    p = run_smk(wd, "-n", config=dict(TINY, **change), check=False)
    out = p.stdout + p.stderr
    assert p.returncode != 0 and message in out, out[-2000:]
    assert "Job stats" not in out


def test_schema_errors_one_line_per_violation(tmp_path_factory):
    wd = make_workdir(tmp_path_factory, "bad2")
    p = run_smk(wd, "-n", config=dict(TINY, scale=-1, methods=["bm", "nosuch"]), check=False)
    out = p.stdout + p.stderr
    lines = [ln for ln in out.splitlines() if ln.startswith("config key ")]
    assert lines == [
        "config key methods.1 = 'nosuch': not one of " + repr(list(__import__("stereomatch").METHODS)),
        "config key scale = -1: -1 is less than or equal to the minimum of 0",
    ], out
    assert len(out.splitlines()) < 12


def test_own_scenes_need_no_grid_setting(tmp_path_factory):
    wd = make_workdir(tmp_path_factory, "own")
    cfg = {"scenes": [{"dataset": "synthetic", "scene": "slanted"}], "synthetic": TINY["synthetic"]}
    counts = dry(wd, config=cfg)
    assert counts["plot_disparity_grid"] == 3  # the first configured scene, one grid per cost


def test_failed_download_fails_its_job_only(tmp_path_factory):
    wd = make_workdir(tmp_path_factory, "download")
    with Site() as site:
        cfg = {
            "scenes": [
                {"dataset": "middlebury2014", "scene": "Piano", "variant": "perfect"},
                {"dataset": "synthetic", "scene": "slanted"},
            ],
            "synthetic": {"width": 64, "height": 48, "ndisp": 12},
            "methods": ["bm"],
            "costs": ["sad"],
            "download": {"base_urls": {"middlebury2014": site.url}, "retries": 0},
            "figures": {"grid_scenes": ["synthetic/slanted"]},
        }
        p = run_smk(wd, "--keep-going", config=cfg, check=False)
    assert p.returncode != 0
    assert (wd / "results/scores/synthetic/slanted/bm-sad.json").exists()
    assert not (wd / "resources/scenes/middlebury2014/Piano-perfect").exists()
    log = (wd / "logs/fetch_scene/middlebury2014/Piano-perfect.log").read_text().strip()
    assert log.count("\n") == 0 and "Piano-perfect.zip: HTTP 404" in log
    # the job's own one-line error reaches the console, not only its log
    assert "fetch_scene middlebury2014/Piano-perfect: " in p.stderr and "HTTP 404" in p.stderr


def test_edited_local_scene_reruns_its_jobs(tmp_path_factory):
    wd = make_workdir(tmp_path_factory, "local")
    from stereomatch import datasets

    src = wd / "my_scenes"
    datasets.fetch("synthetic", "slanted", src / "a", width=48, height=32, ndisp=8)
    cfg = {
        "scenes": [{"dataset": "local", "scene": "a"}],
        "methods": ["bm"],
        "costs": ["sad"],
        "download": {"base_urls": {"local": str(src)}},
    }
    run_smk(wd, config=cfg)
    assert dry(wd, config=cfg) == {}
    from stereomatch import io

    img = io.read_image(src / "a" / "im1.png")
    img[0, 0] = 255 - img[0, 0]
    io.write_png(src / "a" / "im1.png", img)  # the user edits their scene
    counts = dry(wd, config=cfg)
    assert counts["fetch_scene"] == 1 and counts["match_bm"] == 1 and counts["score_bm"] == 1


def test_disparity_range_in_the_config_matches_negative_disparities(tmp_path_factory):
    """A scene whose disparities are -5 .. 2 (a generated pair, its right view moved 5 px):
    with ``disparity_range`` the workflow finds them, as it finds the unmoved pair's 0 .. 7."""
    wd = make_workdir(tmp_path_factory, "range")
    from stereomatch import datasets, io

    src = wd / "my_scenes"
    datasets.fetch("synthetic", "slanted", src / "plain", width=64, height=40, ndisp=8)
    right = io.read_image(src / "plain" / "im1.png")
    right[:, -5:] = right[:, -6:-5]  # the last columns repeat, as the search's own shift repeats them
    io.write_png(src / "plain" / "im1.png", right)
    shutil.copytree(src / "plain", src / "moved")
    io.write_png(src / "moved" / "im1.png", np.concatenate([np.repeat(right[:, :1], 5, axis=1), right[:, :-5]], 1))
    gt = io.read_pfm(src / "plain" / "disp0.pfm")
    io.write_pfm(src / "moved" / "disp0.pfm", gt - 5)  # inf (unknown) stays inf
    cfg = {
        "scenes": [{"dataset": "local", "scene": "plain"}, {"dataset": "local", "scene": "moved",
                                                             "disparity_range": [-5, 2]}],
        "methods": ["bm"],
        "costs": ["sad"],
        "download": {"base_urls": {"local": str(src)}},
    }  # fmt: skip
    run_smk(wd, config=cfg)
    scores = pd.read_csv(wd / "results/tables/scores.csv").set_index("scene")
    assert scores.loc["moved", "ndisp"] == 8
    plain = io.read_pfm(wd / "results/disparity/local/plain/bm-sad.pfm")
    moved = io.read_pfm(wd / "results/disparity/local/moved/bm-sad.pfm")
    assert moved.min() < 0 <= plain.min()
    np.testing.assert_array_equal(moved, plain - 5)  # the same search, 5 px lower
    assert scores.loc["moved", "bad2_nonocc"] == scores.loc["plain", "bad2_nonocc"]
    bad = dict(cfg, scenes=[{"dataset": "local", "scene": "moved", "disparity_range": [2, -5]}])
    p = run_smk(wd, "-n", config=bad, check=False)
    assert p.returncode and "disparity_range: dmin 2 is above dmax -5" in p.stdout + p.stderr
    both = dict(cfg, scenes=[{"dataset": "local", "scene": "moved", "disparity_range": [-5, 2], "ndisp": 8}])
    p = run_smk(wd, "-n", config=both, check=False)
    assert p.returncode and "give ndisp or disparity_range, not both" in p.stdout + p.stderr


def test_truncated_result_is_caught_when_scored(tiny_run):
    wd, _ = tiny_run
    pfm = wd / "results/disparity/synthetic/occlusion/bm-sad.pfm"
    st = pfm.stat()
    good = pfm.read_bytes()
    try:
        pfm.write_bytes(good[: len(good) // 2])
        os.utime(pfm, ns=(st.st_atime_ns, st.st_mtime_ns))
        p = run_smk(
            wd,
            "--forcerun",
            "score_bm",
            "results/scores/synthetic/occlusion/bm-sad.json",
            config=TINY,
            check=False,
        )
        assert p.returncode != 0
        # the console line names the job (rule defined in a loop: its own name, not the loop's last)
        assert "score_bm synthetic/occlusion: results/disparity/synthetic/occlusion/bm-sad.pfm: changed" in p.stderr
        assert "--forcerun match_bm" in p.stderr
    finally:
        pfm.write_bytes(good)
        os.utime(pfm, ns=(st.st_atime_ns, st.st_mtime_ns))


def test_slurm_profile_dry_run(tmp_path_factory):
    wd = make_workdir(tmp_path_factory, "slurm")
    shutil.copytree(REPO / "profiles", wd / "profiles")
    p = run_smk(wd, "-n", "--profile", "profiles/slurm", "bm", config=TINY)
    out = p.stdout + p.stderr
    # the slurm profile, and the workflow's own profiles/default (found beside the Snakefile)
    assert re.search(r"Using profiles? profiles/slurm and workflow specific profile \S*profiles/default", out), out
    assert re.search(r"rule match_bm:(.|\n)*?mem_mb=\d+(.|\n)*?runtime=\d+", out)
    assert job_counts(out)["match_bm"] == 9


def test_worker_and_own_processes_give_identical_results(tmp_path_factory):
    """Jobs forked from the worker and jobs in their own processes (``worker: false``, as on a
    cluster) write the same maps bit for bit and the same scores; the worker is gone after."""
    cfg = {
        "scenes": [{"dataset": "synthetic", "scene": "occlusion"}],
        "synthetic": {"width": 64, "height": 48, "ndisp": 12, "seed": 0},
        "methods": ["bm", "bp", "sgm"],
        "costs": ["sad", "census"],
    }
    runs = {}
    for worker in (True, False):
        wd = make_workdir(tmp_path_factory, f"worker-{worker}")
        run_smk(wd, config=dict(cfg, worker=worker))
        assert (wd / "logs/worker.log").exists() == worker
        runs[worker] = wd
    maps = sorted(p.relative_to(runs[True]) for p in (runs[True] / "results/disparity").rglob("*.pfm"))
    assert len(maps) == 6
    for rel in maps:
        assert (runs[True] / rel).read_bytes() == (runs[False] / rel).read_bytes(), rel
    timing = ("seconds", "job_seconds", "max_rss_mb")
    for p in (runs[True] / "results/scores").rglob("*.json"):
        a = json.loads(p.read_text())
        b = json.loads((runs[False] / p.relative_to(runs[True])).read_text())
        assert {k: v for k, v in a.items() if not k.startswith(timing)} == {
            k: v for k, v in b.items() if not k.startswith(timing)
        }
        assert a["max_rss_mb"] > 50  # the job's own process, not the client's (~10 MB)
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            if b"worker.py\0serve" in (proc / "cmdline").read_bytes():
                assert Path(os.readlink(proc / "cwd")) != runs[True].resolve()
        except OSError:
            pass  # gone meanwhile
