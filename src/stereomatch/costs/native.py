"""``native``: a method's own built-in cost, for the methods that bring theirs (the OpenCV
references, and methods whose cost is part of their search, such as slanted-plane ones).

cv2.StereoBM compares prefiltered images by SAD; cv2.StereoSGBM uses the Birchfield-Tomasi
sampling-insensitive difference. Neither can take our cost slices, so they run under this cost
name only, and no cost-volume method accepts it (it builds no slices).
"""

from __future__ import annotations

from ..spec import CostSpec

SPEC = CostSpec(
    name="native",
    summary="the method's own built-in cost (for methods that bring theirs)",
    slices=None,
    value_range=(0.0, 1.0),
    features=False,
    order=50,
)
