"""A pipeline config checked once, the same way for the workflow and ``stereomatch plan``.

:func:`check` validates a config (a mapping as Snakemake or YAML gives it) against the JSON
schema whose path the caller passes (the workflow's ``workflow/schemas/config.schema.yaml``),
fills in the schema's defaults, and then checks what a schema cannot say, all before any job
runs: scene names known to their dataset and unique, every option value against its spec for
every configured cost, generated scenes that fit their disparity range and the machine's
memory, a ``local`` dataset with its folder, and figure keys that name configured scenes. Every
violation is one line ``config key <key>[ = <value>]: <why>`` in the ``ValueError``.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path

from .datasets.context import MAX_GT_DIVISOR

__all__ = [
    "check",
    "load_schema",
    "validate",
    "scene_id",
    "job_options",
    "working_size",
    "combinations",
    "changed_options",
]


def load_schema(path: str | Path) -> dict:
    """The config schema at ``path`` with the registry's method, cost and preset names filled in."""
    import yaml

    from . import registry
    from .datasets import DATASETS, middeval3, middlebury0506, middlebury2014
    from .presets import PRESETS

    schema = yaml.safe_load(Path(path).read_text())
    props = schema["properties"]
    props["methods"]["items"]["enum"] = list(registry.METHODS)
    props["methods"]["default"] = list(registry.PAPER_METHODS)
    props["costs"]["items"]["enum"] = list(registry.COSTS)
    props["costs"]["default"] = list(registry.PAPER_COSTS)
    props["options"]["propertyNames"] = {"enum": list(registry.METHODS)}
    props["defaults"]["enum"] = sorted(PRESETS)
    scene = props["scenes"]["items"]["properties"]
    scene["dataset"]["enum"] = list(DATASETS)
    scene["variant"]["enum"] = list(middlebury2014.VARIANTS)
    scene["view"]["enum"] = list(middlebury2014.VIEWS)
    scene["resolution"]["enum"] = list(middeval3.RESOLUTIONS)
    scene["size"]["enum"] = list(middlebury0506.SIZES)
    scene["illumination"]["enum"] = list(middlebury0506.ILLUMINATIONS)
    scene["exposure"]["enum"] = list(middlebury0506.EXPOSURES)
    props["scales"]["propertyNames"]["enum"] = list(DATASETS)
    return schema


def _fill_defaults(value, schema) -> None:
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


def _line(key: str, value, why: str) -> str:
    shown = f" = {value!r}" if value is not None and not isinstance(value, (dict, list)) else ""
    return f"config key {key}{shown}: {why}"


def schema_errors(cfg, schema: Mapping) -> list[str]:
    """One line per schema violation of ``cfg`` (empty if none)."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(schema)
    lines = []
    for e in sorted(validator.iter_errors(cfg), key=lambda e: list(map(str, e.absolute_path))):
        allowed = e.schema.get("enum") if e.validator == "enum" else None
        key = ".".join(str(p) for p in e.absolute_path) or "<top>"
        lines.append(_line(key, e.instance, f"not one of {allowed}" if allowed else e.message))
    return lines


def validate(cfg, schema: Mapping) -> None:
    """Schema-check ``cfg`` (one line per violation), then fill in the schema's defaults."""
    lines = schema_errors(cfg, schema)
    if lines:
        raise ValueError("invalid config:\n" + "\n".join(lines))
    _fill_defaults(cfg, schema)


def scene_id(entry: Mapping) -> str:
    """Folder name of a scene: its name, with what else selects it (a 2014 scene's variant and
    view, a 2005/2006 scene's size, illumination and exposure) where its dataset says so."""
    from .datasets import DATASETS

    if entry["dataset"] == "middlebury2014":
        return f"{entry['scene']}-{entry.get('variant', 'perfect')}{entry.get('view', '')}"
    own = getattr(DATASETS[entry["dataset"]], "scene_id", None)
    return own(entry) if own else entry["scene"]


