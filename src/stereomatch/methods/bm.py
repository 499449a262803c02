"""Block matching: window cost, winner takes all.

The window mean of the chosen cost (see :mod:`stereomatch.costs`) at every disparity, and the
disparity of least cost.

Default window per cost, chosen by the leave-one-scene-out procedure of
:mod:`stereomatch.tuning` on the five visible MiddEval3 Q scenes (README, "How the defaults
were chosen"): SAD 27, MSE 21, NCC 9, census 15 (held-out mean bad-2 nonocc 28.8, 27.4, 16.1,
10.6 %); the option's own default, 9 × 9, is the size the benchmark compares with
``cv2.StereoBM``. Larger windows trade foreground fattening for fewer errors in weak texture;
DWAC combines several sizes.
"""

from __future__ import annotations

import numpy as np

from ..costs import match_windowed
from ..spec import MethodSpec, Option

OPTIONS = {
    "window": Option(9, "side of the square matching window (odd)", kind="window", unit="px"),
    "subpixel": Option(
        False, "sub-pixel refinement of the winner by the selection's fit (off: faithful to the paper)", kind="bool"
    ),
    "reference": Option(
        False, "sad/mse: use the streamed cost slices instead of the fused compiled kernel", kind="bool", hook=True
    ),
}

# Rows per parallel band of the fused kernel (each band re-primes its column sums).
_BAND = 32


def match_bm(
    left: np.ndarray, right: np.ndarray, *, cost, ndisp: int, window: int, subpixel: bool, reference: bool
) -> np.ndarray:
    """BM disparity; (H, W) float64 inputs, (H, W) float32 output (see :func:`stereomatch.match`).

    SAD and MSE without sub-pixel refinement or an aggregation step run in a fused compiled
    kernel (:func:`stereomatch._kernels.block_wta`) that never materialises a cost slice; the
    streamed numpy/OpenCV path (``reference=True``, and always for NCC, ``subpixel`` or a cost
    with an aggregation step, which acts on the slices) is its reference.
    Both minimise the same window cost; they can differ only where two disparities tie to
    within float rounding.
    """
    if cost.name in ("sad", "mse") and cost.aggregation is None and not subpixel and not reference:
        from .._kernels import block_wta

        # 8-bit grey levels (the paper's images at scale 1) sum exactly in int32.
        exact = all(a.min() >= 0 and a.max() <= 255 and np.array_equal(a, np.round(a)) for a in (left, right))
        lf, rf = (np.ascontiguousarray(a, dtype=np.int32 if exact else np.float64) for a in (left, right))
        return block_wta(lf, rf, ndisp, window, cost.name == "mse", _BAND).astype(np.float32)
    return match_windowed(left, right, ndisp, cost, windows=(window,), subpixel=subpixel)


SPEC = MethodSpec(
    name="bm",
    summary="block matching: window cost, winner takes all",
    match=match_bm,
    options=OPTIONS,
    memory=lambda h, w, ndisp: 80 * h * w,  # a few (H, W) float32 buffers; no volume
    seconds_per_gd=5.0,
    # Chosen by stereomatch.tuning on the five MiddEval3 Q scenes (README, "How the defaults were chosen").
    # chosen by stereomatch.tuning on all 21 protocol scenes (benchmarks/results/defaults-all.json)
    cost_defaults={"sad": {"window": 21}, "mse": {"window": 15}, "ncc": {"window": 9}, "census": {"window": 15}},
    tune_space={"window": (3, 5, 7, 9, 11, 15, 21, 27, 33)},
    paper=True,
    # the combinations the evaluation protocol reports (their rank in its tables)
    protocol={"+cbca-census": 5},
    optimiser="winner takes all on the window cost",
    order=0,
)
