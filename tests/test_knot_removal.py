"""Knot removal after the rounds (surface/knot_removal.py) and the coarse first rounds of scattered points
(surface/tolerance.py): scipy's design matrices and least-squares splines as the oracles."""

import warnings

import numpy as np
import pytest
from scipy.interpolate import BSpline, LSQBivariateSpline, SmoothBivariateSpline

from funcnets.bases.bspline_kernels import SplineRows
from funcnets.learn.tensor import solve_scattered
from funcnets.surface import fit_surface, knot_removal, tolerance
from funcnets.surface.knot_removal import insertion_matrix, remove_knots


def franke(x, y):
    return (0.75 * np.exp(-((9 * x - 2) ** 2 + (9 * y - 2) ** 2) / 4)
            + 0.75 * np.exp(-(9 * x + 1) ** 2 / 49 - (9 * y + 1) / 10)
            + 0.5 * np.exp(-((9 * x - 7) ** 2 + (9 * y - 3) ** 2) / 4)
            - 0.2 * np.exp(-(9 * x - 4) ** 2 - (9 * y - 7) ** 2))


def lsq_energy(x, y, z, U, V):
    """The residual sum of squares of scipy's least-squares spline with the knots U, V (the oracle)."""
    spline = LSQBivariateSpline(x, y, z, U[4:-4], V[4:-4], kx=3, ky=3)
    return float(np.sum((spline.ev(x, y) - z) ** 2))


@pytest.mark.parametrize("coarse", [[], [0.3], [0.3, 0.8], [0.1, 0.3, 0.55, 0.8], [0.3, 0.3, 0.8]])
def test_the_insertion_matrix_maps_the_coarse_b_splines_onto_the_fine_ones(coarse):
    fine = np.r_[[0.0] * 4, 0.1, 0.3, 0.3, 0.55, 0.8, [1.0] * 4]
    coarse = np.r_[[0.0] * 4, coarse, [1.0] * 4]
    T = insertion_matrix(coarse, fine, 3)
    x = np.linspace(0, 1, 201)
    assert np.allclose(BSpline.design_matrix(x, fine, 3).toarray() @ T,
                       BSpline.design_matrix(x, coarse, 3).toarray(), rtol=0, atol=1e-13)


def scattered(n=3000, seed=0, noise=0.01):
    rng = np.random.default_rng(seed)
    x, y = rng.random((2, n))
    return x, y, franke(x, y) + noise * rng.standard_normal(n)


def test_each_removal_is_priced_at_the_energy_of_its_least_squares_refit():
    x, y, z = scattered()
    U = np.r_[[0.0] * 4, 0.2, 0.4, 0.5, 0.75, [1.0] * 4]
    V = np.r_[[0.0] * 4, 0.3, 0.35, 0.7, [1.0] * 4]
    B = np.einsum("ri,rj->rij", BSpline.design_matrix(x, U, 3).toarray(),
                  BSpline.design_matrix(y, V, 3).toarray()).reshape(len(x), -1)  # scipy's rows, C order
    G, C = B.T @ B, np.linalg.lstsq(B, z, rcond=None)[0].reshape(len(U) - 4, len(V) - 4, 1)
    fp = lsq_energy(x, y, z, U, V)
    rows = SplineRows(x, U, 3), SplineRows(y, V, 3)
    singles = knot_removal._single_costs(*knot_removal._solve_and_invert(G, G @ C.reshape(-1, 1)), (U, V), (3, 3),
                                         True, {})
    assert len(singles) == 4 + 3
    for axis, x0, cost, _ in singles:  # each against scipy's refit without that knot
        W = [U, V]
        W[axis] = np.delete(W[axis], np.searchsorted(W[axis], x0))
        assert cost == pytest.approx(lsq_energy(x, y, z, *W) - fp, rel=1e-6, abs=1e-10)
    for slack in (0.01, 0.05, 0.3):  # the greedy removals: within the target, at scipy's energy of their knots
        U2, V2, fp2, removed = remove_knots(rows, z[:, None], None, (U, V), (3, 3), C, fp, fp * (1 + slack))
        assert removed == (len(U) - len(U2)) + (len(V) - len(V2))
        assert fp2 == pytest.approx(lsq_energy(x, y, z, U2, V2), rel=1e-8) and fp2 <= fp * (1 + slack)
        assert set(U2) <= set(U) and set(V2) <= set(V)
    assert remove_knots(rows, z[:, None], None, (U, V), (3, 3), C, fp, fp)[3] == 0  # no slack: nothing goes


