"""The one tensor-block dispatch: every path it takes gives the dense least-squares answer.

Oracles: naive dense least squares on the row-wise Kronecker design (``np.linalg.lstsq``,
``np.linalg.solve`` of the penalized normal equations and of the KKT system), and scipy's
``LSQBivariateSpline``.  Each test also checks the path the dispatch documents
(:data:`funcnets.learn.tensor.PATHS`).
"""

import numpy as np
import pytest
from scipy.interpolate import BSpline as ScipyBSpline
from scipy.interpolate import LSQBivariateSpline

from funcnets.bases import BSpline
from funcnets.bases.bspline_kernels import SplineRows
from funcnets.errors import SingularSystemError
from funcnets.learn.smoothing import _penalty as roughness
from funcnets.learn.roughness import thin_plate_penalty
from funcnets.learn.tensor import PATHS, solve_tensor_lstsq, solve_tensor_normal, tensor_normal_equations, tensor_path

KNOTS = np.r_[0, 0, 0, 0, 0.25, 0.5, 0.75, 1, 1, 1, 1]  # cubic, 7 functions


def _design(x):
    return ScipyBSpline.design_matrix(x, KNOTS, 3).toarray()


def _kron_rows(Bs, Bt):
    return np.repeat(Bs, Bt.shape[1], axis=1) * np.tile(Bt, (1, Bs.shape[1]))


def _lstsq(A, z, w=None):
    sw = np.ones(len(A)) if w is None else np.sqrt(w)
    return np.linalg.lstsq(A * sw[:, None], z * sw.reshape(-1, *([1] * (z.ndim - 1))), rcond=None)[0]


def _grid_problem(seed=0, d=None):
    rng = np.random.default_rng(seed)
    s, t = np.sort(rng.random(23)), np.sort(rng.random(19))
    S, T = np.meshgrid(s, t, indexing="ij")
    Z = np.sin(3 * S) * np.cos(2 * T) + 0.05 * rng.standard_normal(S.shape)
    if d is not None:
        Z = np.stack([Z + k for k in range(d)], axis=-1)
    return _design(s), _design(t), Z


def _grid_design(Bs, Bt):
    return np.kron(Bs, Bt)  # row a * n_t + b, column i * N + j


def _scattered_problem(seed=1, n=800):
    rng = np.random.default_rng(seed)
    u, v = rng.random(n), rng.random(n)
    z = np.exp(u) * np.sin(4 * v) + 0.05 * rng.standard_normal(n)
    return u, v, z


def _coefficients(sol):
    M, N = sol.shape
    return np.asarray(sol.coefficients).reshape(M * N, -1)


def _documented(path, sol):
    assert sol.method in PATHS[path]


# ------------------------------------------------------------------------------ grid
def test_grid_unweighted_takes_the_separable_path_and_gives_dense_lstsq():
    Bs, Bt, Z = _grid_problem(d=3)
    assert tensor_path(True) == "grid"
    sol = solve_tensor_lstsq(Bs, Bt, Z, grid=True)
    _documented("grid", sol)
    oracle = _lstsq(_grid_design(Bs, Bt), Z.reshape(-1, 3))
    np.testing.assert_allclose(_coefficients(sol), oracle, atol=1e-9)


@pytest.mark.parametrize("normal_limit", [None, 1e3])
def test_an_ill_conditioned_grid_is_refined_or_goes_to_grid_qr_with_the_lstsq_answer(monkeypatch, normal_limit):
    """cond(Bs) cond(Bt) about 5e4: above REFINE_ABOVE the normal equations take one refinement step
    on the exact residual; above NORMAL_LIMIT (lowered here to force it) one QR per direction."""
    import funcnets.learn.tensor._grid as grid

    if normal_limit is not None:
        monkeypatch.setattr(grid, "NORMAL_LIMIT", normal_limit)
    rng = np.random.default_rng(2)
    s = np.r_[rng.random(30) * 0.3, 0.99, 1.0]  # the last span sees two grid lines: cond(Bs) is large
    t = np.linspace(0, 1, 15)
    Bs, Bt = _design(np.sort(s)), _design(t)
    Z = rng.standard_normal((len(s), len(t)))
    sol = solve_tensor_lstsq(Bs, Bt, Z, grid=True)
    assert sol.method == ("grid-cholesky+refined" if normal_limit is None else "grid-qr")
    oracle = _lstsq(_grid_design(Bs, Bt), Z.ravel())
    np.testing.assert_allclose(_coefficients(sol)[:, 0], oracle, rtol=1e-7, atol=1e-7 * np.max(np.abs(oracle)))


