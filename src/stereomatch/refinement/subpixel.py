"""Sub-pixel refinement of integer disparities by the selection's fit (``selection``: the vertex of
the parabola by default) of the cost at d - 1, d, d + 1 (the cost the method used, on the gray
views, its slices taken over a ``subpixel.window`` box and the configured aggregation step).

For methods that give integer disparities (the semi-global methods refine from their own
aggregated costs: their ``subpixel`` option). Pixels whose disparity is not an integer, at the
ends of the range, or whose three costs are not convex keep their value.
"""

from __future__ import annotations

import numpy as np

from ..spec import Option, RefinementSpec

__all__ = ["refine", "SPEC"]


def refine(disp, left, right, cost, ndisp: int, window: int) -> np.ndarray:
    """(H, W) float32: ``disp`` with its integer disparities refined (streams the slices) by
    the cost's selection (:meth:`~stereomatch.spec.Cost.subpixel`: the parabola by default)."""
    disp = np.asarray(disp, np.float32)
    integral = ~np.isnan(disp) & (disp == np.rint(disp))
    d0 = np.where(integral, disp, -10).astype(np.int64)
    c_prev, c_best, c_next = (np.full(disp.shape, np.inf, np.float32) for _ in range(3))
    for d, c in cost.slices(left, right, ndisp, (max(window, cost.spec.min_window),)):
        for target, offset in ((c_prev, 1), (c_best, 0), (c_next, -1)):
            at = d0 == d + offset
            target[at] = c[at]
    out = cost.subpixel(np.where(integral, disp, 0), c_prev, c_best, c_next)
    return np.where(integral, out, disp).astype(np.float32)


def apply(state, window):
    """The refinement step."""
    state.disp = refine(state.disp, state.left, state.right, state.cost, state.ndisp, window)


SPEC = RefinementSpec(
    name="subpixel",
    summary="the selection's sub-pixel fit (parabola by default) of the cost at d - 1, d, d + 1, integer disparities",
    apply=apply,
    options={"window": Option(5, "subpixel only: box window of the costs fitted", kind="window", unit="px")},
    reads_costs=True,
    # three cost images and the streamed slice with its window sums
    memory=lambda h, w, ndisp: 40 * h * w,
    # the 0.3 spellings, deprecated
    legacy={"subpixel_window": "window"},
    order=5,
)