def _scenes(cfg: Mapping) -> dict[str, dict]:
    from .datasets import check_scene_name
    from .datasets import scenes as dataset_scenes

    table = {}
    for i, entry in enumerate(cfg["scenes"]):
        ds, name = entry["dataset"], entry["scene"]
        check_scene_name(name, f"config key scenes[{i}].scene")
        known = dataset_scenes(ds)
        if known and name not in known:
            raise ValueError(_line(f"scenes[{i}].scene", name, f"not a {ds} scene; choose from {list(known)}"))
        key = f"{ds}/{scene_id(entry)}"
        if key in table:
            raise ValueError(_line(f"scenes[{i}]", key, "duplicate scene"))
        scale = entry.get("scale", cfg["scales"].get(ds, cfg["scale"]))
        table[key] = dict(entry, id=scene_id(entry), scale=float(scale))
    return table


def job_options(cfg: Mapping, method: str, cost: str) -> dict:
    """Options of a match job: the ``defaults`` preset's for (method, cost), then the config's."""
    from .presets import preset_options
    from .registry import normalize_options

    preset, own = preset_options(cfg["defaults"], method, cost), cfg["options"].get(method, {})
    try:  # one spelling per option, so that the config's value replaces the preset's
        return {**normalize_options(method, preset), **normalize_options(method, own)}
    except (KeyError, ValueError):  # reported by the option check
        return {**preset, **own}


def changed_options(cfg: Mapping) -> dict[str, dict]:
    """``"<method>-<cost>"`` -> the options its jobs run with that differ from the library's
    defaults for that cost (a preset's or the config's), for every configured combination."""
    from .registry import check_options

    out = {}
    for m, c in combinations(cfg):
        defaults = check_options(m, {}, cost=c)
        used = check_options(m, job_options(cfg, m, c), cost=c)
        diff = {k: v for k, v in used.items() if v != defaults[k]}
        if diff:
            out[f"{m}-{c}"] = diff
    return out


def combinations(cfg: Mapping, methods=None) -> list[tuple[str, str]]:
    """The configured (method, cost) pairs that run: each method with the costs it accepts."""
    from .registry import cost_spec, method_spec

    return [(m, c) for m in (methods or cfg["methods"]) for c in cfg["costs"] if method_spec(m).accepts(cost_spec(c))]


def _local_size(entry: Mapping, cfg: Mapping):
    """(H, W, ndisp) of a ``local`` scene read from its files; None if they cannot be read."""
    import cv2

    from .datasets import legacy, local
    from .io import code_levels, read_calib

    try:
        files = local.source_files(cfg["download"]["base_urls"].get("local", ""), entry["scene"])
        img = cv2.imread(str(files["im0.png"]), cv2.IMREAD_UNCHANGED)
        if "calib.txt" in files:
            nd = read_calib(files["calib.txt"]).ndisp
        else:  # an older set's folder: the range the fetch will derive from the ground truth's encoding
            nd = legacy.ndisp_rule(entry["gt_divisor"], code_levels(local.legacy_ground_truth(files)[0]))
        return img.shape[0], img.shape[1], nd
    except (ValueError, KeyError, OSError, AttributeError, TypeError):
        return None


def working_size(entry: Mapping, cfg: Mapping, exact: bool = False) -> tuple[int, int, int] | None:
    """Working (H, W, ndisp) of a scene entry of a checked config (``entry["scale"]`` set).

    Generated scenes: their configured size; ``local`` scenes: their files' size where they
    can be read; other downloads: the dataset's largest full size (an estimate that errs high).
    With ``exact``, None where the size is not known before the fetch.
    """
    from .datasets import DATASETS
    from .preprocess import scale_ndisp

    ds, s = entry["dataset"], entry["scale"]
    if ds == "synthetic":
        syn = cfg["synthetic"]
        h, w, nd = syn["height"], syn["width"], syn["ndisp"]
    elif ds == "local" and (size := _local_size(entry, cfg)) is not None:
        h, w, nd = size
    elif exact:
        return None
    elif hasattr(DATASETS[ds], "nominal"):
        h, w, nd = DATASETS[ds].nominal(entry)
    else:
        h, w, nd = DATASETS[ds].NOMINAL
    if entry.get("disparity_range") is not None:
        from .preprocess import scale_range

        lo, hi = scale_range(entry["disparity_range"], s)
        return max(1, round(h * s)), max(1, round(w * s)), hi - lo + 1
    nd = entry.get("ndisp", nd)
    return max(1, round(h * s)), max(1, round(w * s)), scale_ndisp(nd, s)


