# Config validation, the scene table, wildcard constraints and every target list.
# Method and cost names come from stereomatch's registry (entry points), never from a list here.

import functools
import math
import sys
from pathlib import Path

import numpy as np

from stereomatch import pipeline_config, registry
from stereomatch.datasets import DATASETS, local

METHODS, COSTS = registry.METHODS, registry.COSTS


try:
    SCENES = pipeline_config.check(
        config, Path(workflow.basedir) / "workflow" / "schemas" / "config.schema.yaml"
    )
except ValueError as _invalid:  # every problem, one line each, and no traceback
    print(_invalid, file=sys.stderr)
    sys.exit(1)
# The paper's published Table 3 (a fact file shipped with the workflow, not a result).
PAPER_TABLE3 = str(Path(workflow.basedir) / "workflow" / "data" / "paper_table3.csv")


def job_options(method, cost):
    """Options of a match job: the defaults preset's for (method, cost), then the config's."""
    return pipeline_config.job_options(config, method, cost)


wildcard_constraints:
    dataset="|".join(sorted(DATASETS)),
    scene="[A-Za-z0-9_][A-Za-z0-9_.-]*",
    cost="|".join(COSTS),
    method="|".join(METHODS),


# ----------------------------------------------------------------------------------------------
# per-scene helpers
# ----------------------------------------------------------------------------------------------
def scene_entry(wildcards):
    return SCENES[f"{wildcards.dataset}/{wildcards.scene}"]


def fetch_params(wildcards):
    """Keyword arguments of stereomatch.datasets.fetch for one scene."""
    e = scene_entry(wildcards)
    dl, syn = config["download"], config["synthetic"]
    kwargs = dict(
        retries=dl["retries"],
        timeout=dl["timeout"],
        checksums=dl["checksums"],
        base_url=dl["base_urls"].get(e["dataset"]),
    )
    for key in (
        "variant",
        "view",
        "resolution",
        "size",
        "illumination",
        "exposure",
        "gt_divisor",
    ):
        if key in e:
            kwargs[key] = e[key]
    if e["dataset"] == "synthetic":
        kwargs.update(
            width=syn["width"],
            height=syn["height"],
            ndisp=syn["ndisp"],
            seed=syn["seed"],
        )
    return dict(dataset=e["dataset"], scene=e["scene"], kwargs=kwargs)


def scene_scale(wildcards):
    return scene_entry(wildcards)["scale"]


def scene_ndisp(wildcards):
    return scene_entry(wildcards).get("ndisp")


def scene_disparity_range(wildcards):
    return scene_entry(wildcards).get("disparity_range")


def scene_variant(wildcards):
    e = scene_entry(wildcards)
    return e.get("variant", "") if e["dataset"] == "middlebury2014" else ""


def method_params(method):
    """Options of ``method`` per cost: the ``defaults`` preset's, then the config's (which win);
    the library fills in the rest. A function of the wildcards, so a change reruns only the
    jobs whose options changed."""

    def params(wildcards):
        return job_options(method, wildcards.cost)

    return params


# ----------------------------------------------------------------------------------------------
# resources, from the working size H x W x ndisp
# ----------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=None)
def _pair_size(path, mtime_ns, size):
    with np.load(path) as z:
        h, w = z["left"].shape
        return h, w, int(z["ndisp"])


def _working_size(wildcards, pair=None):
    # Snakemake re-evaluates resources of every ready job in every scheduling round: read each
    # preprocessed pair once (per content version), not once per round.
    if pair is not None and Path(pair).exists():
        st = Path(pair).stat()
        return _pair_size(str(pair), st.st_mtime_ns, st.st_size)
    return pipeline_config.working_size(scene_entry(wildcards), config)


@functools.lru_cache(maxsize=None)
def _job_values(method, cost):
    """Every option value of a match job, resolved (the steps' included)."""
    return registry.check_options(method, job_options(method, cost), cost=cost)


def match_mem_mb(method):
    """Snakemake mem_mb of a match job: the memory model of the method with its aggregation and
    refinement steps (registry.memory_needed), plus the interpreter."""

    def mem_mb(wildcards, input):
        h, w, nd = _working_size(wildcards, input.get("pair"))
        need = registry.memory_needed(
            method, _job_values(method, wildcards.cost), h, w, nd, wildcards.cost
        )
        return int(400 + 1.25 * need / 2**20)

    return mem_mb


def match_runtime(method):
    """Snakemake runtime (minutes): twice the estimate of the method with its steps
    (registry.seconds_needed), plus two minutes of start-up."""

    def runtime(wildcards, input):
        h, w, nd = _working_size(wildcards, input.get("pair"))
        secs = registry.seconds_needed(
            method, _job_values(method, wildcards.cost), h, w, nd, wildcards.cost
        )
        return int(2 + math.ceil(2 * secs / 60))

    return runtime


