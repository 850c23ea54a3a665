"""The one separable grid solve (learn/tensor/_grid.py): a direction's factor (GridFactor, BandCholesky)
and solve_grid, against numpy's and scipy's oracles (lstsq on the Kronecker design, numpy's exact
condition numbers); GridRounds' kept halves against the same oracle."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.interpolate import BSpline

from funcnets.learn.tensor import GridFactor, solve_tensor_lstsq
from funcnets.bases.bspline_kernels import ENV_VAR
from funcnets.learn.tensor._band_solve import band_solve
from funcnets.learn.tensor._grid import (BLOCK, COMPILED_DENSE_BASES, DENSE_BASES, BandCholesky, compiled_band_solve,
                                         solve_grid)
from funcnets.surface.problem import prepare_data
from funcnets.surface.tolerance_grid import GridRounds


try:
    import numba  # noqa: F401
    MODES = ["numpy", "numba"]
except ImportError:
    MODES = ["numpy"]


@pytest.fixture(params=MODES)
def kernels_mode(request, monkeypatch):
    """Each test twice: the band solved by blocks (FUNCNETS_KERNELS=numpy) and by the compiled
    substitutions (numba, where it imports)."""
    monkeypatch.setenv(ENV_VAR, request.param)
    assert (compiled_band_solve() is None) == (request.param == "numpy")
    return request.param


def _knots(interior, degree=3):
    return np.r_[[0.0] * (degree + 1), interior, [1.0] * (degree + 1)]


def _design(x, knots, degree=3):
    return BSpline.design_matrix(x, knots, degree).toarray()


def _kron_lstsq(Bs, Bt, Z):
    d = Z.shape[2]
    C = np.linalg.lstsq(np.kron(Bs, Bt), Z.reshape(-1, d), rcond=None)[0]
    return C.reshape(Bs.shape[1], Bt.shape[1], d)


@pytest.mark.parametrize("M, degree", [(6, 3), (COMPILED_DENSE_BASES + 1, 3), (DENSE_BASES, 3), (DENSE_BASES + 1, 2),
                                       (3 * BLOCK + 7, 3), (DENSE_BASES + 22, 5)])
def test_a_direction_factor_solves_and_estimates_as_numpy(M, degree, kernels_mode):
    """The dense side and the banded one (several blocks, a short last one): G^-1 rhs as numpy's
    solve, and the condition between a third of numpy's exact sqrt(cond_1(B^T B)) and that value."""
    rng = np.random.default_rng(M)
    x = np.sort(rng.uniform(0, 1, 3 * M))
    x[0], x[-1] = 0.0, 1.0
    knots = _knots(np.quantile(x, np.linspace(0, 1, M - degree + 1)[1:-1]), degree)
    B = _design(x, knots, degree)
    G = B.T @ B
    f = GridFactor(B)
    rhs = rng.standard_normal((M, 37))
    exact = np.linalg.solve(G, rhs)
    assert np.abs(f.solve(rhs) - exact).max() <= 1e-10 * np.abs(exact).max()
    cond = np.sqrt(np.linalg.cond(G, 1))
    assert cond / np.sqrt(3) <= f.condition <= cond * (1 + 1e-9)
    Q, R, rank, qr_condition = f.qr()
    assert rank == M and qr_condition == pytest.approx(np.linalg.cond(B), rel=1e-8)
    assert np.allclose(Q @ R, B)


@pytest.mark.parametrize("M", [3, BLOCK - 1, BLOCK, BLOCK + 1, 2 * BLOCK + 5])
def test_the_band_solve_by_blocks_is_numpys_solve(M, kernels_mode):
    """BandCholesky alone (below DENSE_BASES the grid factor is dense): one block, exactly one, a
    one-row last block, several; a pentadiagonal G; by blocks and compiled."""
    rng = np.random.default_rng(M)
    G = np.diag(rng.uniform(4, 5, M)) + sum(np.diag(rng.uniform(-1, 1, M - o), o) * 0.5 for o in (1, 2))
    G = np.triu(G) + np.triu(G, 1).T
    rhs = rng.standard_normal((M, 9))
    f = BandCholesky(sp.csr_array(G))
    assert np.allclose(f.solve(rhs), np.linalg.solve(G, rhs), rtol=1e-12, atol=1e-12)
    cond = np.sqrt(np.linalg.cond(G, 1))
    assert cond / np.sqrt(3) <= f.condition <= cond * (1 + 1e-9)


@pytest.mark.parametrize("M, k", [(1, 0), (2, 3), (9, 1), (40, 3)])
def test_the_band_substitutions_uncompiled_are_numpys_solve(M, k):
    """The loops numba compiles (run as Python): (L L^T)^-1 Y from pbtrf's band, for a band as wide as
    the matrix or wider, a tridiagonal and a cubic spline's; Y overwritten in place."""
    rng = np.random.default_rng(M + k)
    L = np.tril(rng.uniform(0.1, 1.0, (M, M))) * (np.subtract.outer(np.arange(M), np.arange(M)) <= k)
    L[np.diag_indices(M)] += 1.0
    band = np.zeros((k + 1, M))
    for o in range(min(k, M - 1) + 1):
        band[o, :M - o] = np.diag(L, -o)
    Y = rng.standard_normal((M, 5))
    exact = np.linalg.solve(L @ L.T, Y)
    out = band_solve(band, Y)
    assert out is Y and np.allclose(Y, exact, rtol=1e-12, atol=1e-12)


