"""The one registry: method, cost and step names -> their specs (discovered through entry points
by :mod:`stereomatch.discovery`, whose lookups it re-exports), their options (checked by
:mod:`stereomatch.options`, re-exported here), their memory and time models, and matching.

:func:`match` checks the inputs (:mod:`stereomatch.match_checks`) and every option against its
spec once, fills in the defaults and dispatches, strip by strip with ``bands``
(:mod:`stereomatch.bands`), over any disparity range (:mod:`stereomatch.disparity_range`).
:func:`check_options` is the same check without images (config validation).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from . import discovery
from .bands import band_height, band_rows, run_in_bands
from .discovery import (  # noqa: F401 - re-exported: the registry's lookups are discovery's
    AGGREGATION_GROUP,
    BUILTIN_PACKAGE,
    COST_GROUP,
    METHOD_GROUP,
    REFINEMENT_GROUP,
    _aggregations,
    _costs,
    _methods,
    _refinements,
    _reload,
    aggregation_spec,
    aggregation_specs,
    bind_cost,
    cost_spec,
    cost_specs,
    refinement_spec,
    refinement_specs,
    selection_spec,
    selection_specs,
)
from .disparity_range import disparity_search, shift_right, unshift_right_map
from .match_checks import check_colour, check_pair, checked_result
from .options import (  # noqa: F401 - re-exported: the registry's option checks are options'
    _own,
    _owners,
    accepted_costs,
    check_options,
    legacy_names,
    method_options,
    method_spec,
    method_specs,
    normalize_options,
    owned_options,
    post_options,
    user_options,
)
from .spec import Option, OptionError

__all__ = [
    "Option",
    "OptionError",
    "METHODS",
    "COSTS",
    "PAPER_METHODS",
    "PAPER_COSTS",
    "match",
    "match_result",
    "MatchResult",
    "disparity_search",
    "method_options",
    "method_spec",
    "cost_spec",
    "bind_cost",
    "check_options",
    "normalize_options",
    "owned_options",
    "legacy_names",
    "user_options",
    "memory_needed",
    "protocol_combinations",
    "seconds_needed",
    "accepted_costs",
    "post_options",
    "cost_specs",
    "method_specs",
    "aggregation_spec",
    "aggregation_specs",
    "refinement_spec",
    "refinement_specs",
    "selection_spec",
    "selection_specs",
]

_NAMES = ("METHODS", "COSTS", "PAPER_METHODS", "PAPER_COSTS")


def __getattr__(name: str):
    # METHODS, COSTS, PAPER_METHODS, PAPER_COSTS: registered names, the paper's first in the
    # paper's order. Computed on first use, so importing the package loads no method module.
    if name in _NAMES:
        return dict(zip(_NAMES, discovery.names(discovery._methods())))[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def protocol_combinations() -> list[str]:
    """The combinations beyond the paper that the evaluation protocol reports, from the methods'
    :attr:`~stereomatch.spec.MethodSpec.protocol` tags, in their published order:
    ``"sgm-census"``, ``"sgm+cbca-census"`` (a method with an aggregation step held fixed)."""
    tagged = [(rank, f"{m}{suffix}" if suffix.startswith("+") else f"{m}-{suffix}")
              for m, spec in discovery._methods().items() for suffix, rank in spec.protocol.items()]  # fmt: skip
    return [label for _, label in sorted(tagged)]


#: Bytes per pixel :func:`match` itself holds besides the method and the steps: the map and its
#: copies, the labels.
_MATCH_BYTES_PER_PIXEL = 24


def memory_needed(method: str, values: Mapping[str, Any], h: int, w: int, ndisp: int,
                  cost: str | None = None) -> int:  # fmt: skip
    """Peak bytes of :func:`match` with the checked option ``values`` (:func:`check_options`) on
    an (h, w) pair: the method's model with the options it reads, its aggregation step's, the
    largest refinement step's, and the map's own. An upper bound (a test holds it against the
    measured peak of fresh processes): the budget check, ``stereomatch plan`` and Snakemake's
    ``mem_mb`` use it. ``cost`` (the cost's name) tightens the bound of a method whose model
    depends on the cost (SGM's 16-bit sums for census); without it the model assumes the
    largest."""
    spec = method_spec(method)
    hs = band_height(h, values.get("bands", 1), values.get("band_overlap", 0))  # the rows one method call sees
    bound = bind_cost(cost, values) if cost is not None and "cost" in spec.memory_options else None
    need = spec.memory_of(hs, w, ndisp, values, bound)
    if values.get("aggregation", "none") != "none":
        need += aggregation_spec(values["aggregation"]).memory(hs, w)
    steps = [refinement_spec(r) for r in values.get("refine", ())]
    need += max((st.memory(h, w, ndisp) for st in steps), default=0)
    return int(need + _MATCH_BYTES_PER_PIXEL * h * w)


def seconds_needed(method: str, values: Mapping[str, Any], h: int, w: int, ndisp: int,
                   cost: str | None = None) -> float:  # fmt: skip
    """Estimated seconds of :func:`match` on one core of the reference machine: the method's
    model (with ``cost``'s rate where the method's depends on the cost), its aggregation step
    per slice cell, and each refinement step (a second run of the method and its aggregation
    for a right map it cannot give from one computation, or what its ``match_both`` costs beyond
    one run, a stream of the slices for a step that
    reads costs)."""
    spec = method_spec(method)
    gd = h * w * ndisp / 1e9
    agg = values.get("aggregation", "none")
    per_run = spec.estimate_seconds(h, w, ndisp, cost)
    per_run += aggregation_spec(agg).seconds_per_gd * gd if agg != "none" else 0
    strips = band_rows(h, values.get("bands", 1), values.get("band_overlap", 0))
    per_run *= sum(hi - lo for lo, hi, _, _ in strips) / h  # the overlapping rows are matched twice
    total = per_run
    for r in values.get("refine", ()):
        st = refinement_spec(r)
        total += st.seconds_per_mp * h * w / 1e6
        if st.needs_right_map:
            total += per_run * (1.0 if spec.match_both is None else spec.match_both_runs)
        if st.reads_costs:
            total += _SLICE_SECONDS_PER_GD * gd + (aggregation_spec(agg).seconds_per_gd * gd if agg != "none" else 0)
    return float(total)


#: One stream of window-cost slices, seconds per GD (a BM run without its winner-takes-all).
_SLICE_SECONDS_PER_GD = 5.0


def match(left: np.ndarray, right: np.ndarray, *, method: str, cost: str, ndisp: int | None = None,
          disparity_range: tuple[int, int] | None = None, colour=None, **options) -> np.ndarray:  # fmt: skip
    """Disparity of the left view by ``method`` with matching ``cost``.

    Parameters
    ----------
    left, right : (H, W) ndarray of float
        Rectified gray views as :func:`stereomatch.preprocess.to_gray` returns them (float64,
        grey levels in [0, 255]).
    method : str
        A registered method (:data:`METHODS`; the paper's: 'bm', 'bmdp', 'bp', 'gf', 'hog',
        'dwac').
    cost : str
        A registered cost the method accepts (:data:`COSTS`; the paper's: 'sad', 'mse', 'ncc').
    ndisp : int, optional
        Disparities searched: 0 .. ndisp - 1, with ``x_right = x - d``; 1 <= ndisp < W.
    disparity_range : (int, int), optional
        Instead of ``ndisp``: the disparities dmin .. dmax (inclusive; negative allowed, as
        OpenCV's ``minDisparity`` and Pandora's range), fewer than W of them.
    colour : (ndarray, ndarray), optional
        The views in colour, (H, W, 3) grey-level units [0, 255], beside the gray ``left`` and
        ``right``: the methods that use colour (``MethodSpec.colour``, e.g. PatchMatch's support
        weights and pixel cost) read them; the others match the gray views as always.
    **options
        Method options and the costs' options (``stereomatch methods`` lists them with their
        defaults and allowed values); an unknown option or a bad value is an error.

    Returns
    -------
    (H, W) ndarray of float32
        Left disparity, pixels, in [0, ndisp) (or [dmin, dmax + 1)); NaN marks pixels a method
        leaves invalid (the paper's six methods are dense).

    Raises
    ------
    KeyError
        Unknown method, cost or option.
    ValueError
        Bad shapes, NaN/inf pixels, ndisp out of range, or a bad option value
        (:class:`~stereomatch.spec.OptionError`, naming the option); or a method's result that is
        not a disparity map of the image (wrong shape, not real numbers, values outside
        [0, ndisp), no valid pixel), naming the method.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> right = rng.uniform(0, 255, (40, 60))
    >>> left = np.roll(right, 4, axis=1)          # every pixel at disparity 4
    >>> d = match(left, right, method="bm", cost="sad", ndisp=8)
    >>> int(np.median(d[:, 10:]))
    4
    """
    return _run(left, right, method, cost, ndisp, options, disparity_range=disparity_range, colour=colour).disparity


@dataclasses.dataclass(frozen=True)
class MatchResult:
    """What :func:`match_result` returns.

    Attributes
    ----------
    disparity : (H, W) ndarray of float32
        The left map, as :func:`match` returns it (NaN invalid).
    validity : (H, W) ndarray of uint8
        Each pixel's provenance through the refinement chain (:mod:`stereomatch.refinement`):
        0 valid (the method's own disparity), 1 occluded, 2 mismatched, 3 invalid (left so by
        the method), 4 / 5 / 6 filled by a step after it had been occluded / mismatched /
        invalid, 7 no input value (``nodata``: the left view's pixels without a value, as
        :func:`stereomatch.io.read_view` finds them). Pandora's validity bits say the same.
    right : (H, W) ndarray of float32 or None
        The right view's map (``x_left = x_right + d``) where a step needed it (``lr_check``)
        or ``confidence`` was asked for.
    confidence : (H, W) ndarray of float32 or None
        With ``confidence=True``: :func:`stereomatch.confidence.combined`, the product of the
        left-right agreement ``exp(-|d - d_R(x - d)|)`` and the peak ratio of the cost at the
        chosen disparity (its slices aggregated over :data:`AMBIGUITY_WINDOW`, or the cost's
        own aggregation), times 0.5 at pixels a step filled; in [0, 1]. Free of learning;
        sparsification by it (keep the most confident pixels) is the intended use
        (:func:`stereomatch.confidence.sparsification`; its AUCs: benchmarks/results/protocol.md).
    confidence_parts : dict of str to (H, W) ndarray of float32, or None
        With ``confidence=True``: its two factors, ``"lr"`` and ``"pkrn"``, before the halving
        (``"lr"`` only, and the confidence that alone, for a method's own built-in cost).
    """

    disparity: np.ndarray
    validity: np.ndarray
    right: np.ndarray | None = None
    confidence: np.ndarray | None = None
    confidence_parts: dict[str, np.ndarray] | None = None


def match_result(left: np.ndarray, right: np.ndarray, *, method: str, cost: str, ndisp: int | None = None,
                 disparity_range: tuple[int, int] | None = None, confidence: bool = False,
                 nodata: np.ndarray | None = None, colour=None, **options) -> MatchResult:  # fmt: skip
    """:func:`match` with what a user of the map needs beside it: the validity of every pixel,
    the right view's map where one was computed, and optionally a confidence (a second run of
    the method on the mirrored pair where it gives no right map from one computation).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> right = rng.uniform(0, 255, (40, 60))
    >>> left = np.roll(right, 4, axis=1)
    >>> r = match_result(left, right, method="bm", cost="sad", ndisp=8, refine=["lr_check"], confidence=True)
    >>> int(np.median(r.disparity[:, 10:])), int(r.validity[20, 30]), float(r.confidence[20, 30])
    (4, 0, 1.0)
    """
    if nodata is not None:
        nodata = np.asarray(nodata)
        if nodata.dtype != bool or nodata.shape != np.shape(left):
            raise ValueError(f"nodata must be an (H, W) bool mask of the left view, got {nodata.dtype} {nodata.shape}")
    out = _run(left, right, method, cost, ndisp, options, want_confidence=bool(confidence), colour=colour,
               disparity_range=disparity_range)  # fmt: skip
    if nodata is None or not nodata.any():
        return out
    from .refinement import INVALID_INPUT

    disp, labels = out.disparity.copy(), out.validity.copy()
    disp[nodata], labels[nodata] = np.nan, INVALID_INPUT
    conf = None if out.confidence is None else np.where(nodata, np.float32(0), out.confidence)
    parts = None if out.confidence_parts is None else {
        k: np.where(nodata, np.float32(0), v) for k, v in out.confidence_parts.items()}  # fmt: skip
    return MatchResult(disp, labels, out.right, conf, parts)


#: The window (px) the cost slices are averaged over for the peak ratio of a confidence, where
#: the cost has no aggregation of its own (a pixelwise cost's curve is too noisy to rank).
AMBIGUITY_WINDOW = 5


def _confidence(final, labels, left, right, bound, ndisp, right_map):
    from .confidence import combined, lr_agreement, peak_ratio
    from .refinement import FILLED_OCCLUSION

    lr = lr_agreement(final, right_map)
    parts = {"lr": lr}
    conf = lr.copy()
    if bound.spec.slices is not None:  # a method's own built-in cost has no slices to rank
        window = 1 if bound.aggregation is not None else max(AMBIGUITY_WINDOW, bound.spec.min_window) | 1
        parts["pkrn"] = peak_ratio(bound.slices(left, right, ndisp, windows=(window,)), final, float(bound.range[0]))
        conf = combined(lr, parts["pkrn"])
    conf[labels >= FILLED_OCCLUSION] *= np.float32(0.5)
    return conf, parts


def _run(left, right, method: str, cost: str, ndisp: int | None, options: Mapping[str, Any],
         want_confidence: bool = False, disparity_range=None, colour=None) -> MatchResult:  # fmt: skip
    spec = method_spec(method)
    cost_spec(cost)
    dmin, ndisp = disparity_search(ndisp, disparity_range, np.shape(left)[1] if np.ndim(left) == 2 else 0)
    left, right, ndisp = check_pair(left, right, ndisp)
    colour = check_colour(colour, left.shape)
    values = check_options(method, options, cost=cost, shape=left.shape)
    bound = bind_cost(cost, values)
    step_colour = [r for r in values["refine"] if _own(values, r).get("colour")]  # steps with colour on
    if (bound.wants_colour or step_colour) and colour is None:
        who = f"refinement step {step_colour[0]!r}" if step_colour else f"cost {cost!r} (or its aggregation)"
        raise ValueError(f"{who}: its colour option needs the colour views: match(..., colour=(left_rgb, right_rgb))")
    if not (spec.colour or bound.wants_colour or step_colour):  # nothing of this match reads colour
        colour = None
    if dmin:  # search dmin .. dmax as 0 .. ndisp - 1 against the shifted right view
        right = shift_right(right, dmin)
        colour = None if colour is None else (colour[0], shift_right(colour[1], dmin))
    if "memory_budget" not in spec.options:  # the methods with a budget option check it themselves
        from .memory import check_budget

        check_budget(method, left.shape, ndisp, memory_needed(method, values, *left.shape, ndisp, cost), None)
    own = {k: values[k] for k in spec.options}
    right_map = None
    wants_right = "lr_check" in values["refine"] or want_confidence
    bands, overlap = values["bands"], values["band_overlap"]

    def method_map(fn, a, b, rgb=colour):  # the colour views, where the method or cost reads them, strip alike
        def strip(x, y, *c):
            extra = {"colour": c or None} if spec.colour else {}
            strip_cost = bound.with_views(x, y, c) if c and bound.wants_colour else bound
            return fn(x, y, cost=strip_cost, ndisp=ndisp, **extra, **own)

        return run_in_bands(strip, [a, b, *(rgb or ())], bands, overlap)

    if wants_right and spec.match_both is not None:  # both maps from one computation
        disp, right_map = method_map(spec.match_both, left, right)
        if right_map is not None:  # None: not from this computation after all (the mirrored run below)
            right_map = checked_result(right_map, f"method {method!r}", left.shape, ndisp, "right map")
    else:
        disp = method_map(spec.match, left, right)
    disp = checked_result(disp, f"method {method!r}", left.shape, ndisp)

    def right_map_on_demand():  # the right view's map, computed on first use
        nonlocal right_map
        if right_map is None:  # the same method on the mirrored pair, right as reference
            flipped = None if colour is None else (np.fliplr(colour[1]).copy(), np.fliplr(colour[0]).copy())
            mirrored = method_map(spec.match, np.fliplr(right).copy(), np.fliplr(left).copy(), flipped)
            right_map = np.fliplr(checked_result(mirrored, f"method {method!r}", left.shape, ndisp, "right map"))
        return right_map

    from .refinement import RefineState, run

    def checked(step: str, out):  # every step's map is checked as the method's is
        return checked_result(out, f"refinement step {step!r} (after method {method!r})", left.shape, ndisp)

    if colour is not None and bound.wants_colour:  # the steps that read costs see the colour too
        bound = bound.with_views(left, right, colour)
    state = RefineState.start(disp, left, right, bound, ndisp, right_map_on_demand, colour)
    steps = {r: _own(values, r) for r in values["refine"]}
    final = np.ascontiguousarray(run(state, list(steps), steps, check=checked), dtype=np.float32)
    conf = parts = None
    if want_confidence:
        conf, parts = _confidence(final, state.labels, left, right, bound, ndisp, right_map_on_demand())
    right_out = None if right_map is None else np.ascontiguousarray(right_map, np.float32)
    if dmin:
        final = final + np.float32(dmin)
        right_out = None if right_out is None else unshift_right_map(right_out, dmin)
    return MatchResult(final, state.labels.copy(), right_out, conf, parts)
