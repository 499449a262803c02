"""What the local methods built from a pixel cost and an aggregation step share: their options
and their match (the cost over its pixel window, each slice aggregated by the method's default
``aggregation`` step, the winner with a sub-pixel parabola). Each method module sets only its
step, its defaults and its tune space."""

from __future__ import annotations

from ..costs import cost_slices, match_windowed
from ..disparity import winners_both_views
from ..spec import Option

OPTIONS = {
    "window": Option(None, "window of the pixel cost before the aggregation (odd; None: the cost's pixel window)",
                     kind="window", unit="px"),
    "subpixel": Option(True, "sub-pixel refinement of the winner by the selection's fit", kind="bool"),
}  # fmt: skip


def match_pixel_aggregated(left, right, *, cost, ndisp, window, subpixel):
    """The pixel cost, aggregated by the bound cost's aggregation step, winner takes all; (H, W)
    float64 inputs, (H, W) float32 output (see :func:`stereomatch.match`)."""
    window = cost.spec.pixel_window if window is None else window
    return match_windowed(left, right, ndisp, cost, windows=(window,), subpixel=subpixel)


def match_pixel_aggregated_both(left, right, *, cost, ndisp, window, subpixel):
    """Both views' maps from one stream of slices (:func:`~stereomatch.disparity.winners_both_views`)
    when the aggregation step bounds the regions of both views alike (``symmetric``) or there is
    none; otherwise the left map and None (the right map then comes from the mirrored pair)."""
    agg = cost.aggregation
    if agg is not None and not agg.spec.symmetric:
        return match_pixel_aggregated(left, right, cost=cost, ndisp=ndisp, window=window, subpixel=subpixel), None
    window = cost.spec.pixel_window if window is None else window
    return winners_both_views(
        cost_slices(left, right, ndisp, cost, windows=(window,)), left.shape, subpixel=subpixel, fit=cost.subpixel
    )
