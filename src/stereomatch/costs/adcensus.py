"""AD-Census (Mei, Sun, Zhou, Jiao, Wang, Zhang, ICCV Workshops 2011): absolute difference and
census, each mapped by ``rho(c, lam) = 1 - exp(-c / lam)`` and summed.

    C(p, d) = rho(|I_L(p) - I_R(p - d)|, adcensus.lambda_ad) + rho(Hamming(p, p - d), adcensus.lambda_census)

The absolute difference keeps thin structure and repetitive texture apart where census alone
blurs them; census survives the radiometric changes (gain, bias, exposure) that break AD; the
exponential bounds each term to [0, 1) so neither swamps the other. Mei et al. use a 9 × 7
census window, lambda_AD 10 and lambda_census 30 (their AD is the mean over RGB; ours the gray
difference). Range [0, 2]; lower is better. Windows: the pixel cost is combined over windows as
every cost is (window means). Gray images only.
"""

from __future__ import annotations

import numpy as np

from ..spec import CostSpec, Option
from . import _abs_diff_shifted, combine, prepare_gray
from .census import WINDOWS, codes, hamming_slice


def slices(left, right, ndisp, windows, weights, window=(9, 7), lambda_ad=10.0, lambda_census=30.0):
    """Window means of the AD-Census pixel cost (see :func:`stereomatch.costs.cost_slices`)."""
    lg, rg, windows, weights = prepare_gray(left, right, windows, weights, "adcensus")
    cl, cr = codes(lg, rg, window)
    ad = np.empty(lg.shape, np.float32)
    ham = np.empty(lg.shape, np.float32)
    acc = np.empty(lg.shape, np.float32)
    k_ad, k_c = np.float32(-1.0 / lambda_ad), np.float32(-1.0 / lambda_census)
    for d in range(ndisp):
        _abs_diff_shifted(lg, rg, d, ad)
        hamming_slice(cl, cr, d, ham)
        pixel = np.float32(2.0) - np.exp(ad * k_ad) - np.exp(ham * k_c)
        combine(acc, pixel, windows, weights)
        yield d, acc


SPEC = CostSpec(
    name="adcensus",
    summary="AD-Census (Mei et al. 2011): 1 - exp(-AD/lambda_AD) + 1 - exp(-census/lambda_census)",
    slices=slices,
    value_range=(0.0, 2.0),
    features=False,
    options={
        "window": Option((9, 7), "adcensus only: census window [height, width]", kind="shape", choices=WINDOWS),
        "lambda_ad": Option(
            10.0,
            "adcensus only: lambda of the absolute difference",
            kind="float",
            lo=0,
            lo_open=True,
            unit="grey levels",
        ),
        "lambda_census": Option(
            30.0, "adcensus only: lambda of the census Hamming distance", kind="float", lo=0, lo_open=True, unit="bits"
        ),
    },  # fmt: skip
    # the 0.3 spellings, deprecated
    legacy={"adcensus_window": "window", "adcensus_lambda_ad": "lambda_ad", "adcensus_lambda_census": "lambda_census"},
    order=4,
)
