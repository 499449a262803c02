"""Discovery of the registered methods, costs and steps through entry points: the lowest layer
of the registry, which any module may use (a cost's by-name convenience, the refinement
runner) without importing :mod:`stereomatch.registry` and what sits above it.

Methods register under the entry-point group ``stereomatch.methods``, costs under
``stereomatch.costs``, cost-aggregation steps under ``stereomatch.aggregations``, the disparity
selection's sub-pixel fits under ``stereomatch.selections`` and refinement steps under
``stereomatch.refinements``; each entry point names a :class:`~stereomatch.spec.MethodSpec`,
:class:`~stereomatch.spec.CostSpec`, :class:`~stereomatch.spec.AggregationSpec`,
:class:`~stereomatch.spec.SelectionSpec` or :class:`~stereomatch.spec.RefinementSpec`. The
built-ins register through this project's own ``pyproject.toml`` exactly as a third-party
package would. A plugin that fails to load gives a one-line warning naming its package and is
skipped; the others still work.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Mapping
from importlib import metadata
from typing import Any

from .bound import BoundAggregation, BoundSelection, Cost
from .spec import AggregationSpec, CostSpec, MethodSpec, RefinementSpec, SelectionSpec

__all__ = [
    "METHOD_GROUP",
    "COST_GROUP",
    "AGGREGATION_GROUP",
    "REFINEMENT_GROUP",
    "SELECTION_GROUP",
    "BUILTIN_PACKAGE",
    "method_spec",
    "cost_spec",
    "aggregation_spec",
    "refinement_spec",
    "selection_spec",
    "method_specs",
    "cost_specs",
    "aggregation_specs",
    "refinement_specs",
    "selection_specs",
    "accepted_costs",
    "bind_cost",
    "own_values",
    "names",
    "lookup",
]

METHOD_GROUP = "stereomatch.methods"
COST_GROUP = "stereomatch.costs"
AGGREGATION_GROUP = "stereomatch.aggregations"
REFINEMENT_GROUP = "stereomatch.refinements"
SELECTION_GROUP = "stereomatch.selections"


#: The distribution whose entry points are the built-ins: a plugin may not take their names.
BUILTIN_PACKAGE = "stereomatch"


def _package(ep) -> str:
    return ep.dist.name if ep.dist is not None else ep.value.split(":")[0]


def _skip(group: str, name: str, package: str, why: str) -> None:
    warnings.warn(f"stereomatch: skipping {group} plugin {name!r} from package {package!r}: {why}", RuntimeWarning,
                  stacklevel=4)  # fmt: skip


@functools.cache
def _entry_points() -> metadata.EntryPoints:
    """Every installed entry point, read once: each ``entry_points(group=...)`` call scans every
    installed distribution's metadata (5-7 ms each in a full environment, five groups)."""
    return metadata.entry_points()


def _load(group: str, kind: type) -> dict:
    # Built-ins first, so that a plugin that reuses a built-in's name is the one skipped,
    # whatever order the entry points come in.
    eps = sorted(_entry_points().select(group=group), key=lambda ep: (_package(ep) != BUILTIN_PACKAGE, ep.name))
    specs, owner = {}, {}
    for ep in eps:
        package = _package(ep)
        if ep.name in specs:
            why = (f"{ep.name!r} is a built-in name; choose another" if owner[ep.name] == BUILTIN_PACKAGE
                   else f"{ep.name!r} is already registered by package {owner[ep.name]!r}")  # fmt: skip
            _skip(group, ep.name, package, why)
            continue
        try:
            spec = ep.load()
            if not isinstance(spec, kind):
                raise TypeError(f"{ep.value} is a {type(spec).__name__}, not a {kind.__name__}")
            if spec.name != ep.name:
                raise ValueError(f"entry point {ep.name!r} names a spec called {spec.name!r}")
        except Exception as exc:  # a broken plugin must not take the built-ins down
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            _skip(group, ep.name, package, f"{type(exc).__name__}: {first}")
            continue
        if isinstance(spec, CostSpec) and not spec.lower_is_better:
            _skip(group, ep.name, package, "the methods minimise costs; register a similarity as a dissimilarity")
            continue
        specs[spec.name], owner[spec.name] = spec, package
        PACKAGES[(group, spec.name)] = package
    return dict(sorted(specs.items(), key=lambda kv: (kv[1].order, kv[0])))


#: (entry-point group, name) -> the distribution that registered it.
PACKAGES: dict[tuple[str, str], str] = {}


@functools.cache
def owners() -> dict[str, Any]:
    """Namespace -> spec of every registered cost, aggregation step and refinement step: their
    options are ``<name>.<key>``, so a name must be one thing's. A clash is an error naming both
    packages (``ValueError``), as is a former spelling (``legacy``) two of them claim."""
    out: dict[str, Any] = {}
    where: dict[str, str] = {}
    old: dict[str, str] = {}
    for group, table in ((COST_GROUP, _costs()), (AGGREGATION_GROUP, _aggregations()),
                         (REFINEMENT_GROUP, _refinements()), (SELECTION_GROUP, _selections())):  # fmt: skip
        for name, spec in table.items():
            here = f"{group} {name!r} of package {PACKAGES.get((group, name), '?')!r}"
            if name in out:
                raise ValueError(f"stereomatch: option namespace {name!r} is taken twice: {where[name]} and {here}; "
                                 "uninstall one, or rename it")  # fmt: skip
            out[name], where[name] = spec, here
            for legacy in spec.legacy:
                if legacy in old:
                    raise ValueError(f"stereomatch: former option name {legacy!r} is claimed twice: {old[legacy]} "
                                     f"and {here}")  # fmt: skip
                old[legacy] = here
    return out