@pytest.mark.parametrize("n, noise, tol", [(10_000, 0.01, 0.0105), (10_000, 0.0, 2e-3)])
def test_franke_after_removal_has_fewer_coefficients_than_the_rounds_and_than_surfit(n, noise, tol, monkeypatch):
    x, y, z = scattered(n, 0, noise)
    surf = fit_surface(z, params=(x, y), tolerance=tol)
    rounds = surf.metadata["tolerance"]["rounds"]
    assert rounds[-1].get("removed", 0) >= 1 and rounds[-1]["n_coefficients"] == np.prod(surf.size)
    assert np.sqrt(lsq_energy(x, y, z, *surf.knots) / n) <= tol  # scipy's fit of the knots meets it
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sbs = SmoothBivariateSpline(x, y, z, s=tol**2 * n, kx=3, ky=3)
    tx, ty = sbs.get_knots()
    assert np.prod(surf.size) < (len(tx) - 4) * (len(ty) - 4)
    monkeypatch.setattr(knot_removal, "REMOVAL_LIMIT", 0)  # the same fit without removal: more coefficients
    assert np.prod(fit_surface(z, params=(x, y), tolerance=tol).size) > np.prod(surf.size)


def test_the_first_rounds_of_many_points_run_on_every_kth_and_the_rest_on_all():
    x, y, z = scattered(12_000, 3, 0.01)
    tol = 0.0105
    surf = fit_surface(z, params=(x, y), tolerance=tol)
    rounds = surf.metadata["tolerance"]["rounds"]
    coarse = [r for r in rounds if "points" in r]
    assert coarse and rounds[:len(coarse)] == coarse  # first, then the rounds on all the points
    every = len(x[::-(-len(x) // tolerance.COARSE_POINTS)])
    assert all(r["points"] == every and r["error"] > tolerance.COARSE_ABOVE * tol for r in coarse)
    assert len(rounds) > len(coarse) + 1 and surf.metadata["rms_error"] <= tol
    assert np.sqrt(lsq_energy(x, y, z, *surf.knots) / len(x)) == pytest.approx(surf.metadata["rms_error"], rel=1e-8)
    k = tolerance.COARSE_POINTS  # up to COARSE_POINTS: no coarse round
    few = fit_surface(z[:k], params=(x[:k], y[:k]), tolerance=tol)
    assert not any("points" in r for r in few.metadata["tolerance"]["rounds"])
    weighted = fit_surface(z, params=(x, y), tolerance=tol, weights=np.full(len(x), 2.0))  # weights subsampled
    assert any("points" in r for r in weighted.metadata["tolerance"]["rounds"])
    assert weighted.metadata["tolerance"]["met"] and np.prod(weighted.size) == np.prod(surf.size)


def test_each_null_vector_vanishes_exactly_on_the_splines_without_its_knot():
    fine = np.r_[[0.0] * 4, 0.1, 0.3, 0.3, 0.55, 0.8, 0.81, [1.0] * 4]  # simple knots and a double one
    xs, A = knot_removal._null_vectors(fine, 3)
    x = np.linspace(0, 1, 301)
    Bf = BSpline.design_matrix(x, fine, 3).toarray()
    for col, x0 in enumerate(xs):
        coarse = np.delete(fine, np.searchsorted(fine, x0))
        # scipy's coarse B-splines in the fine basis (least squares, exact): a^T of each is 0, and a is not 0
        T = np.linalg.lstsq(Bf, BSpline.design_matrix(x, coarse, 3).toarray(), rcond=None)[0]
        assert np.abs(A[:, col] @ T).max() < 1e-12 * np.abs(A[:, col]).max() and np.abs(A[:, col]).max() > 0


def test_the_summary_names_the_coarse_rounds_and_the_removal():
    x, y, z = scattered(10_000, 0, 0.01)  # the case above: coarse rounds, then a removal
    text = str(fit_surface(z, params=(x, y), tolerance=0.0105).summary())
    assert "(on every k-th point: 2000)" in text and "knots removed)" in text


@pytest.mark.parametrize("axis", [0, 1])
def test_the_coarser_normal_equations_are_the_kronecker_products_of_the_insertion_matrix(axis):
    rng = np.random.default_rng(5)
    M, N = 6, 5
    A = rng.standard_normal((80, M * N))
    G, h = A.T @ A, A.T @ rng.standard_normal((80, 2))
    fine = np.r_[[0.0] * 4, 0.3, 0.6, [1.0] * 4] if axis == 0 else np.r_[[0.0] * 4, 0.45, [1.0] * 4]
    T1 = insertion_matrix(np.r_[[0.0] * 4, 0.3, [1.0] * 4] if axis == 0 else np.r_[[0.0] * 4, [1.0] * 4], fine, 3)
    T = np.kron(T1, np.eye(N)) if axis == 0 else np.kron(np.eye(M), T1)  # the net in C order, as the rows
    G2, h2 = knot_removal._coarser(G, h, T1, (M, N), axis)
    assert np.allclose(G2, T.T @ G @ T, rtol=1e-12, atol=1e-10) and np.allclose(h2, T.T @ h, rtol=1e-12, atol=1e-10)


@pytest.mark.parametrize("axis", [0, 1])
def test_the_constrained_fit_carried_into_the_coarser_space_is_its_least_squares_fit_and_inverse(axis):
    rng = np.random.default_rng(7)
    U, V = np.r_[[0.0] * 4, 0.3, 0.6, [1.0] * 4], np.r_[[0.0] * 4, 0.45, 0.7, [1.0] * 4]
    M, N = 6, 6
    A = rng.standard_normal((90, M * N))
    G, h = A.T @ A, A.T @ rng.standard_normal((90, 2))
    c, H = knot_removal._solve_and_invert(G, h)
    knots = [U, V]
    xs, nulls = knot_removal._null_vectors(knots[axis], 3)
    (smaller,) = knot_removal._without(knots[axis], xs[0])
    T1 = insertion_matrix(smaller, knots[axis], 3)
    H2, c2 = knot_removal._coarser(*knot_removal._constrain(c, H, nulls[:, 0], (M, N), axis),
                                   np.linalg.solve(T1.T @ T1, T1.T).T, (M, N), axis)
    T = np.kron(T1, np.eye(N)) if axis == 0 else np.kron(np.eye(M), T1)  # the oracle: T^T G T solved anew
    assert np.allclose(c2, np.linalg.solve(T.T @ G @ T, T.T @ h), rtol=1e-9, atol=1e-12)
    assert np.allclose(H2, np.linalg.inv(T.T @ G @ T), rtol=1e-8, atol=1e-12)


def test_one_cholesky_factor_gives_the_fit_and_the_inverse_and_a_singular_matrix_prices_nothing():
    rng = np.random.default_rng(6)
    A = rng.standard_normal((50, 12))
    G, h = A.T @ A, rng.standard_normal((12, 3))
    c, H = knot_removal._solve_and_invert(G, h)
    assert np.allclose(H, np.linalg.inv(G), rtol=1e-9, atol=1e-12) and np.allclose(H, H.T, rtol=0, atol=0)
    assert np.allclose(c, np.linalg.solve(G, h), rtol=1e-9, atol=1e-12)
    G[0], G[:, 0] = 0.0, 0.0  # a basis function without data: not positive definite
    assert knot_removal._solve_and_invert(G, h) is None
    U = V = np.r_[[0.0] * 4, 0.5, [1.0] * 4]  # a 5 x 5 net with such a function: no candidate priced
    S = rng.standard_normal((40, 25))
    S[:, 7] = 0.0
    assert knot_removal._greedy(S.T @ S, np.zeros((25, 1)), (U, V), (3, 3), 0.0, 1.0, True)[3] == 0


def test_the_solve_keeps_the_normal_equations_it_solved_and_removal_reads_them():
    x, y, z = scattered(2500, 4, 0.01)
    U = np.r_[[0.0] * 4, 0.2, 0.4, 0.5, 0.75, [1.0] * 4]
    V = np.r_[[0.0] * 4, 0.3, 0.35, 0.7, [1.0] * 4]
    B = np.einsum("ri,rj->rij", BSpline.design_matrix(x, U, 3).toarray(),
                  BSpline.design_matrix(y, V, 3).toarray()).reshape(len(x), -1)  # scipy's rows: the oracle
    w = np.random.default_rng(5).uniform(0.5, 2.0, len(x))
    rows = SplineRows(x, U, 3), SplineRows(y, V, 3)
    for weights in (None, w):
        sol = solve_scattered(*rows, z, weights, residual=True, keep_normal=True)
        Bw = B if weights is None else B * weights[:, None]
        assert np.allclose(np.asarray(sol.normal.G), B.T @ Bw, rtol=1e-12, atol=1e-12)  # (dense: a plain solve's)
        assert np.allclose(sol.normal.h[:, 0], Bw.T @ z, rtol=1e-12, atol=1e-12)
        assert sol.normal.n_data == len(x)
    assert solve_scattered(*rows, z).normal is None  # only where asked for
    C = solve_scattered(*rows, z[:, None]).coefficients
    fp = lsq_energy(x, y, z, U, V)
    kept = solve_scattered(*rows, z[:, None], keep_normal=True).normal.G
    given = remove_knots(rows, z[:, None], None, (U, V), (3, 3), C, fp, fp * 1.3, G=kept)
    dense = remove_knots(rows, z[:, None], None, (U, V), (3, 3), C, fp, fp * 1.3, G=B.T @ B)
    again = remove_knots(rows, z[:, None], None, (U, V), (3, 3), C, fp, fp * 1.3)
    assert given[3] >= 1 and given[3] == dense[3] == again[3]
    for a, b in zip(given[:2] + dense[:2], again[:2] * 2):
        assert np.array_equal(a, b)
    assert given[2] == pytest.approx(again[2], rel=1e-10) and dense[2] == pytest.approx(again[2], rel=1e-10)


def test_removal_after_the_rounds_reads_the_last_rounds_normal_matrix_not_a_second_pass(monkeypatch):
    x, y, z = scattered(10_000, 0, 0.01)
    surf = fit_surface(z, params=(x, y), tolerance=0.0105)

    def no_second_pass(*args, **kwargs):
        raise AssertionError("knot removal accumulated G again")

    monkeypatch.setattr(knot_removal, "tensor_normal_equations", no_second_pass)
    again = fit_surface(z, params=(x, y), tolerance=0.0105)
    assert again.metadata["tolerance"]["rounds"][-1].get("removed", 0) >= 1
    assert again.metadata["tolerance"]["rounds"] == surf.metadata["tolerance"]["rounds"]
    assert [np.array_equal(a, b) for a, b in zip(again.knots, surf.knots)] == [True, True]
