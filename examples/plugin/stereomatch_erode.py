"""An example refinement step: trim the edges of the invalid regions before they are filled.

The pixels next to a hole that the left-right check opened are the least reliable of the map
(the match that failed there usually failed a pixel or two beside it as well). This step marks
the valid pixels within ``erode.width`` pixels of an invalid one invalid too, labelled
mismatched, so that a later ``fill`` or ``vote`` decides them from their surroundings:

    refine: [lr_check, erode, vote, fill, median]
"""

from __future__ import annotations

import cv2
import numpy as np

from stereomatch.refinement import MISMATCHED
from stereomatch.spec import Option, RefinementSpec


def apply(state, width):
    """The step: ``state`` is a :class:`stereomatch.refinement.RefineState`."""
    if width == 0:
        return
    valid = (~np.isnan(state.disp)).astype(np.uint8)
    kernel = np.ones((2 * width + 1, 2 * width + 1), np.uint8)
    kept = cv2.erode(valid, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=1).astype(bool)
    state.invalidate(~kept, MISMATCHED)


SPEC = RefinementSpec(
    name="erode",
    summary="mark the valid pixels next to invalid ones invalid (mismatched) before filling",
    apply=apply,
    options={"width": Option(1, "pixels trimmed around every hole", kind="int", lo=0, unit="px")},  # erode.width
    legacy={"erode_width": "width"},  # the 0.3 spelling, deprecated
)