def fetch_inputs(wildcards):
    """A local scene's source files, so that editing one reruns the scene's jobs."""
    e = scene_entry(wildcards)
    if e["dataset"] != "local":
        return []
    base = config["download"]["base_urls"].get("local", "")
    try:
        return [str(p) for p in local.source_files(base, e["scene"]).values()]
    except ValueError:
        return []  # the fetch job reports the missing folder in one line


# ----------------------------------------------------------------------------------------------
# targets
# ----------------------------------------------------------------------------------------------
def disparity_path(key, method, cost):
    return f"results/disparity/{key}/{method}-{cost}.pfm"


def score_path(key, method, cost):
    return f"results/scores/{key}/{method}-{cost}.json"


def combinations(methods=None):
    """The configured (method, cost) pairs that run: each method with the costs it accepts."""
    return pipeline_config.combinations(config, methods)


def method_targets(method):
    """Every map and score of one method (the per-method target rules)."""
    return [
        f(key, m, c)
        for key in SCENES
        for m, c in combinations([method])
        for f in (disparity_path, score_path)
    ]


def all_scores(wildcards=None):
    return [score_path(key, m, c) for key in SCENES for m, c in combinations()]


def grid_scenes():
    return config["figures"]["grid_scenes"] or [next(iter(SCENES))]


#: The paper's figure number of each cost's disparity-map figure (Figs 3, 4, 5).
PAPER_FIGURE = {"sad": 3, "mse": 4, "ncc": 5}


def paper_scenes(cost):
    """Scenes of the paper-layout figure of ``cost`` (config, else the first three scenes)."""
    return config["figures"]["paper_scenes"].get(cost) or list(SCENES)[:3]


def paper_figure_inputs(wildcards):
    keys = paper_scenes(wildcards.cost)
    methods = [
        m for m in registry.PAPER_METHODS if (m, wildcards.cost) in combinations()
    ]
    return dict(
        scenes=[f"resources/scenes/{k}" for k in keys],
        pairs=[f"resources/preprocessed/{k}.npz" for k in keys],
        maps=[disparity_path(k, m, wildcards.cost) for k in keys for m in methods],
    )


def paper_figure_targets():
    return [
        f"results/figures/paper/fig{PAPER_FIGURE[c]}_{c}.png"
        for c in config["costs"]
        if c in PAPER_FIGURE
    ]


def grid_methods(cost):
    return [m for m, c in combinations() if c == cost]


def grid_maps(wildcards):
    key = f"{wildcards.dataset}/{wildcards.scene}"
    return [
        disparity_path(key, m, wildcards.cost) for m in grid_methods(wildcards.cost)
    ]


def middeval3_targets():
    if not config["middeval3_export"]:
        return []
    return [
        f"results/middeval3/{SCENES[key]['id']}/{kind}{m.upper()}_{c.upper()}.{ext}"
        for key in SCENES
        for m, c in combinations()
        for kind, ext in (("disp0", "pfm"), ("time", "txt"))
    ]


def final_targets():
    tables = [
        f"results/tables/{name}"
        for name in (
            "scores.csv",
            "table3.csv",
            "table3.md",
            "table3.tex",
            "table2.csv",
        )
    ]
    figures = [
        "results/figures/accuracy_per_image.png",
        "results/figures/corr_heatmap.png",
        "results/figures/runtime_vs_accuracy.png",
    ]
    grids = grid_targets()
    paper = [
        "results/figures/paper/fig1_left_images.png",
        "results/figures/paper/fig6_correlation_ranges.png",
        "results/figures/paper/fig7_accuracy_per_image.png",
        "results/figures/accuracy_by_category.png",
        "results/tables/table1.csv",
        "results/tables/table1.md",
        "results/tables/categories.csv",
        "results/tables/categories_corr.csv",
        "results/reproduction.md",
    ] + paper_figure_targets()
    return (
        tables
        + figures
        + grids
        + paper
        + ["results/claims.md", "results/report.html"]
        + middeval3_targets()
    )


def grid_targets():
    return [
        f"results/figures/grids/{key}/{c}.png"
        for key in grid_scenes()
        for c in config["costs"]
    ]


#: The held-out protocol's shipped tables (make docs writes them from protocol.json).
PROTOCOL_TABLE = Path(workflow.basedir) / "benchmarks" / "results" / "protocol.md"


def protocol_table(wildcards):
    """The protocol's tables for the report, where this checkout has them."""
    return [str(PROTOCOL_TABLE)] if PROTOCOL_TABLE.exists() else []


# Scene id -> key (unique when middeval3_export is on: pipeline_config checks it).
MIDDEVAL3_SCENES = {e["id"]: key for key, e in SCENES.items()}


def middeval3_inputs(wildcards):
    key = MIDDEVAL3_SCENES[wildcards.scene]
    m, c = wildcards.method.lower(), wildcards.cost.lower()
    return dict(
        disparity=disparity_path(key, m, c),
        runtime=disparity_path(key, m, c).replace(".pfm", ".json"),
    )
