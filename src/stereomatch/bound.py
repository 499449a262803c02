"""What a method function receives as ``cost``: a cost bound to its option values, its
aggregation step and its disparity selection's sub-pixel fit (:class:`Cost`,
:class:`BoundAggregation`, :class:`BoundSelection`), and the colour views of the pair
being matched (:class:`PairColour`). The specs they bind are :mod:`stereomatch.spec`'s; this
module imports none of them (a spec module re-exports these names).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # annotations only: at run time this module needs no spec
    from .spec import AggregationSpec, CostSpec, SelectionSpec

__all__ = ["BoundAggregation", "BoundSelection", "Cost", "PairColour", "Step"]


@dataclasses.dataclass(frozen=True)
class BoundAggregation:
    """An aggregation step with its option values bound."""

    spec: AggregationSpec
    params: Mapping[str, Any]


#: The 0.3 name of :class:`BoundAggregation`.
Step = BoundAggregation


@dataclasses.dataclass(frozen=True)
class BoundSelection:
    """A sub-pixel fit of the disparity selection with its option values bound."""

    spec: SelectionSpec
    params: Mapping[str, Any]

    def fit(self, disp, c_prev, c_best, c_next) -> np.ndarray:
        """The integer winners ``disp`` refined from their neighbouring costs: (H, W) float32."""
        return self.spec.fit(disp, c_prev, c_best, c_next, **self.params)


@dataclasses.dataclass(frozen=True)
class Cost:
    """A cost with its option values bound: what a method function receives as ``cost``.

    ``aggregation`` (a bound :class:`AggregationSpec`, or None) aggregates every slice the cost
    yields; an aggregated integer cost is no longer integer (:attr:`integer`)."""

    spec: CostSpec
    params: Mapping[str, Any]
    aggregation: BoundAggregation | None = None
    #: the sub-pixel fit of the selection (None: the parabola, :func:`stereomatch.disparity.subpixel_parabola`)
    selection: BoundSelection | None = None
    #: the colour views of the gray pair being matched (:meth:`with_views`)
    views: PairColour | None = dataclasses.field(default=None, compare=False, repr=False)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def wants_colour(self) -> bool:
        """Whether the cost or its aggregation step reads colour views (its ``colour`` option on)."""
        own = self.spec.colour and bool(self.params.get("colour"))
        agg = self.aggregation
        return own or (agg is not None and agg.spec.colour and bool(agg.params.get("colour")))

    def with_views(self, left, right, colour) -> Cost:
        """This cost knowing the colour views ``colour = (left_rgb, right_rgb)`` of the gray
        pair ``(left, right)`` (and of its mirror image, the right view's match)."""
        return dataclasses.replace(self, views=PairColour(left, right, *colour))

    def _colour_of(self, left, right):
        if not self.wants_colour:
            return None
        found = None if self.views is None else self.views.of(left, right)
        if found is None:
            raise ValueError(
                f"cost {self.name}: the colour option needs the colour views of the pair the method compares "
                "(match(..., colour=(left_rgb, right_rgb))); this method compares other views "
                "(feature stacks, a pyramid level or a shifted pair)"
            )
        return found

    def subpixel(self, disp, c_prev, c_best, c_next) -> np.ndarray:
        """The integer winners refined by this cost's selection (:attr:`selection`; the parabola
        when none is bound): (H, W) float32."""
        if self.selection is None:
            from .disparity import subpixel_parabola

            return subpixel_parabola(disp, c_prev, c_best, c_next)
        return self.selection.fit(disp, c_prev, c_best, c_next)

    @property
    def range(self) -> tuple[float, float]:
        """(lo, hi) of this cost's values with its bound options."""
        return self.spec.range_of(self.params)

    @property
    def integer(self) -> bool:
        """Whether the slices take integer values only (an integer cost, not aggregated)."""
        return self.spec.integer and self.aggregation is None

    def slices(self, left, right, ndisp: int, windows: Sequence[int] = (1,), weights=None):
        """The cost slices (see :attr:`CostSpec.slices`) with this cost's options, each one
        aggregated by :attr:`aggregation` where there is one."""
        for w in windows:
            if w < self.spec.min_window:
                raise ValueError(f"cost {self.name} needs a window of at least {self.spec.min_window}, got {w}")
        rgb = self._colour_of(left, right)
        raw = self.spec.slices(left, right, ndisp, tuple(windows), weights, **self.params,
                               **({"views": rgb} if self.spec.colour else {}))  # fmt: skip
        if self.aggregation is None:
            return raw
        agg = self.aggregation.spec
        aggregate = agg.prepare(left, right, **self.aggregation.params, **({"views": rgb} if agg.colour else {}))
        return ((d, aggregate(d, c)) for d, c in raw)


@dataclasses.dataclass(frozen=True, eq=False)
class PairColour:
    """The colour views of one gray pair: which (H, W, 3) float64 views belong to which gray
    (H, W) views, so that a cost finds the colour of the pair a method hands it."""

    left: np.ndarray
    right: np.ndarray
    left_rgb: np.ndarray
    right_rgb: np.ndarray

    def of(self, left, right) -> tuple[np.ndarray, np.ndarray] | None:
        """The colour views of the gray ``(left, right)``: this pair's, its mirror image's (the
        right view as reference, both flipped left to right), or None for other views."""
        left, right = np.asarray(left), np.asarray(right)
        if left.shape != self.left.shape or right.shape != self.right.shape:
            return None

        def same(a, b):  # a method may hand the views on as float32
            return bool(np.all(np.abs(a - b) <= 1e-3))

        if same(left, self.left) and same(right, self.right):
            return self.left_rgb, self.right_rgb
        if same(left, self.right[:, ::-1]) and same(right, self.left[:, ::-1]):
            return self.right_rgb[:, ::-1], self.left_rgb[:, ::-1]
        return None
