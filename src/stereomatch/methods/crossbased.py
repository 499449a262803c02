"""Cross-based local stereo (Zhang, Lu & Lu, IEEE TCSVT 2009), refined as Mei et al. (2011) do:
the pixel cost aggregated over each pixel's colour-bounded cross
(:mod:`stereomatch.aggregation.cbca`), the winner takes all with a sub-pixel parabola, then the
refinement of the semi-global methods (left-right check telling occlusions from mismatches,
speckles, region voting, the fill, a median).

A local method like BM whose support adapts to the image: where BM's square window straddles a
depth edge, the cross stops at the colour edge that usually comes with it. The knobs of the
cross (``cbca.intensity``, ``cbca.arm``, ``cbca.iterations``) are the aggregation step's;
this module only sets their defaults for this method and the pixel window of the cost.
"""

from __future__ import annotations

from ..costs import match_windowed
from ..spec import MethodSpec, Option
from .semiglobal import REFINE, REFINE_GRIDS

OPTIONS = {
    "window": Option(None, "window of the pixel cost before the crosses (odd; None: the cost's pixel window)",
                     kind="window", unit="px"),
    "subpixel": Option(True, "parabola refinement of the winner", kind="bool"),
}  # fmt: skip


def match_crossbased(left, right, *, cost, ndisp, window, subpixel):
    """Cross-based local disparity; (H, W) float64 inputs, (H, W) float32 output (see
    :func:`stereomatch.match`; the ``aggregation`` option is ``cbca`` by default here)."""
    window = cost.spec.pixel_window if window is None else window
    return match_windowed(left, right, ndisp, cost, windows=(window,), subpixel=subpixel)


SPEC = MethodSpec(
    name="crossbased",
    summary="cross-based local stereo (Zhang et al. 2009): pixel cost, CBCA crosses, WTA, SGM's refinement",
    match=match_crossbased,
    options=OPTIONS,
    memory=lambda h, w, ndisp: 140 * h * w,  # slices, winners, both views' arms, the sums of one slice
    seconds_per_gd=40.0,
    post_defaults={"aggregation": "cbca", "refine": REFINE, "cbca.iterations": 4},
    tune_space={
        "cbca.intensity": (10.0, 20.0, 30.0),
        "cbca.arm": (9, 17, 25),
        "cbca.iterations": (1, 2, 4),
        **REFINE_GRIDS,
    },  # fmt: skip
    order=12,
)
