"""The scattered solve as the tolerance rounds call it (``solve_scattered(residual=True, keep_normal=True)``),
and the learner's final fit from the normal equations the rounds hold.

Oracles: scipy's ``BSpline.design_matrix`` rows and ``numpy.linalg.lstsq``, the same solve
without ``residual=True`` (its error sums over the rows), the normal equations summed on the
coarser rows, and the learner's final fit from the points.
"""

import numpy as np
import pytest
from scipy.interpolate import BSpline

from funcnets.bases.bspline_kernels import SplineRows, kernels
from funcnets.learn.tensor import solve_scattered
from funcnets.learn.tensor_result import ErrorStats
from funcnets.surface import fit_surface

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


def franke(n, seed, noise):
    rng = np.random.default_rng(seed)
    x, y = rng.random((2, n))
    f = (0.75 * np.exp(-((9 * x - 2) ** 2 + (9 * y - 2) ** 2) / 4) + 0.75 * np.exp(-(9 * x + 1) ** 2 / 49 - (9 * y + 1) / 10)
         + 0.5 * np.exp(-((9 * x - 7) ** 2 + (9 * y - 3) ** 2) / 4) - 0.2 * np.exp(-(9 * x - 4) ** 2 - (9 * y - 7) ** 2))
    return x, y, f + noise * rng.standard_normal(n)


def test_carried_normal_equations_are_those_of_the_coarser_rows():
    """Knot removal's knots: ``T^T G T``, ``T^T h`` of the finer net are the normal equations summed on
    the coarser rows (scipy's design matrices: the oracle)."""
    from funcnets.learn.tensor import tensor_normal_equations
    from funcnets.surface.tolerance import _carried

    x, y, z = franke(2000, 5, 0.01)
    fine = (np.r_[[0.0] * 4, 0.2, 0.4, 0.55, 0.8, [1.0] * 4], np.r_[[0.0] * 4, 0.3, 0.6, [1.0] * 4])
    coarse = (np.r_[[0.0] * 4, 0.2, 0.55, 0.8, [1.0] * 4], np.r_[[0.0] * 4, 0.6, [1.0] * 4])
    rows = lambda knots: [BSpline.design_matrix(u, k, 3) for u, k in zip((x, y), knots)]  # noqa: E731
    carried = _carried(tensor_normal_equations(*rows(fine), z), fine, coarse, (3, 3))
    oracle = tensor_normal_equations(*rows(coarse), z)
    assert carried.shape == oracle.shape == (7, 5)
    scale = float(np.max(np.abs(oracle.G.toarray())))
    np.testing.assert_allclose(carried.G, oracle.G.toarray(), rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(carried.h, oracle.h, rtol=0, atol=1e-12 * scale)
    assert carried.n_data == oracle.n_data and np.allclose(carried.bb, oracle.bb, rtol=1e-14)


@pytest.mark.parametrize("n, seed, noise, tol", [(10_000, 0, 0.0, 2e-3), (10_000, 0, 0.01, 0.0105), (3000, 1, 0.01, 0.0105)])
def test_final_fit_solves_the_rounds_normal_equations_as_the_points(monkeypatch, n, seed, noise, tol):
    """The learner's final fit of the knots the rounds (and removal) leave solves the normal equations they
    hold, with no pass over the points to sum them; the surface is that of the learner's fit from the
    points (coefficients to 1e-10, the same knots and errors)."""
    from funcnets.learn.tensor import _normal
    from funcnets.surface import learner, tolerance

    x, y, z = franke(n, seed, noise)
    sums = []
    real = _normal._KernelCells.accumulate
    monkeypatch.setattr(_normal._KernelCells, "accumulate", lambda self, *a: sums.append(self.shape) or real(self, *a))
    given = fit_surface(z, params=(x, y), tolerance=tol)
    with_normal, sums[:] = list(sums), []
    real_fit_data = learner.fit_data
    monkeypatch.setattr(tolerance, "fit_data", lambda *a, **k: real_fit_data(*a, **{**k, "normal": None}))
    plain = fit_surface(z, params=(x, y), tolerance=tol)  # the final fit from the points, as before
    assert sums == with_normal + [tuple(plain.size)]  # the same rounds; the final fit summed nothing
    assert all(np.array_equal(a, b) for a, b in zip(plain.knots, given.knots))
    np.testing.assert_allclose(given.control_points, plain.control_points, rtol=0, atol=1e-10)
    for key in ("rms_error", "mean_error", "max_error"):
        assert given.metadata[key] == pytest.approx(plain.metadata[key], rel=1e-10)
    assert given.metadata["tolerance"] == plain.metadata["tolerance"]
