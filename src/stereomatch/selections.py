"""The built-in sub-pixel fits of the disparity selection (entry-point group
``stereomatch.selections``, :class:`~stereomatch.spec.SelectionSpec`): the method option
``selection`` names the one every method that selects through :mod:`stereomatch.disparity`
applies when its ``subpixel`` is on.

* ``parabola`` (the default): the vertex of the parabola through the costs at d - 1, d, d + 1,
  the usual fit (Hirschmüller 2008; OpenCV's SGBM); exact for a cost quadratic in d (MSE).
* ``equiangular``: two lines of opposite slopes, the steeper side's (Shimizu & Okutomi, ICCV
  2001); exact for a cost linear in |d - d*| (SAD, census at a slanted texture), where the
  parabola pulls offsets towards the integers (pixel locking).
"""

from __future__ import annotations

from .disparity import subpixel_equiangular, subpixel_parabola
from .spec import SelectionSpec

__all__ = ["PARABOLA", "EQUIANGULAR"]

PARABOLA = SelectionSpec(
    name="parabola",
    summary="vertex of the parabola through the costs at d - 1, d, d + 1",
    fit=subpixel_parabola,
    order=0,
)

EQUIANGULAR = SelectionSpec(
    name="equiangular",
    summary="crossing of two lines of opposite slopes through the costs at d - 1, d, d + 1 (Shimizu & Okutomi 2001)",
    fit=subpixel_equiangular,
    order=1,
)
