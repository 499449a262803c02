"""Every option a method accepts, checked once: its own, the step options every method takes
(``aggregation``, ``refine``, ``bands``), and each cost's and step's options in their owner's
namespace (``census.window``, ``cbca.arm``) — written as a user writes them (a namespaced name,
an owner's mapping, or for one release the former flat spelling), normalised, defaulted per
cost and checked against the specs, with one-line errors naming the option. The registry
(:mod:`stereomatch.registry`) re-exports all of it.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Mapping
from typing import Any

from . import discovery
from .discovery import aggregation_spec, cost_spec, refinement_spec, selection_spec
from .spec import MethodSpec, Option, OptionError


# The method lookups read discovery's ``_methods`` when called (a test registers a method by replacing it).
def method_spec(method: str) -> MethodSpec:
    """The spec of a registered method (``KeyError`` naming the choices otherwise)."""
    return discovery.lookup(discovery._methods(), "method", method)


def method_specs() -> dict[str, MethodSpec]:
    """Every registered method's spec, in listing order."""
    return dict(discovery._methods())


def accepted_costs(method: str) -> tuple[str, ...]:
    """The registered costs that ``method`` runs with."""
    spec = method_spec(method)
    return tuple(c for c, cs in discovery._costs().items() if spec.accepts(cs))


def _owners() -> dict[str, Any]:
    """Namespace -> spec of every registered cost and step (their options are ``<name>.<key>``;
    :func:`stereomatch.discovery.owners` refuses two of them with one name)."""
    return discovery.owners()


def owned_options() -> dict[str, tuple[str, str, Option]]:
    """Every cost's and every step's own options, namespaced by their owner:
    ``"<owner>.<key>"`` -> (owner, key, option). Every method accepts them."""
    return {f"{name}.{key}": (name, key, opt) for name, spec in _owners().items() for key, opt in spec.options.items()}


def legacy_names() -> dict[str, str]:
    """The 0.3 flat spellings (``cbca_arm``, ``speckle_range``, ``zero_mean``) -> the namespaced
    names; accepted for one release with a deprecation warning."""
    return {old: f"{name}.{key}" for name, spec in _owners().items() for old, key in spec.legacy.items()}


def _own(values: Mapping[str, Any], owner: str) -> dict[str, Any]:
    """An owner's values by their own keys (``cbca.arm`` -> ``arm``)."""
    spec = _owners()[owner]
    return {k: values[f"{owner}.{k}"] for k in spec.options}


def normalize_options(method: str, options: Mapping[str, Any], prefix: str | None = None) -> dict[str, Any]:
    """``options`` as a user writes them -> keyed by the names :func:`method_options` lists.

    Accepted: a method's own option (``window``), an owner's namespaced one (``census.window``),
    an owner's mapping of its options (``cbca: {arm: 9}`` in a config, ``cbca={"arm": 9}`` in
    Python; not where the method has an option of that name), and for one release the former
    flat spelling (``census_window``: a one-line ``FutureWarning``, which Python shows by default, naming the new name).

    Raises
    ------
    KeyError
        Unknown option(s), naming them and the method's options.
    OptionError
        The same option given twice (two spellings).
    """
    spec = method_spec(method)
    prefix = prefix or f"options.{method}"
    known = method_options(method)
    legacy = legacy_names()
    owners = _owners()
    out: dict[str, Any] = {}
    unknown: list[str] = []

    def put(name, value, written):
        if name in out:
            raise OptionError(f"{prefix}.{name}: given twice (as {written!r} too); give it once")
        out[name] = value

    for key, value in options.items():
        if key in known:
            put(key, value, key)
        elif key in owners and key not in spec.options and isinstance(value, Mapping):
            for k, v in value.items():
                name = f"{key}.{k}"
                put(name, v, f"{key}: {{{k}: ...}}") if name in known else unknown.append(name)
        elif key in legacy:
            warnings.warn(f"stereomatch: option {key!r} is deprecated, write {legacy[key]!r} (the old spelling "
                          "goes in the next release)", FutureWarning, stacklevel=3)  # fmt: skip
            put(legacy[key], value, key)
        else:
            unknown.append(key)
    if unknown:
        raise KeyError(f"{prefix}: unknown option(s) {sorted(unknown)} for method {method!r}; options: "
                       f"{sorted(k for k, o in known.items() if not o.hook)}")  # fmt: skip
    return out


def post_options(spec: MethodSpec) -> dict[str, Option]:
    """The step options every method accepts — ``aggregation`` (a registered
    :class:`~stereomatch.spec.AggregationSpec` or ``none``) and ``refine`` (registered
    :class:`~stereomatch.spec.RefinementSpec` names, in order) — with the method's defaults."""
    d = spec.post_defaults
    return {
        "aggregation": Option(d.get("aggregation", "none"), "cost aggregation step applied to every cost slice",
                              kind="str", choices=("none", *discovery._aggregations())),
        "refine": Option(tuple(d.get("refine", ())), "refinement steps run on the map, in order", kind="steps",
                         choices=tuple(discovery._refinements())),
        "selection": Option(d.get("selection", "parabola"), "the disparity selection's sub-pixel fit, where the "
                            "method's subpixel is on", kind="str", choices=tuple(discovery._selections())),
        "bands": Option(d.get("bands", 1), "horizontal strips the method matches one at a time (1: the whole "
                        "image), to bound its memory; the refinement runs on the whole map", kind="int", lo=1,
                        hi=4096),
        "band_overlap": Option(d.get("band_overlap", 32), "rows each strip reaches beyond its own above and below",
                               kind="int", lo=0, hi=100_000, unit="px"),
    }  # fmt: skip


