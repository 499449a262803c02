"""DWAC: the paper's proposed cost, aggregated with several fixed window sizes.

The paper describes its method as "the cost function aggregated with fixed window sizes"
without giving the combination. Our interpretation: the pixel cost (SAD, MSE, or the NCC of
each window) is aggregated over several fixed square windows — 5, 11 and 21 by default (5, 9, 15 with NCC; chosen by
:mod:`stereomatch.tuning`) — each
normalised by its area (a window *mean*, so a large window does not dominate by its pixel
count), the normalised costs are combined by a weighted sum (equal weights by default), and the
winner takes all. The small window keeps depth edges and thin structures, the large one
disambiguates weak and repetitive texture; the sum lets a disparity win only when it is good at
every scale. It shares the cost and box-filter code with BM: with one window it *is* BM.
"""

from __future__ import annotations

import numpy as np

from ..costs import match_windowed
from ..spec import MethodSpec, Option, OptionError

OPTIONS = {
    "windows": Option((3, 9, 15), "the fixed window sides (odd); ncc needs each >= 3", kind="windows", unit="px"),
    "weights": Option(None, "weights of the windows (None: equal, summing to 1)", kind="floats"),
    "subpixel": Option(False, "sub-pixel refinement of the winner by the selection's fit", kind="bool"),
}


def _check(values, cost, prefix):
    if values["weights"] is not None and len(values["weights"]) != len(values["windows"]):
        raise OptionError(
            f"{prefix}.weights={list(values['weights'])!r}: needs one weight per window {list(values['windows'])!r}"
        )


def match_dwac(
    left: np.ndarray, right: np.ndarray, *, cost, ndisp: int, windows, weights, subpixel: bool
) -> np.ndarray:
    """DWAC disparity; (H, W) float64 inputs, (H, W) float32 output (see :func:`stereomatch.match`)."""
    return match_windowed(left, right, ndisp, cost, windows=windows, weights=weights, subpixel=subpixel)


SPEC = MethodSpec(
    name="dwac",
    summary="the paper's cost aggregated over several fixed windows (weighted sum of window means), WTA",
    match=match_dwac,
    options=OPTIONS,
    check=_check,
    memory=lambda h, w, ndisp: 120 * h * w,
    seconds_per_gd=20.0,
    # Chosen by stereomatch.tuning.
    cost_defaults={
        "sad": {"windows": (5, 11, 21)},
        "mse": {"windows": (5, 11, 21)},
        "ncc": {"windows": (3, 7, 11)},
        "census": {"windows": (5, 11, 21)},
    },  # fmt: skip
    tune_space={"windows": ((3, 9, 15), (3, 7, 11), (5, 9, 15), (3, 9, 21), (5, 11, 21))},
    paper=True,
    optimiser="winner takes all on the multi-window cost",
    order=5,
)