def _check_options(cfg: Mapping, scenes: Mapping, errors: list) -> None:
    """Every method's options for every configured cost, and against every scene whose size is
    known before the fetch (generated scenes, ``local`` folders)."""
    from . import registry

    def attempt(fn, *args, **kwargs):
        try:
            fn(*args, **kwargs)
        except (KeyError, ValueError) as exc:
            line = "config key " + (exc.args[0] if exc.args else str(exc))
            if line not in errors:
                errors.append(line)
            return False
        return True

    for m in cfg["methods"]:
        opts = cfg["options"].get(m, {})
        if not attempt(registry.check_options, m, opts, hooks=False):
            continue
        for c in cfg["costs"]:
            if not registry.method_spec(m).accepts(registry.cost_spec(c)):
                continue
            if not attempt(registry.check_options, m, job_options(cfg, m, c), cost=c, hooks=False):
                continue
            for key, entry in scenes.items():
                size = working_size(entry, cfg, exact=True)
                if size is not None:
                    attempt(registry.check_options, m, job_options(cfg, m, c), cost=c, shape=size[:2],
                            prefix=f"options.{m} (scene {key})")  # fmt: skip
    if not combinations(cfg):
        errors.append(_line("methods", None, f"no method runs with these costs {cfg['costs']}"))


def _check_ranges(cfg: Mapping, scenes: Mapping, errors: list) -> None:
    """A scene's search range: ``ndisp`` or ``disparity_range`` (dmin <= dmax), not both."""
    bad = []
    for key, entry in scenes.items():
        rng = entry.get("disparity_range")
        if rng is None:
            continue
        if "ndisp" in entry:
            errors.append(_line(f"scenes ({key}).disparity_range", None, "give ndisp or disparity_range, not both"))
        elif rng[0] > rng[1]:
            errors.append(_line(f"scenes ({key}).disparity_range", None, f"dmin {rng[0]} is above dmax {rng[1]}"))
        else:
            continue
        bad.append(key)
    for key in bad:  # the other checks skip it (its range is unknown); the errors stop the run
        del scenes[key]


def _check_sizes(cfg: Mapping, scenes: Mapping, errors: list) -> None:
    """Generated scenes must fit their range and the machine, as the matchers will check later."""
    from .memory import available_memory, format_bytes
    from .registry import check_options, memory_needed

    syn = cfg["synthetic"]
    if any(e["dataset"] == "synthetic" for e in scenes.values()) and not syn["ndisp"] < syn["width"]:
        errors.append(_line("synthetic.ndisp", syn["ndisp"], f"must be below synthetic.width = {syn['width']}"))
        return
    budget = available_memory()
    for key, entry in scenes.items():
        size = working_size(entry, cfg, exact=True)
        if size is None:
            continue
        h, w, nd = size
        if not nd < w:
            errors.append(_line(f"scenes ({key})", nd, f"working ndisp must be below the working width {w}"))
            continue
        for m, c in combinations(cfg):
            try:  # the method with the steps and options its jobs run with
                need = memory_needed(m, check_options(m, job_options(cfg, m, c), cost=c), h, w, nd, c)
            except (KeyError, ValueError):
                continue  # reported by the option check
            if need > budget:
                errors.append(
                    _line(
                        f"scenes ({key})",
                        f"{w}x{h}, ndisp {nd}",
                        f"{m}-{c} needs about {format_bytes(need)}, over the {format_bytes(budget)} available "
                        f"(lower the size, scale or ndisp)",
                    )  # fmt: skip
                )