def _step_default(spec: MethodSpec, key: str, opt: Option) -> Option:
    """A step's option with the method's own default (``post_defaults``) where it sets one."""
    return dataclasses.replace(opt, default=spec.post_defaults[key]) if key in spec.post_defaults else opt


def method_options(method: str) -> dict[str, Option]:
    """Every option ``method`` accepts with its default: its own (test hooks included), the step
    options ``aggregation`` and ``refine``, and every cost's and step's namespaced options."""
    spec = method_spec(method)
    opts = dict(spec.options)
    for key, opt in post_options(spec).items():
        opts.setdefault(key, opt)
    for key, (_, _, opt) in owned_options().items():
        opts.setdefault(key, _step_default(spec, key, opt))
    return opts


def user_options(method: str) -> dict[str, Option]:
    """:func:`method_options` without the test hooks: what a config, the CLI and the listings
    offer."""
    return {k: o for k, o in method_options(method).items() if not o.hook}


def check_options(
    method: str,
    options: Mapping[str, Any],
    *,
    cost: str | None = None,
    shape: tuple[int, int] | None = None,
    prefix: str | None = None,
    hooks: bool = True,
) -> dict:
    """Check option values against the specs; return all options with defaults filled in, keyed
    by the names :func:`method_options` lists (namespaced ones for the costs' and steps').

    Parameters
    ----------
    method : str
    options : mapping
        Option values as a user gives them (a config's ``options.<method>``, ``--set``).
    cost : str, optional
        Also check that the method accepts this cost and the windows the cost needs.
    shape : (H, W), optional
        The image size, once known: windows must be smaller than the image.
    prefix : str, optional
        Where the values come from, for messages (default ``options.<method>``).
    hooks : bool
        Accept the test hooks (``reference``); a config and the CLI pass False.

    Raises
    ------
    KeyError
        Unknown method, cost or option key.
    OptionError
        A bad value; the message names ``<prefix>.<key>`` and the value.
    """
    spec = method_spec(method)
    prefix = prefix or f"options.{method}"
    known = method_options(method)
    options = normalize_options(method, options, prefix)
    if not hooks:
        given = sorted(k for k in options if known[k].hook)
        if given:
            raise KeyError(f"{prefix}: {given} is a test hook, not an option; options: "
                           f"{sorted(user_options(method))}")  # fmt: skip
    per_cost = spec.cost_values(cost)
    values = {
        k: opt.check(options[k], f"{prefix}.{k}") if k in options else per_cost.get(k, opt.default)
        for k, opt in known.items()
    }
    if cost is not None:
        cs = cost_spec(cost)
        if not spec.accepts(cs):
            raise OptionError(
                f"method {method!r} does not run with cost {cost!r}; its costs: {list(accepted_costs(method))}"
            )
        for k, opt in spec.options.items():
            widest = opt.widest_window(values[k])
            if (
                opt.kind in ("window", "windows")
                and 0 < widest
                and min((values[k],) if opt.kind == "window" else values[k]) < cs.min_window
            ):
                raise OptionError(f"{prefix}.{k}={values[k]!r}: cost {cost} needs windows of at least {cs.min_window}")
    if spec.check is not None:
        spec.check(values, cost, prefix)
    _check_cost_steps(method, values, cost, prefix)
    steps = [refinement_spec(r) for r in values["refine"]]
    if values["aggregation"] != "none":
        steps.append(aggregation_spec(values["aggregation"]))
    steps.append(selection_spec(values["selection"]))
    if values["selection"] != post_options(spec)["selection"].default and "subpixel" not in spec.options:
        raise OptionError(f"{prefix}.selection={values['selection']!r}: method {method} selects its own disparities "
                          "(it has no subpixel option), so no sub-pixel fit of the selection applies")  # fmt: skip
    for step in steps:  # each step checks its own values, named by their namespace
        if step.check is not None:
            step.check(_own(values, step.name), shape, f"{prefix}.{step.name}")
    if shape is not None:
        # the windows that will be used: the method's, its cost's and its steps' (another cost's
        # unused window must not refuse a small image)
        used = dict(spec.options)
        for owner in [*((cost,) if cost is not None else accepted_costs(method)), *(st.name for st in steps)]:
            used.update({f"{owner}.{k}": o for k, o in _owners()[owner].options.items()})
        for k, opt in used.items():
            widest = opt.widest_window(values[k])
            if widest and widest // 2 >= min(shape):
                raise OptionError(f"{prefix}.{k}={values[k]!r}: window larger than the {shape[1]}x{shape[0]} image")
    return values


def _check_cost_steps(method: str, values: Mapping[str, Any], cost: str | None, prefix: str) -> None:
    """A method that brings its own cost (no cost slices: OpenCV's) cannot take a step that acts
    on the slices: refused in one line rather than silently ignored."""
    costs = (cost,) if cost is not None else accepted_costs(method)
    if not costs or any(cost_spec(c).slices is not None for c in costs):
        return
    if values["aggregation"] != "none":
        raise OptionError(f"{prefix}.aggregation={values['aggregation']!r}: method {method} brings its own cost and "
                          "reads no cost slices, so no aggregation step can apply")  # fmt: skip
    for r in values["refine"]:
        if refinement_spec(r).reads_costs:
            raise OptionError(f"{prefix}.refine={list(values['refine'])!r}: step {r!r} reads the cost slices, and "
                              f"method {method} brings its own cost")  # fmt: skip
