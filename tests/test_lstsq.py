"""Tests of funcnets.learn.solvers.lstsq: constraints that fix every coefficient."""

import numpy as np
import pytest

from funcnets.learn.solvers.lstsq import MatrixSystem, normal_equations, solve_lstsq, solve_normal


@pytest.mark.parametrize("method", ["auto", "qr", "cholesky"])
@pytest.mark.parametrize("penalty", [None, 0.1])
def test_constraints_that_fix_every_coefficient_are_the_solution_of_every_path(method, penalty):
    """Three independent constraints on three coefficients leave nothing to fit: every path
    (QR, Cholesky, penalized, the summed normal equations) returns their solution, with the
    weighted rss of the rows (a naive sum) and no free coefficient."""
    rng = np.random.default_rng(0)
    A, b, w = rng.random((30, 3)), rng.random(30), rng.random(30) + 0.5
    C, d = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 1.0]]), np.array([1.0, 2.0, 6.0])
    coef = np.linalg.solve(C, d)
    oracle = np.sum(w * (A @ coef - b) ** 2)
    sol = solve_lstsq(MatrixSystem(A, b), C, d, weights=w, penalty=penalty, penalty_matrix=np.eye(3),
                      method=method)
    G, h, bb = normal_equations(MatrixSystem(A, b), w)
    summed = solve_normal(MatrixSystem(A, b), G, h, bb, C, d)
    for s in (sol, summed):
        assert s.method == "constraints" and s.n_free == 0 and s.n_constraints == 3
        np.testing.assert_allclose(s.coefficients.ravel(), coef, atol=1e-12)
        assert float(np.sum(s.rss)) == pytest.approx(oracle, rel=1e-10)