def _check_sources(cfg: Mapping, scenes: Mapping, errors: list) -> None:
    import math

    from .datasets import local

    base = cfg["download"]["base_urls"].get("local")
    for key, entry in scenes.items():
        div = entry.get("gt_divisor")
        if div is not None and not (isinstance(div, (int, float)) and math.isfinite(div) and 0 < div <= MAX_GT_DIVISOR):
            errors.append(_line(f"scenes ({key}).gt_divisor", div, f"must be a number in (0, {MAX_GT_DIVISOR}]"))
            continue
        if entry["dataset"] != "local":
            continue
        if not base:
            why = f"scene {key} needs it: the folder that holds the scene folders"
            errors.append(_line("download.base_urls.local", None, why))
            return
        try:
            files = local.source_files(base, entry["scene"])
        except ValueError as exc:
            errors.append(_line(f"scenes ({key})", None, str(exc)))
            continue
        legacy = local.legacy_ground_truth(files)
        if legacy and div is None:
            errors.append(_line(f"scenes ({key}).gt_divisor", None, f"{legacy[0]} is an integer-scaled ground truth: "
                                "give the size factor its values carry (2005/2006 ThirdSize 3, HalfSize 2, "
                                "FullSize 1; 2003 quarter size 4)"))  # fmt: skip


def _check_figures(cfg: Mapping, scenes: Mapping, errors: list) -> None:
    from .registry import COSTS

    for g in cfg["figures"]["grid_scenes"]:
        if g not in scenes:
            errors.append(_line("figures.grid_scenes", g, f"not a configured scene; scenes: {sorted(scenes)}"))
    for c, keys in cfg["figures"]["paper_scenes"].items():
        if c not in COSTS:
            errors.append(_line("figures.paper_scenes", c, f"not a cost; costs: {list(COSTS)}"))
        for g in keys:
            if g not in scenes:
                errors.append(
                    _line(f"figures.paper_scenes.{c}", g, f"not a configured scene; scenes: {sorted(scenes)}")
                )


def _check_export(cfg: Mapping, scenes: Mapping, errors: list) -> None:
    if not cfg["middeval3_export"]:
        return
    seen: dict[str, str] = {}
    for key, e in scenes.items():
        if e["id"] in seen:
            errors.append(_line("middeval3_export", e["id"], f"scene id used by two datasets ({seen[e['id']]}, {key})"))
        seen[e["id"]] = key


def check(cfg, schema_path: str | Path) -> dict[str, dict]:
    """Validate ``cfg`` in place (defaults filled in) and return its scene table.

    Parameters
    ----------
    cfg : dict
        The merged config.
    schema_path : path
        The JSON schema (YAML) of the workflow's config.

    Returns
    -------
    dict
        ``<dataset>/<scene id>`` -> the scene's entry with ``id`` and ``scale`` (float) set.

    Raises
    ------
    ValueError
        ``invalid config:`` and one line per schema violation; otherwise one line per other
        problem (every one found, not only the first).
    """
    schema = load_schema(schema_path)
    errors = schema_errors(cfg, schema)
    if errors:
        # Go on with what the schema accepted, so that one run reports every problem: the option
        # checks of the methods that exist, on the keys that have the right types.
        _fill_defaults(cfg, schema)
        _partial_checks(cfg, errors)
        raise ValueError(f"invalid config ({len(errors)} problem{'s' * (len(errors) > 1)}):\n" + "\n".join(errors))
    _fill_defaults(cfg, schema)
    scenes = _scenes(cfg)
    for step in (_check_ranges, _check_sources, _check_options, _check_sizes, _check_figures, _check_export):
        step(cfg, scenes, errors)
    if len(errors) == 1:
        raise ValueError(errors[0])
    if errors:
        raise ValueError(f"invalid config ({len(errors)} problems):\n" + "\n".join(errors))
    return scenes


def _partial_checks(cfg, errors: list) -> None:
    """The option checks of a config that failed its schema, where they can run at all."""
    from . import registry

    if not isinstance(cfg, dict) or not isinstance(cfg.get("options"), dict):
        return
    for m, opts in cfg["options"].items():
        if m in registry.METHODS and isinstance(opts, dict):
            try:
                registry.check_options(m, opts, hooks=False)
            except (KeyError, ValueError) as exc:
                errors.append("config key " + (exc.args[0] if exc.args else str(exc)))
