# Config validation, the scene table, wildcard constraints and every target list.
# Method and cost names come from stereomatch's registry (entry points), never from a list here.

import copy
import functools
import hashlib
import math
from pathlib import Path

import jsonschema
import numpy as np
import yaml

from stereomatch import registry
from stereomatch.datasets import DATASETS, local
from stereomatch.datasets import scenes as dataset_scenes
from stereomatch.preprocess import scale_ndisp
from stereomatch.presets import PRESETS, preset_options

METHODS, COSTS = registry.METHODS, registry.COSTS


def _schema():
    """The config schema with the registry's method and cost names filled in."""
    with open(
        Path(workflow.basedir) / "workflow" / "schemas" / "config.schema.yaml"
    ) as fh:
        schema = yaml.safe_load(fh)
    props = schema["properties"]
    props["methods"]["items"]["enum"] = list(METHODS)
    props["methods"]["default"] = list(registry.PAPER_METHODS)
    props["costs"]["items"]["enum"] = list(COSTS)
    props["costs"]["default"] = list(registry.PAPER_COSTS)
    props["options"]["propertyNames"] = {"enum": list(METHODS)}
    props["defaults"]["enum"] = sorted(PRESETS)
    return schema


def _fill_defaults(value, schema):
    """Set every schema default that is missing (jsonschema validates, it does not fill)."""
    if isinstance(value, dict) and schema.get("type") == "object":
        for key, sub in schema.get("properties", {}).items():
            if key not in value and "default" in sub:
                value[key] = copy.deepcopy(sub["default"])
            if key in value:
                _fill_defaults(value[key], sub)
    elif isinstance(value, list) and isinstance(schema.get("items"), dict):
        for item in value:
            _fill_defaults(item, schema["items"])


def _where(error):
    path = ".".join(str(p) for p in error.absolute_path) or "<top>"
    return f"config key {path}"


def validate_config(cfg):
    """Check ``cfg`` against the schema: one line per violation (key, value, what is allowed)."""
    schema = _schema()
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(
        validator.iter_errors(cfg), key=lambda e: list(map(str, e.absolute_path))
    )
    if errors:
        lines = []
        for e in errors:
            allowed = e.schema.get("enum") if e.validator == "enum" else None
            why = f"not one of {allowed}" if allowed else e.message
            value = repr(e.instance) if not isinstance(e.instance, (dict, list)) else ""
            shown = f" = {value}" if value else ""
            lines.append(f"{_where(e)}{shown}: {why}")
        joined = "\n".join(lines)
        raise ValueError(f"invalid config:\n{joined}")
    _fill_defaults(cfg, schema)


validate_config(config)


def _config_error(key, value, why):
    raise ValueError(f"config key {key}: {why} (got {value!r})")


def _scene_id(entry):
    """Folder name of a scene: 2014 scenes carry their variant (and view) in the name."""
    if entry["dataset"] == "middlebury2014":
        return (
            f"{entry['scene']}-{entry.get('variant', 'perfect')}{entry.get('view', '')}"
        )
    return entry["scene"]


def _build_scenes(cfg):
    table = {}
    for i, entry in enumerate(cfg["scenes"]):
        ds, name = entry["dataset"], entry["scene"]
        known = dataset_scenes(ds)
        if known and name not in known:
            _config_error(
                f"scenes[{i}].scene",
                name,
                f"not a {ds} scene; choose from {list(known)}",
            )
        key = f"{ds}/{_scene_id(entry)}"
        if key in table:
            _config_error(f"scenes[{i}]", key, "duplicate scene")
        scale = entry.get("scale", cfg["scales"].get(ds, cfg["scale"]))
        table[key] = dict(entry, id=_scene_id(entry), scale=float(scale))
    return table


SCENES = _build_scenes(config)
# The paper's published Table 3 (a fact file shipped with the workflow, not a result).
PAPER_TABLE3 = str(Path(workflow.basedir) / "workflow" / "data" / "paper_table3.csv")


def job_options(method, cost):
    """Options of a match job: the defaults preset's for (method, cost), then the config's."""
    return {
        **preset_options(config["defaults"], method, cost),
        **config["options"].get(method, {}),
    }


