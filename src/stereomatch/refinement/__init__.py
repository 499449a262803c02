"""Refinement steps (:class:`stereomatch.spec.RefinementSpec`): what runs on a disparity map after
any method, in the order of the ``refine`` option, registered under the entry-point group
``stereomatch.refinements`` like the methods and costs.

The paper's six methods run none by default (the paper has none); the semi-global methods run
Hirschmüller's (PAMI 2008) and Mei et al.'s (2011) refinement: ``lr_check`` (tells occlusions from
mismatches), ``speckle`` (small connected regions removed), ``fill`` (occlusions from the
background, mismatches from the median of the valid neighbours along 16 directions) and
``median``. ``subpixel`` (a parabola through the cost at d - 1, d, d + 1) is for methods that
give integer disparities.

Every step reads and updates one :class:`RefineState`: the map (NaN = invalid) and, for each
invalid pixel, why it is invalid (:data:`OCCLUDED`, :data:`MISMATCHED` or :data:`INVALID`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

__all__ = ["VALID", "OCCLUDED", "MISMATCHED", "INVALID", "RefineState", "run"]

#: Labels of :attr:`RefineState.labels`.
VALID, OCCLUDED, MISMATCHED, INVALID = 0, 1, 2, 3


@dataclasses.dataclass
class RefineState:
    """A map under refinement.

    Attributes
    ----------
    disp : (H, W) ndarray of float32
        Disparities, pixels; NaN = invalid.
    labels : (H, W) ndarray of uint8
        :data:`VALID`, or why a pixel is invalid: :data:`OCCLUDED` (no right pixel sees it),
        :data:`MISMATCHED` (a wrong match: the left-right check or a filter removed it),
        :data:`INVALID` (left invalid by the method).
    left, right : (H, W) ndarray of float64
        The views the method matched.
    cost : stereomatch.spec.Cost
        The bound cost the method used (steps that read costs use it).
    ndisp : int
    right_map : callable
        ``right_map() -> (H, W) float32``: the right view's disparity map (computed once, on
        first use).
    """

    disp: np.ndarray
    labels: np.ndarray
    left: np.ndarray
    right: np.ndarray
    cost: Any
    ndisp: int
    right_map: Callable[[], np.ndarray]

    @classmethod
    def start(cls, disp, left, right, cost, ndisp, right_map) -> RefineState:
        disp = np.ascontiguousarray(disp, np.float32).copy()
        labels = np.where(np.isnan(disp), INVALID, VALID).astype(np.uint8)
        return cls(disp, labels, left, right, cost, ndisp, right_map)

    def replace(self, disp: np.ndarray) -> None:
        """A step's new map in which it filled pixels: every pixel with a disparity is valid."""
        self.disp = disp
        self.labels[~np.isnan(disp)] = VALID

    def invalidate(self, mask: np.ndarray, label: int) -> None:
        """Mark the valid pixels of ``mask`` invalid with ``label``."""
        mask = mask & (self.labels == VALID)
        self.disp[mask] = np.nan
        self.labels[mask] = label


def run(state: RefineState, steps: Sequence[str], values: dict, check: Callable | None = None) -> np.ndarray:
    """Apply the named steps in order (their options from ``values``); the final map.

    ``check(step, disp) -> disp``, when given, sees each step's map as the step leaves it and
    returns it as float32 or raises (:func:`stereomatch.match` refuses a map that is not a
    disparity map of the image, or has no valid pixel left, naming the step). Pixels a step
    made invalid by writing NaN itself are labelled :data:`INVALID`."""
    from ..registry import refinement_spec

    for name in steps:
        spec = refinement_spec(name)
        spec.apply(state, **{k: values[k] for k in spec.options})
        if check is not None:
            state.disp = np.ascontiguousarray(check(name, state.disp), np.float32)
        state.labels[np.isnan(state.disp) & (state.labels == VALID)] = INVALID
    return state.disp