def test_grid_row_and_column_weights_stay_on_the_grid_path():
    Bs, Bt, Z = _grid_problem(seed=3)
    rng = np.random.default_rng(3)
    ws, wt = rng.random(Bs.shape[0]) + 0.1, rng.random(Bt.shape[0]) + 0.1
    assert tensor_path(True, (ws, wt)) == "grid"
    sol = solve_tensor_lstsq(Bs, Bt, Z, grid=True, weights=(ws, wt))
    _documented("grid", sol)
    oracle = _lstsq(_grid_design(Bs, Bt), Z.ravel(), np.outer(ws, wt).ravel())
    np.testing.assert_allclose(_coefficients(sol)[:, 0], oracle, atol=1e-9)


def test_full_grid_weights_are_solved_as_rows():
    Bs, Bt, Z = _grid_problem(seed=4)
    W = np.random.default_rng(4).random(Z.shape) + 0.1
    assert tensor_path(True, W) == "grid-rows"
    sol = solve_tensor_lstsq(Bs, Bt, Z, grid=True, weights=W)
    _documented("grid-rows", sol)
    oracle = _lstsq(_grid_design(Bs, Bt), Z.ravel(), W.ravel())
    np.testing.assert_allclose(_coefficients(sol)[:, 0], oracle, atol=1e-9)


def _penalty():
    basis = BSpline(7, degree=3, knots=KNOTS, domain=(0.0, 1.0))
    return thin_plate_penalty(basis, basis).toarray()


def test_a_penalized_grid_takes_the_grid_normal_path_and_gives_the_dense_penalized_solve():
    Bs, Bt, Z = _grid_problem(seed=5)
    P, lam = _penalty(), 1e-3
    assert tensor_path(True, penalty=(P, lam)) == "grid-normal"
    sol = solve_tensor_lstsq(Bs, Bt, Z, grid=True, penalty=(P, lam))
    assert sol.method == "grid-normal-cholesky+penalty"
    A = _grid_design(Bs, Bt)
    oracle = np.linalg.solve(A.T @ A + lam * P, A.T @ Z.ravel())
    np.testing.assert_allclose(_coefficients(sol)[:, 0], oracle, atol=1e-9)


def _kkt(A, z, K, k):
    n = A.shape[1]
    system = np.block([[A.T @ A, K.T], [K, np.zeros((len(K), len(K)))]])
    return np.linalg.solve(system, np.r_[A.T @ z, k])[:n]


def test_a_constrained_grid_takes_the_grid_normal_path_and_gives_the_kkt_solution():
    Bs, Bt, Z = _grid_problem(seed=6)
    K = np.zeros((2, 49))
    K[0, 0] = 1.0  # C[0, 0] = 0.5
    K[1, 48], K[1, 47] = 1.0, -1.0  # C[6, 6] = C[6, 5]
    k = np.array([0.5, 0.0])
    assert tensor_path(True, constraints=(K, k)) == "grid-normal"
    sol = solve_tensor_lstsq(Bs, Bt, Z, grid=True, constraints=(K, k))
    assert sol.method == "grid-normal-cholesky+constraints"
    oracle = _kkt(_grid_design(Bs, Bt), Z.ravel(), K, k)
    np.testing.assert_allclose(_coefficients(sol)[:, 0], oracle, atol=1e-8)


# ------------------------------------------------------------------------- scattered
def test_scattered_gives_dense_lstsq_and_lsq_bivariate_spline():
    u, v, z = _scattered_problem()
    sol = solve_tensor_lstsq(_design(u), _design(v), z)
    assert tensor_path(False) == "scattered" and sol.method == "scattered-cholesky"
    c = _coefficients(sol)[:, 0]
    np.testing.assert_allclose(c, _lstsq(_kron_rows(_design(u), _design(v)), z), atol=1e-9)
    inner = KNOTS[4:-4]
    scipy_fit = LSQBivariateSpline(u, v, z, inner, inner, bbox=[0, 1, 0, 1], kx=3, ky=3)
    np.testing.assert_allclose(c, scipy_fit.get_coeffs(), atol=1e-8)


def test_spline_rows_give_the_matrices_answer():
    """The compiled kernels (or their numpy fallback) are an implementation detail of one path."""
    u, v, z = _scattered_problem(seed=7, n=5000)
    basis = BSpline(7, degree=3, knots=KNOTS, domain=(0.0, 1.0))
    rows = SplineRows.of_basis(basis, u), SplineRows.of_basis(basis, v)
    w = np.random.default_rng(7).random(len(u)) + 0.5
    from_rows = solve_tensor_lstsq(*rows, z, weights=w)
    oracle = _lstsq(_kron_rows(_design(u), _design(v)), z, w)
    _documented("scattered", from_rows)
    np.testing.assert_allclose(_coefficients(from_rows)[:, 0], oracle, atol=1e-9)


