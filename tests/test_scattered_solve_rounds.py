"""The scattered solve as the tolerance rounds call it (``solve_scattered(residual=True, keep_normal=True)``).

Oracles: scipy's ``BSpline.design_matrix`` rows and ``numpy.linalg.lstsq``, and the same solve
without ``residual=True`` (its error sums over the rows).
"""

import numpy as np
import pytest
from scipy.interpolate import BSpline

from funcnets.bases.bspline_kernels import SplineRows, kernels
from funcnets.learn.tensor import solve_scattered
from funcnets.learn.tensor_result import ErrorStats

U = np.r_[0, 0, 0, 0, 0.2, 0.55, 0.7, 1, 1, 1, 1]
V = np.r_[0, 0, 0, 0, 0.4, 1, 1, 1, 1]


@pytest.mark.skipif(kernels() is None, reason="the rows are kept by the compiled kernels' residual pass")
@pytest.mark.parametrize("d", [1, 2])
def test_kept_residual_rows_are_the_residual_and_the_errors_are_left_to_them(d):
    rng = np.random.default_rng(31)
    x, y = rng.random((2, 3000))
    z = np.c_[np.sin(4 * x) * y, x * y**2][:, :d]
    rows = SplineRows(x, U, 3), SplineRows(y, V, 3)
    kept = solve_scattered(*rows, z, residual=True, keep_normal=True)
    plain = solve_scattered(*rows, z)
    Bs, Bt = (BSpline.design_matrix(u, k, 3).toarray() for u, k in ((x, U), (y, V)))
    A = (Bs[:, :, None] * Bt[:, None, :]).reshape(len(x), -1)
    c = np.linalg.lstsq(A, z, rcond=None)[0]
    np.testing.assert_allclose(np.asarray(kept.coefficients).reshape(-1, d), c, atol=1e-10)
    np.testing.assert_allclose(kept.residual, z - A @ c, atol=1e-10)
    assert kept.errors is None  # nothing summed: the caller has the rows
    expected = ErrorStats.of(kept.residual).summary()
    assert plain.errors.keys() == expected.keys()
    for key, value in expected.items():
        assert plain.errors[key] == pytest.approx(value, rel=1e-10, abs=1e-14)
    np.testing.assert_allclose(kept.rss, plain.rss, rtol=1e-12)