@functools.cache
def _methods() -> dict[str, MethodSpec]:
    return _load(METHOD_GROUP, MethodSpec)


@functools.cache
def _costs() -> dict[str, CostSpec]:
    return _load(COST_GROUP, CostSpec)


@functools.cache
def _aggregations() -> dict[str, AggregationSpec]:
    return _load(AGGREGATION_GROUP, AggregationSpec)


@functools.cache
def _refinements() -> dict[str, RefinementSpec]:
    return _load(REFINEMENT_GROUP, RefinementSpec)


@functools.cache
def _selections() -> dict[str, SelectionSpec]:
    return _load(SELECTION_GROUP, SelectionSpec)


def _reload() -> None:
    """Forget the discovered specs (tests that add a plugin to ``sys.path``)."""
    PACKAGES.clear()
    for cached in (_entry_points, _methods, _costs, _aggregations, _refinements, _selections, owners):
        cached.cache_clear()


def names(methods: Mapping[str, MethodSpec] | None = None) -> tuple[tuple[str, ...], ...]:
    """(METHODS, COSTS, PAPER_METHODS, PAPER_COSTS): the registered names, the paper's first in
    the paper's order (``methods``: a method table to use instead of the discovered one)."""
    methods, costs = (_methods() if methods is None else methods), _costs()
    return (
        tuple(methods),
        tuple(costs),
        tuple(m for m, s in methods.items() if s.paper),
        tuple(c for c, s in costs.items() if s.paper),
    )


def lookup(table: dict, kind: str, name: str):
    try:
        return table[name]
    except KeyError:
        raise KeyError(f"unknown {kind} {name!r}; choose from {list(table)}") from None


def method_spec(method: str) -> MethodSpec:
    """The spec of a registered method (``KeyError`` naming the choices otherwise)."""
    return lookup(_methods(), "method", method)


def cost_spec(cost: str) -> CostSpec:
    """The spec of a registered cost (``KeyError`` naming the choices otherwise)."""
    return lookup(_costs(), "cost", cost)


def aggregation_spec(name: str) -> AggregationSpec:
    """The spec of a registered aggregation step (``KeyError`` naming the choices otherwise)."""
    return lookup(_aggregations(), "aggregation step", name)


def refinement_spec(name: str) -> RefinementSpec:
    """The spec of a registered refinement step (``KeyError`` naming the choices otherwise)."""
    return lookup(_refinements(), "refinement step", name)


def selection_spec(name: str) -> SelectionSpec:
    """The spec of a registered sub-pixel fit (``KeyError`` naming the choices otherwise)."""
    return lookup(_selections(), "selection", name)


def selection_specs() -> dict[str, SelectionSpec]:
    """Every registered sub-pixel fit of the selection, in listing order."""
    return dict(_selections())


def aggregation_specs() -> dict[str, AggregationSpec]:
    """Every registered aggregation step, in listing order."""
    return dict(_aggregations())


def refinement_specs() -> dict[str, RefinementSpec]:
    """Every registered refinement step, in listing order."""
    return dict(_refinements())


def method_specs() -> dict[str, MethodSpec]:
    """Every registered method's spec, in listing order."""
    return dict(_methods())


def cost_specs() -> dict[str, CostSpec]:
    """Every registered cost's spec, in listing order."""
    return dict(_costs())


def accepted_costs(method: str) -> tuple[str, ...]:
    """The registered costs that ``method`` runs with."""
    spec = method_spec(method)
    return tuple(c for c, cs in _costs().items() if spec.accepts(cs))


def own_values(spec, params: Mapping[str, Any], warn: bool = True) -> dict[str, Any]:
    """A cost's or step's own option values (by their keys in ``spec.options``) from ``params``:
    its namespaced names (``census.window``, what :func:`stereomatch.registry.check_options`
    returns), else a mapping under its name (``census={"window": ...}``), else its former flat
    spelling (``census_window``, with a deprecation warning), else the bare key; the default
    where none is given."""
    nested = params.get(spec.name) if isinstance(params.get(spec.name), Mapping) else {}
    old = {key: name for name, key in spec.legacy.items()}
    out = {}
    for k, opt in spec.options.items():
        if f"{spec.name}.{k}" in params:
            out[k] = params[f"{spec.name}.{k}"]
        elif k in nested:
            out[k] = nested[k]
        elif k in old and old[k] in params:
            if warn and old[k] != k:
                warnings.warn(f"stereomatch: option {old[k]!r} is deprecated, write {spec.name + '.' + k!r}",
                              FutureWarning, stacklevel=3)  # fmt: skip
            out[k] = params[old[k]]
        else:
            out[k] = params.get(k, opt.default)
    return out


def bind_cost(cost: str, params: Mapping[str, Any]) -> Cost:
    """A :class:`~stereomatch.spec.Cost` with the cost's own options taken from ``params``
    (:func:`own_values`), the aggregation step that ``params["aggregation"]`` names (if any)
    and the selection's sub-pixel fit that ``params["selection"]`` names (default: the
    parabola), each with its options."""
    spec = cost_spec(cost)
    name = params.get("aggregation") or "none"
    step = None
    if name != "none":
        agg = aggregation_spec(name)
        step = BoundAggregation(agg, own_values(agg, params))
    fit = selection_spec(params.get("selection") or "parabola")
    return Cost(spec, own_values(spec, params), step, BoundSelection(fit, own_values(fit, params)))
