"""An example sub-pixel fit of the disparity selection: the parabola's offset rounded to a fixed
number of steps per pixel, as OpenCV's StereoSGBM reports its disparities (16 steps, int16
fixed point), so that a map compares with OpenCV's at the same resolution:

    options:
      sgm: {selection: fixedpoint, fixedpoint.steps: 16}
"""

from __future__ import annotations

import numpy as np

from stereomatch.disparity import subpixel_parabola
from stereomatch.spec import Option, SelectionSpec


def fit(disp, c_prev, c_best, c_next, steps):
    """The parabola's vertex, rounded to ``1 / steps`` px: (H, W) float32."""
    refined = subpixel_parabola(disp, c_prev, c_best, c_next)
    return (np.rint(refined * steps) / steps).astype(np.float32)


SPEC = SelectionSpec(
    name="fixedpoint",
    summary="the parabola's vertex rounded to 1/steps px (OpenCV's 1/16 fixed point)",
    fit=fit,
    options={"steps": Option(16, "sub-pixel steps per pixel", kind="int", lo=1, hi=256)},  # fixedpoint.steps
)
