"""The registry as people read it: ``stereomatch methods`` and the generated option tables
(docs/options.md). Everything listed comes from the registry's specs."""

from __future__ import annotations

from .registry import (
    accepted_costs,
    aggregation_specs,
    cost_specs,
    method_spec,
    method_specs,
    post_options,
    refinement_specs,
    selection_specs,
)
from .spec import MethodSpec, Option

__all__ = ["describe", "option_table", "pipeline"]


def _default_text(spec: MethodSpec, key: str, opt: Option) -> str:
    per = {c: d[key] for c, d in spec.cost_defaults.items() if key in d and c != "*"}
    other = spec.cost_defaults.get("*", {}).get(key, opt.default)
    if not per:
        return repr(other)
    return ", ".join(f"{c}: {v!r}" for c, v in per.items()) + f"; else {other!r}"


def option_table(method: str) -> list[tuple[str, str, str, str]]:
    """Rows ``(option, default, allowed, doc)`` of a method's own options (docs are generated);
    a default that depends on the cost lists each cost's value."""
    spec = method_spec(method)
    return [
        (k, _default_text(spec, k, o), o.allowed(), o.doc + (f" [{o.unit}]" if o.unit else ""))
        for k, o in spec.options.items()
        if not o.hook
    ]


def _post_summary(spec: MethodSpec) -> str:
    return ", ".join(f"{k} = {o.default!r}" for k, o in post_options(spec).items())


def pipeline(method: str) -> str:
    """The method as the steps it runs with its defaults: cost -> aggregation -> optimiser ->
    the selection's sub-pixel fit (a method with a ``subpixel`` option) -> refinement chain
    (``stereomatch methods``'s ``pipeline:`` line)."""
    spec = method_spec(method)
    post = post_options(spec)
    agg = post["aggregation"].default
    refine = " -> ".join(post["refine"].default) or "no refinement"
    slices = any(cost_specs()[c].slices is not None for c in accepted_costs(method))
    parts = ["cost slices" if slices else "its own cost", f"aggregation {agg}" if agg != "none" else "no aggregation",
             spec.optimiser or "its own optimiser"]  # fmt: skip
    if "subpixel" in spec.options:
        sel = post["selection"].default
        parts.append(f"sub-pixel {sel}" if spec.options["subpixel"].default else f"integer (subpixel: {sel})")
    return " -> ".join([*parts, refine])


def _steps():
    """(kind, name, spec) of every registered aggregation step, sub-pixel fit and refinement step."""
    return (
        [("aggregation", n, s) for n, s in aggregation_specs().items()]
        + [("selection", n, s) for n, s in selection_specs().items()]
        + [("refinement", n, s) for n, s in refinement_specs().items()]
    )


def describe(markdown: bool = False) -> str:
    """Every method with every option, its default and its meaning (``stereomatch methods``)."""
    lines = []
    if markdown:
        lines += ["| cost | summary | range | options |", "|---|---|---|---|"]
        for c, cs in cost_specs().items():
            opts = ", ".join(f"`{c}.{k}={o.default!r}`" for k, o in cs.options.items()) or "—"
            lines.append(f"| `{c}` | {cs.summary} | [{cs.nominal_range()[0]:g}, {cs.nominal_range()[1]:g}] | {opts} |")
        lines.append("")
        lines += ["| step | kind | summary | options |", "|---|---|---|---|"]
        for kind, n, st in _steps():
            opts = ", ".join(f"`{n}.{k}={o.default!r}`" for k, o in st.options.items()) or "—"
            lines.append(f"| `{n}` | {kind} | {st.summary} | {opts} |")
        lines.append("")
        for m, spec in method_specs().items():
            lines += [
                f"**`{m}`** — {spec.summary} (costs: {', '.join(accepted_costs(m))})",
                "",
                "| option | default | allowed | meaning |",
                "|---|---|---|---|",
            ]
            lines += [f"| `{k}` | `{d}` | {a} | {doc} |" for k, d, a, doc in option_table(m)]
            lines += ["", f"Pipeline: {pipeline(m)}. Step defaults: {_post_summary(spec)}.", ""]
        return "\n".join(lines).rstrip() + "\n"
    for c, cs in cost_specs().items():
        opts = "".join(f"; {c}.{k} = {o.default!r}" for k, o in cs.options.items())
        lines.append(f"cost {c}: {cs.summary}{opts}")
    for kind, n, st in _steps():
        opts = "".join(f"; {n}.{k} = {o.default!r}" for k, o in st.options.items())
        lines.append(f"{kind} step {n}: {st.summary}{opts}")
    lines.append("")
    for m, spec in method_specs().items():
        tag = " [paper]" if spec.paper else (" [reference]" if spec.reference else "")
        lines.append(f"{m}{tag}: {spec.summary} (costs: {', '.join(accepted_costs(m))})")
        for k, d, a, doc in option_table(m):
            lines.append(f"    {k} = {d}  ({a})  — {doc}")
        lines.append(f"    pipeline: {pipeline(m)}")
        lines.append(f"    steps: {_post_summary(spec)}")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"
