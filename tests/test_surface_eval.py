"""Evaluation of B-spline surfaces against scipy's own spline routines (design matrices, NdBSpline)."""

import numpy as np
import pytest
from scipy.interpolate import BSpline, NdBSpline

from funcnets.surface import BSplineSurface
from funcnets.surface.knots import uniform_knots


@pytest.mark.parametrize("degree", [(3, 3), (2, 1)])
def test_scattered_and_grid_evaluation_equal_ndbspline(degree):
    rng = np.random.default_rng(1)
    (p, q), (M, N) = degree, (9, 7)
    U, V = uniform_knots(M, p), uniform_knots(N, q)
    P = rng.normal(size=(M, N, 3))
    surface = BSplineSurface(P, (U, V), degree)
    s, t = rng.random(5000), rng.random(5000)
    s[:2], t[:2] = (0.0, 1.0), (1.0, 0.0)
    # oracle: the row-wise Kronecker product of scipy's two design matrices
    Bs, Bt = BSpline.design_matrix(s, U, p).toarray(), BSpline.design_matrix(t, V, q).toarray()
    expected = np.einsum("ri,ijd,rj->rd", Bs, P, Bt)
    np.testing.assert_allclose(surface(s, t), expected, atol=1e-12)
    oracle = NdBSpline((U, V), P, degree)
    gs, gt = np.linspace(0, 1, 31), np.linspace(0, 1, 17)
    S, T = np.meshgrid(gs, gt, indexing="ij")
    np.testing.assert_allclose(surface(gs, gt, grid=True),
                               oracle(np.column_stack([S.ravel(), T.ravel()])).reshape(31, 17, 3), atol=1e-12)
