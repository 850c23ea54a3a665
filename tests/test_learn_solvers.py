"""Tests of the solvers in funcnets.learn: constrained least squares, LP, penalties.

Oracles: a direct KKT solve (numpy), independent linprog formulations with
split variables, the augmented least-squares form of a penalty, and an
explicit hat matrix for GCV.
"""

import numpy as np
import pytest
import scipy.optimize

from funcnets.errors import FitError, SingularSystemError
from funcnets.learn.lp import solve_lp
from funcnets.learn.lstsq import MatrixSystem, null_space, solve_lstsq
from funcnets.learn.penalty import LAMBDA_GRID, choose_penalty, penalized_solve


def _problem(seed, n=60, p=7, m=2, d=1):
    rng = np.random.default_rng(seed)
    return (rng.standard_normal((n, p)), rng.standard_normal((n, d)), rng.standard_normal((m, p)),
            rng.standard_normal(m), rng.random(n) + 0.5)


def _kkt(A, b, C, d, w=None):
    W = np.ones(len(A)) if w is None else w
    G = A.T @ (A * W[:, None])
    p, m = A.shape[1], len(C)
    K = np.block([[2 * G, C.T], [C, np.zeros((m, m))]])
    rhs = np.vstack([2 * A.T @ (b * W[:, None]), np.broadcast_to(d[:, None], (m, b.shape[1]))])
    return np.linalg.solve(K, rhs)[:p]


@pytest.mark.parametrize("method", ["qr", "cholesky"])
@pytest.mark.parametrize("weighted", [False, True])
def test_constrained_lstsq_agrees_with_direct_kkt_solve(method, weighted):
    A, b, C, d, w = _problem(0, d=2)
    w = w if weighted else None
    sol = solve_lstsq(MatrixSystem(A, b, chunk_rows=16), C, d, weights=w, method=method)
    np.testing.assert_allclose(sol.coefficients, _kkt(A, b, C, d, w), atol=1e-11)
    np.testing.assert_allclose(C @ sol.coefficients, np.column_stack([d, d]), atol=1e-12)
    assert sol.n_constraints == 2 and sol.n_free == 5 and sol.rank == 5


def test_unconstrained_lstsq_matches_numpy_and_reports_condition():
    A, b, *_ = _problem(1)
    sol = solve_lstsq(MatrixSystem(A, b))
    expected, *_ = np.linalg.lstsq(A, b, rcond=None)
    np.testing.assert_allclose(sol.coefficients, expected, atol=1e-12)
    assert sol.condition == pytest.approx(np.linalg.cond(A), rel=1e-10)
    np.testing.assert_allclose(sol.rss, ((A @ expected - b) ** 2).sum(0), rtol=1e-10)


def test_cholesky_path_is_refined_when_conditioning_is_moderate():
    x = np.linspace(0, 1, 400)
    A = np.vander(x, 7, increasing=True)  # cond ~ 1e4
    b = (A @ np.arange(1.0, 8.0))[:, None]
    sol = solve_lstsq(MatrixSystem(A, b), method="cholesky")
    assert sol.method == "cholesky+refined"
    np.testing.assert_allclose(sol.coefficients[:, 0], np.arange(1.0, 8.0), atol=1e-8)


def test_auto_falls_back_to_qr_when_normal_equations_are_untrustworthy(monkeypatch):
    import funcnets.learn.lstsq as lstsq

    monkeypatch.setattr(lstsq, "QR_LIMIT", 10)
    x = np.linspace(0, 1, 300)
    A = np.vander(x, 12, increasing=True)  # cond ~ 1e8: beyond NORMAL_LIMIT
    b = (A @ np.ones(12))[:, None]
    sol = lstsq.solve_lstsq(MatrixSystem(A, b))
    assert sol.method == "qr"
    np.testing.assert_allclose(sol.coefficients[:, 0], 1.0, atol=1e-5)


def test_dependent_constraints_are_accepted_and_inconsistent_ones_refused():
    A, b, C, d, _ = _problem(2)
    C2, d2 = np.vstack([C, 2 * C[0]]), np.concatenate([d, [2 * d[0]]])
    sol = solve_lstsq(MatrixSystem(A, b), C2, d2)
    np.testing.assert_allclose(sol.coefficients, _kkt(A, b, C, d), atol=1e-11)
    assert sol.n_constraints == 2
    with pytest.raises(FitError, match="inconsistent"):
        null_space(C2, np.concatenate([d, [2 * d[0] + 1]]), A.shape[1], 1)