def test_a_band_with_duplicate_entries_adds_them():
    """A sparse G given with repeated (row, column) entries is the sum of them, as scipy reads it."""
    G = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 2.0]])
    rows, cols = np.nonzero(G)
    data = G[rows, cols] / 2
    twice = sp.csr_array((np.r_[data, data], (np.r_[rows, rows], np.r_[cols, cols])), shape=(3, 3))
    assert np.allclose(BandCholesky(twice).solve(np.eye(3)), np.linalg.inv(G))


def test_a_direction_without_data_for_a_basis_function_is_not_definite():
    x = np.r_[np.linspace(0, 0.4, 20), 1.0]  # the spans (0.5, 1) see one point: B^T B is singular
    B = _design(x, _knots([0.25, 0.5, 0.75]))
    f = GridFactor(B)
    assert f.condition == np.inf and f.rank < B.shape[1]
    assert solve_grid(f, GridFactor(_design(np.linspace(0, 1, 12), _knots([0.5]))), np.ones((21, 12, 1))) is None


def _ill_conditioned(seed):
    rng = np.random.default_rng(seed)
    x = np.sort(np.r_[rng.random(30) * 0.3, 0.99, 1.0])  # the last spans see two grid lines: cond(B) ~ 5e4
    return _design(x, _knots([0.25, 0.5, 0.75]))


@pytest.mark.parametrize("case", ["cholesky", "cholesky+refined", "qr"])
def test_solve_grid_is_lstsq_on_the_kronecker_design(case):
    """Each side of the dispatch by cond(Bs) cond(Bt): well-conditioned (the normal equations), about
    5e4 (refined), about 2e9 (two ill-conditioned directions: one QR per direction)."""
    rng = np.random.default_rng(7)
    well = _design(np.linspace(0, 1, 23), _knots([0.3, 0.6]))
    Bs = well if case == "cholesky" else _ill_conditioned(1)
    Bt = _ill_conditioned(2) if case == "qr" else _design(np.linspace(0, 1, 17), _knots([0.5]))
    Z = rng.standard_normal((Bs.shape[0], Bt.shape[0], 2))
    sol = solve_grid(GridFactor(Bs), GridFactor(Bt), Z)
    assert sol.method == f"grid-{case}"
    oracle = _kron_lstsq(Bs, Bt, Z)
    assert np.abs(sol.coefficients - oracle).max() <= 1e-9 * np.abs(oracle).max()
    assert np.allclose(sol.residual, Z - np.einsum("ai,ijd,bj->abd", Bs, sol.coefficients, Bt), atol=1e-10)
    exact = np.linalg.cond(Bs) * np.linalg.cond(Bt)
    if case == "qr":
        assert sol.condition == pytest.approx(exact, rel=1e-8)
    else:
        assert exact / 3 <= sol.condition <= exact * 3
    assert solve_tensor_lstsq(Bs, Bt, Z, grid=True).method == sol.method  # the grid path is this solve


def test_a_kept_half_gives_the_same_coefficients():
    rng = np.random.default_rng(4)
    Bs, Bt = _ill_conditioned(3), _design(np.linspace(0, 1, 19), _knots([0.2, 0.6]))
    Z = rng.standard_normal((Bs.shape[0], 19, 1))
    fs, ft = GridFactor(Bs), GridFactor(Bt)
    plain = solve_grid(fs, ft, Z).coefficients
    for axis, f in ((0, fs), (1, ft)):
        kept = solve_grid(fs, ft, Z, half=(axis, lambda: f.half(Z, axis))).coefficients
        assert np.abs(kept - plain).max() <= 1e-10 * np.abs(plain).max()


def test_grid_rounds_reuse_their_halves_and_stay_the_least_squares_spline():
    """A sequence of rounds as FITPACK's rule makes them (one direction refined at a time, sometimes
    the same one twice, then back): every round's coefficients and residual are lstsq's."""
    rng = np.random.default_rng(5)
    s, t = np.linspace(0, 1, 40), np.linspace(0, 1, 35)
    z = rng.standard_normal((40, 35, 1))
    rounds = GridRounds(prepare_data(z, params=(s, t)), (3, 3))
    U, V = _knots([]), _knots([])
    sequence = [(U, V), (_knots([0.5]), V), (_knots([0.5]), _knots([0.4])), (_knots([0.3, 0.5]), _knots([0.4])),
                (_knots([0.3, 0.5, 0.8]), _knots([0.4])), (_knots([0.3, 0.5, 0.8]), _knots([0.4, 0.7])),
                (_knots([0.3, 0.5]), _knots([0.4, 0.7]))]
    for U, V in sequence:
        C, R = rounds.fit(U, V)
        Bs, Bt = _design(s, U), _design(t, V)
        oracle = _kron_lstsq(Bs, Bt, z)
        assert np.abs(C - oracle).max() <= 1e-10 * np.abs(oracle).max()
        assert np.allclose(R, z - np.einsum("ai,ijd,bj->abd", Bs, oracle, Bt), atol=1e-10)


