"""A prefetch is a hint: a kernel that asks for every line of every pixel's vector, the last
pixel's last element included (a vector that ends a line into the next one), reads the same
values and faults nowhere; only 3-D arrays with integer indices type."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from stereomatch.prefetch import prefetch, prefetch_cells


@numba.njit
def _sum_with_hints(a):
    total = 0.0
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            prefetch_cells(a, i, j)
            for k in range(a.shape[2]):
                total += a[i, j, k]
    return total


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.int32, np.float64])
@pytest.mark.parametrize("ndisp", [1, 3, 33, 70])
def test_hints_change_no_value(dtype, ndisp):
    a = np.random.default_rng(ndisp).integers(0, 200, (3, 5, ndisp)).astype(dtype)
    before = a.copy()
    assert _sum_with_hints(a) == float(a.astype(np.float64).sum())
    np.testing.assert_array_equal(a, before)


def test_only_a_volume_with_integer_indices_types():
    @numba.njit
    def flat(a):
        prefetch(a, 0, 0, 0)

    with pytest.raises(numba.core.errors.TypingError):
        flat(np.zeros((2, 2)))
