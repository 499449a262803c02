"""More Global Matching (Facciolo, de Franchis & Meinhardt, BMVC 2015): SGM whose path recursion
reads two neighbouring predecessors instead of one.

For a direction r, with r⊥ the direction a quarter turn from it, every pixel's path cost reads
both the pixel behind it along r and the one behind it along r⊥:

    L_r(p, d) = C(p, d) + ½ Σ_{q ∈ {p − r, p − r⊥}} [ min(L_r(q, d), L_r(q, d ± 1) + P1,
                                                          min_k L_r(q, k) + P2) − min_k L_r(q, k) ]

(a predecessor outside the image is left out, and the other one counts whole), summed over 4 or
8 directions, S(p, d) = Σ_r L_r(p, d); then everything is shared with semi-global matching (:mod:`.semiglobal`): the
cost quantisation, the penalties (``p1_rel``/``p2_rel`` of the cost's range, or ``P1``/``P2``),
the adaptive P2, the winner with its sub-pixel parabola, the right map from S and the
post-processing. Each path is one-dimensional in SGM, so a wrong label propagates along a line
and the map shows streaks; two predecessors spread the smoothness over a 2-D region at the same
cost per pixel. Integer arithmetic throughout (the half is a floor division), so the compiled
kernel and the numpy reference :func:`path_reference` agree exactly.

The path recursion, its parallel kernels and its storage are :mod:`.more_global`'s (shared
with the multiscale variant, :mod:`.mgm_multi`).
"""

from __future__ import annotations

import numpy as np

from ..spec import MethodSpec
from . import semiglobal as sg
from .more_global import DIRECTIONS, OPTIONS, aggregate, check, memory_needed, path_reference

#: The memory model with the sums' width of the bound cost (a cost not known: the wide one).
_model = sg.memory_model(lambda: SPEC, memory_needed)


def mgm_volume(left, right, *, cost, ndisp, paths, P1, P2, p1_rel, p2_rel, p2_adapt, p2_gamma, window,
               reference=False, scratch=None):  # fmt: skip
    """The aggregated volume S (H, W, D; uint16 where the sums fit, else uint32; int64 with
    ``reference``) and the scale; its volumes a :class:`~stereomatch.scratch.Scratch`'s where
    one is given."""
    p1, p2 = sg.penalties(SPEC, cost, P1, P2, p1_rel, p2_rel)
    levels, narrow = sg.quantisation(cost, p2, paths)
    window = cost.spec.pixel_window if window is None else window
    C, scale = sg.quantised_volume(left, right, ndisp, cost, window, levels, scratch=scratch)
    q1, q2 = int(round(p1 * scale)), int(round(p2 * scale))
    img = np.ascontiguousarray(left, np.float32)
    if reference:
        return sum(
            path_reference(C, img, dx, dy, q1, q2, float(p2_gamma), p2_adapt) for dx, dy in DIRECTIONS[:paths]
        ), scale
    # L and S in uint16 where every sum fits (census): half the bytes each path moves
    S = aggregate(C, img, paths, q1, q2, p2_gamma, p2_adapt, narrow, scratch)
    return S, scale


def _match(left, right, want_right, *, cost, ndisp, paths, P1, P2, p1_rel, p2_rel, p2_adapt, p2_gamma, window,
           subpixel, memory_budget, reference):  # fmt: skip
    h, w = left.shape
    need = _model(h, w, ndisp, cost, paths, P1, P2, p1_rel, p2_rel)
    return sg.run_budgeted("mgm", (h, w), ndisp, need, memory_budget,
                       lambda ws: mgm_volume(left, right, cost=cost, ndisp=ndisp, paths=paths, P1=P1, P2=P2,
                                             p1_rel=p1_rel, p2_rel=p2_rel, p2_adapt=p2_adapt, p2_gamma=p2_gamma,
                                             window=window, reference=reference, scratch=ws),
                       want_right, subpixel, cost)  # fmt: skip


def match_mgm_both(left, right, **kw):
    """Left and right MGM disparities from one aggregated volume: two (H, W) float32 maps."""
    return _match(left, right, True, **kw)


def match_mgm(left, right, **kw):
    """MGM disparity; (H, W) float64 inputs, (H, W) float32 output (see :func:`stereomatch.match`)."""
    return _match(left, right, False, **kw)[0]


SPEC = MethodSpec(
    name="mgm",
    summary="more global matching (Facciolo et al. 2015): SGM with two predecessors per path step",
    match=match_mgm,
    match_both=match_mgm_both,
    options=OPTIONS,
    check=check,
    memory=_model,
    memory_options=sg.MEMORY_OPTIONS,
    seconds_per_gd=30.0,
    post_defaults={"refine": sg.REFINE, "median.size": 5},  # SGM's choice for every cost
    cost_defaults=sg.PENALTIES,
    tune_space={"p2_gamma": (8.0, 16.0, 32.0), "paths": (4, 8), **sg.PENALTY_GRIDS, **sg.REFINE_GRIDS},
    # the combinations the evaluation protocol reports (their rank in its tables)
    protocol={"census": 1, "adcensus": 3},
    optimiser="more-global path sums (two predecessors per step); the winner of the sums, the right map from them",
    order=11,
)