@pytest.mark.parametrize("M, degree", [(7, 3), (DENSE_BASES + 40, 3), (DENSE_BASES + 9, 2)])
def test_a_factor_from_basis_rows_is_the_factor_of_the_sparse_design(M, degree):
    """GridFactor.from_rows sums B^T B's band from the rows (band_gram): the band is scipy's B^T B,
    and the factor (dense and banded) solves and estimates as the one made from the design matrix."""
    from funcnets.bases.bspline_kernels import basis_rows
    from funcnets.learn.tensor._grid import band_gram

    x = np.linspace(0, 1, 3 * M)
    knots = _knots(np.linspace(0, 1, M - degree + 1)[1:-1], degree)
    first, values = basis_rows(x, knots, degree)
    G = _design(x, knots, degree)
    G = G.T @ G
    band = band_gram(first, values, M)
    for o in range(degree + 1):
        np.testing.assert_allclose(band[o, :M - o], np.diag(G, -o), rtol=1e-12, atol=1e-15)
    ours, oracle = GridFactor.from_rows(first, values, M), GridFactor(sp.csr_array(_design(x, knots, degree)))
    rhs = np.random.default_rng(M).standard_normal((M, 3))
    np.testing.assert_allclose(ours.solve(rhs), oracle.solve(rhs), rtol=1e-10)
    assert ours.condition == pytest.approx(oracle.condition, rel=1e-10)
    np.testing.assert_allclose(ours.B.toarray(), oracle.B.toarray(), atol=0)


@pytest.mark.parametrize("degree", [1, 2, 3])
def test_the_weighted_band_is_b_transpose_w_b_in_both_storages(degree):
    """One Gram band for grids and curves: band_gram with weights is the lower band of scipy's
    B^T W B, and the curve rounds' GramBand stores the same entries as LAPACK's upper band."""
    from funcnets.bases.bspline_kernels import basis_rows
    from funcnets.learn.tensor._grid import band_gram
    from funcnets.surface.curve_refine import GramBand

    rng = np.random.default_rng(degree)
    x, M = np.sort(rng.random(60)), 9
    knots = _knots(np.sort(rng.uniform(0.05, 0.95, M - degree - 1)), degree)
    first, values = basis_rows(x, knots, degree)
    w = rng.uniform(0.2, 3.0, len(x))
    B = _design(x, knots, degree)
    G = B.T @ (w[:, None] * B)
    lower = band_gram(first, values, M, values * w[:, None])
    upper = GramBand(degree)(first, values, M, values * w[:, None])
    for o in range(degree + 1):
        np.testing.assert_allclose(lower[o, :M - o], np.diag(G, -o), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(upper[degree - o, o:], np.diag(G, o), rtol=1e-12, atol=1e-15)


def test_a_band_factor_leaves_the_callers_band_alone():
    """BandCholesky.of_band factorizes a copy (LAPACK's pbtrf overwrites its argument)."""
    G = sp.csr_array(np.diag(np.full(5, 4.0)) + np.diag(np.ones(4), 1) + np.diag(np.ones(4), -1))
    ab = np.asfortranarray([np.full(5, 4.0), np.r_[np.ones(4), 0.0]])
    kept = ab.copy()
    f = BandCholesky.of_band(ab)
    np.testing.assert_array_equal(ab, kept)
    np.testing.assert_allclose(f.solve(np.eye(5)), np.linalg.inv(G.toarray()), rtol=1e-12)


def test_solve_grid_factors_matches_lstsq_and_deprecates_projected():
    """The public separable solve equals a dense least-squares solve on the Kronecker design, and its
    unused ``projected`` argument warns instead of being silently ignored."""
    from funcnets.learn.tensor import GridFactor, solve_grid_factors

    rng = np.random.default_rng(7)
    Bs, Bt, Z = rng.normal(size=(9, 4)), rng.normal(size=(7, 3)), rng.normal(size=(9, 7, 2))
    C = solve_grid_factors(GridFactor(Bs), GridFactor(Bt), Z)
    dense = np.linalg.lstsq(np.kron(Bs, Bt), Z.reshape(63, 2), rcond=None)[0].reshape(4, 3, 2)
    np.testing.assert_allclose(C, dense, rtol=1e-10, atol=1e-12)
    with pytest.warns(DeprecationWarning, match="projected"):
        again = solve_grid_factors(GridFactor(Bs), GridFactor(Bt), Z, projected=Bs.T @ Z[:, :, 0])
    np.testing.assert_allclose(again, C, rtol=0, atol=0)