def _known_shape(entry):
    """Working (H, W) of a scene when it is known before any fetch (generated scenes)."""
    if entry["dataset"] != "synthetic":
        return None
    syn = config["synthetic"]
    s = entry["scale"]
    return max(1, round(syn["height"] * s)), max(1, round(syn["width"] * s))


def _check_method_options():
    """Every configured option value against its spec, before any job runs (one line each)."""
    for m in config["methods"]:
        opts = config["options"].get(m, {})
        try:
            registry.check_options(m, opts)
            for c in config["costs"]:
                if registry.method_spec(m).accepts(registry.cost_spec(c)):
                    registry.check_options(m, job_options(m, c), cost=c)
            for key, entry in SCENES.items():
                shape = _known_shape(entry)
                if shape is not None:
                    registry.check_options(
                        m, opts, shape=shape, prefix=f"options.{m} (scene {key})"
                    )
        except (KeyError, ValueError) as exc:
            msg = exc.args[0] if exc.args else str(exc)
            raise ValueError(f"config key {msg}") from None
    if not any(
        registry.method_spec(m).accepts(registry.cost_spec(c))
        for m in config["methods"]
        for c in config["costs"]
    ):
        _config_error("methods", config["methods"], "no method runs with these costs")


_check_method_options()

for _g in config["figures"]["grid_scenes"]:
    if _g not in SCENES:
        _config_error(
            "figures.grid_scenes",
            _g,
            f"not a configured scene; scenes: {sorted(SCENES)}",
        )
for _c, _keys in config["figures"]["paper_scenes"].items():
    if _c not in COSTS:
        _config_error("figures.paper_scenes", _c, f"not a cost; costs: {list(COSTS)}")
    for _g in _keys:
        if _g not in SCENES:
            _config_error(
                f"figures.paper_scenes.{_c}",
                _g,
                f"not a configured scene; scenes: {sorted(SCENES)}",
            )


wildcard_constraints:
    dataset="|".join(sorted(DATASETS)),
    scene="[A-Za-z0-9_.-]+",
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
    for key in ("variant", "view", "resolution"):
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
    e = scene_entry(wildcards)
    if e["dataset"] == "synthetic":
        syn = config["synthetic"]
        h, w, nd = syn["height"], syn["width"], syn["ndisp"]
    else:
        h, w, nd = DATASETS[e["dataset"]].NOMINAL
    s = e["scale"]
    return max(1, round(h * s)), max(1, round(w * s)), scale_ndisp(nd, s)


def match_mem_mb(method):
    """Snakemake mem_mb of a match job: the method's own memory model, plus the interpreter."""
    spec = registry.method_spec(method)

    def mem_mb(wildcards, input):
        h, w, nd = _working_size(wildcards, input.get("pair"))
        return int(400 + 1.25 * spec.memory(h, w, nd) / 2**20)

    return mem_mb


def match_runtime(method):
    """Snakemake runtime (minutes): twice the method's estimate, plus two minutes of start-up."""
    spec = registry.method_spec(method)

    def runtime(wildcards, input):
        h, w, nd = _working_size(wildcards, input.get("pair"))
        return int(2 + math.ceil(2 * spec.estimate_seconds(h, w, nd) / 60))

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
    return [
        (m, c)
        for m in (methods or config["methods"])
        for c in config["costs"]
        if registry.method_spec(m).accepts(registry.cost_spec(c))
    ]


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
    grids = [
        f"results/figures/grids/{key}/{c}.png"
        for key in grid_scenes()
        for c in config["costs"]
    ]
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
        tables + figures + grids + paper + ["results/claims.md"] + middeval3_targets()
    )


def _middeval3_index():
    index = {}
    for key, e in SCENES.items():
        if e["id"] in index and config["middeval3_export"]:
            _config_error(
                "middeval3_export",
                e["id"],
                f"scene id used by two datasets ({index[e['id']]}, {key})",
            )
        index[e["id"]] = key
    return index


MIDDEVAL3_SCENES = _middeval3_index()


def middeval3_inputs(wildcards):
    key = MIDDEVAL3_SCENES[wildcards.scene]
    m, c = wildcards.method.lower(), wildcards.cost.lower()
    return dict(
        disparity=disparity_path(key, m, c),
        runtime=disparity_path(key, m, c).replace(".pfm", ".json"),
    )