def _ill_conditioned_cloud():
    """The first s-function sees data only where it is about 1e-6: cond(A) about 3e7, past the
    normal equations' limit (1e6) but well within QR's (1e12)."""
    rng = np.random.default_rng(3)
    u, v = rng.random(2000), rng.random(2000)
    keep = u > 0.244
    u, v = u[keep], v[keep]
    z = np.cos(2 * u) * v + 1e-3 * rng.standard_normal(len(u))
    return u, v, z


def test_a_system_too_ill_conditioned_for_the_normal_equations_is_solved_by_qr():
    u, v, z = _ill_conditioned_cloud()
    A = _kron_rows(_design(u), _design(v))
    assert 1e7 < np.linalg.cond(A) < 1e11  # the premise
    sol = solve_tensor_lstsq(_design(u), _design(v), z)
    assert sol.method == "scattered-qr"
    oracle = _lstsq(A, z)
    fit = A @ _coefficients(sol)[:, 0]
    np.testing.assert_allclose(fit, A @ oracle, atol=1e-9)  # the fitted values: cond-independent
    np.testing.assert_allclose(_coefficients(sol)[:, 0], oracle, rtol=1e-5, atol=1e-5)
    assert sol.errors is not None and sol.rss[0] == pytest.approx(np.sum((z - fit) ** 2), rel=1e-9)


def test_qr_is_not_tried_where_no_solver_can_help():
    u, v, z = _scattered_problem()
    keep = u < 0.7  # the last s-functions see no data
    with pytest.raises(SingularSystemError, match="have no data"):
        solve_tensor_lstsq(_design(u[keep]), _design(v[keep]), z[keep])
    u, v, z = _ill_conditioned_cloud()
    with pytest.raises(SingularSystemError, match="too ill-conditioned"):
        solve_tensor_lstsq(_design(u), _design(v), z, max_condition=1e5)  # past QR's limit too


def test_the_streamed_solve_refines_as_the_in_memory_one():
    """solve_tensor_normal(gradient=...) is the refinement step the in-memory scattered path takes."""
    rng = np.random.default_rng(8)
    u = np.r_[rng.random(400) * 0.6, 0.75 + 0.25 * rng.random(60)]  # sparse right end: cond above REFINE_ABOVE
    v = rng.random(len(u))
    z = np.sin(3 * u) + v
    Bs, Bt = _design(u), _design(v)
    A = _kron_rows(Bs, Bt)
    normal = sum(tensor_normal_equations(Bs[k::2], Bt[k::2], z[k::2]) for k in (0, 1))
    streamed = solve_tensor_normal(normal, gradient=lambda c: A.T @ (z[:, None] - A @ c))
    memory = solve_tensor_lstsq(Bs, Bt, z)
    assert streamed.method == memory.method == "scattered-cholesky+refined"
    np.testing.assert_allclose(_coefficients(streamed), _coefficients(memory), atol=1e-10)
    np.testing.assert_allclose(_coefficients(streamed)[:, 0], _lstsq(A, z), atol=1e-8)


# --------------------------------------------------------------------- penalty cache
def test_a_penalty_is_built_once_per_knot_vector_and_energy(monkeypatch):
    roughness._CACHE.clear()
    calls = []
    gram = BSpline.gram
    monkeypatch.setattr(BSpline, "gram", lambda self, order=0: calls.append(order) or gram(self, order))
    f = BSpline(7, degree=3, knots=KNOTS, domain=(0.0, 1.0))
    P = thin_plate_penalty(f, f)
    again = thin_plate_penalty(BSpline(7, degree=3, knots=KNOTS.copy(), domain=(0.0, 1.0)), f)
    assert again is P and len(calls) == 2 * 3  # orders 0, 1, 2 of each family, once
    other = thin_plate_penalty(BSpline(7, degree=3, domain=(0.0, 1.0), knots=np.r_[0, 0, 0, 0, 0.2, 0.5, 0.7,
                                                                                   1, 1, 1, 1]), f)
    assert other is not P and abs(other - P).max() > 1e-6
    with pytest.raises(ValueError):
        P.data[0] = 1.0  # shared by every later fit: read-only


def test_fit_surface_with_gcv_builds_each_penalty_once(monkeypatch):
    """Both energies of roughness='auto' once each, over all the foot-point rounds."""
    from funcnets.surface import fit_surface

    roughness._CACHE.clear()
    built = []
    build = roughness._build_thin_plate
    monkeypatch.setattr(roughness, "_build_thin_plate", lambda s, t, m: built.append(m) or build(s, t, m))
    rng = np.random.default_rng(9)
    u, v = rng.random(600), rng.random(600)
    X = np.c_[u, v, np.sin(2 * u) * v + 0.01 * rng.standard_normal(600)]
    fit_surface(X, size=(7, 7), smoothing="gcv")
    assert sorted(built) == [2, 3]