def test_singular_system_error_gives_condition_number_and_the_culprits():
    A, b, *_ = _problem(3, p=4)
    A = np.column_stack([A, A[:, 1] + A[:, 2]])
    labels = ["f[0]", "f[1]", "g[0]", "h[0]", "h[1]"]
    with pytest.raises(SingularSystemError, match=r"condition number [0-9.e+]+") as info:
        solve_lstsq(MatrixSystem(A, b, labels=labels, name="demo"))
    assert "'demo'" in str(info.value) and "f" in str(info.value) and "h" in str(info.value)


# -- linear programming ----------------------------------------------------------------
def _split_linprog(A, b, kind):
    """Independent LP: a = u - v with u, v >= 0 (and dense matrices)."""
    n, p = A.shape
    if kind == "minimax":
        c = np.r_[np.zeros(2 * p), 1.0]
        A_ub = np.block([[A, -A, -np.ones((n, 1))], [-A, A, -np.ones((n, 1))]])
    else:
        c = np.r_[np.zeros(2 * p), np.ones(n)]
        A_ub = np.block([[A, -A, -np.eye(n)], [-A, A, -np.eye(n)]])
    res = scipy.optimize.linprog(c, A_ub=A_ub, b_ub=np.r_[b, -b], bounds=(0, None), method="highs-ipm")
    assert res.status == 0
    return res.fun


@pytest.mark.parametrize("kind", ["minimax", "l1"])
def test_lp_objective_agrees_with_independent_linprog(kind):
    rng = np.random.default_rng(4)
    A = rng.standard_normal((40, 5))
    b = A @ rng.standard_normal(5) + rng.standard_normal(40) * 0.1
    sol = solve_lp(A, b, method=kind)
    r = np.abs(A @ sol.coefficients[:, 0] - b)
    achieved = r.max() if kind == "minimax" else r.sum()
    expected = _split_linprog(A, b, kind)
    assert achieved == pytest.approx(expected, rel=1e-7)
    assert sol.objective[0] == pytest.approx(expected, rel=1e-7)


def test_lp_respects_equality_constraints():
    rng = np.random.default_rng(5)
    A, b = rng.standard_normal((30, 4)), rng.standard_normal(30)
    C, d = np.array([[1.0, 1.0, 0.0, 0.0]]), np.array([0.5])
    sol = solve_lp(A, b, C, d, method="minimax")
    assert float((C @ sol.coefficients[:, 0])[0]) == pytest.approx(0.5, abs=1e-9)


# -- penalties -------------------------------------------------------------------------
def test_penalized_solution_equals_augmented_least_squares():
    rng = np.random.default_rng(6)
    A, b = rng.standard_normal((50, 8)), rng.standard_normal((50, 1))
    D = np.diff(np.eye(8), n=2, axis=0)
    lam = 0.7
    y, rss, edf = penalized_solve(A.T @ A, A.T @ b, (b * b).sum(0), D.T @ D, lam)
    augmented = np.vstack([A, np.sqrt(lam) * D])
    expected, *_ = np.linalg.lstsq(augmented, np.vstack([b, np.zeros((6, 1))]), rcond=None)
    np.testing.assert_allclose(y, expected, atol=1e-12)
    hat = A @ np.linalg.solve(A.T @ A + lam * D.T @ D, A.T)
    assert edf == pytest.approx(np.trace(hat), rel=1e-10)
    assert rss[0] == pytest.approx(float(((A @ y - b) ** 2).sum()), rel=1e-9)


def test_gcv_choice_minimizes_the_explicit_gcv_score():
    rng = np.random.default_rng(7)
    x = np.sort(rng.random(80))
    A = np.vander(x, 10, increasing=True)
    b = (np.sin(6 * x) + 0.05 * rng.standard_normal(80))[:, None]
    D = np.diff(np.eye(10), n=2, axis=0)
    G, P = A.T @ A, D.T @ D
    lam, score = choose_penalty(G, A.T @ b, (b * b).sum(0), P, 80)

    def gcv(l):
        H = A @ np.linalg.solve(G + l * P, A.T)
        r = b[:, 0] - H @ b[:, 0]
        return 80 * (r @ r) / (80 - np.trace(H)) ** 2

    assert score == pytest.approx(gcv(lam), rel=1e-6)
    scale = np.trace(G) / np.trace(P)
    others = [gcv(l) for l in LAMBDA_GRID[::8] * scale if l > 1e-6 * scale]
    assert score <= min(others) * (1 + 1e-9)
