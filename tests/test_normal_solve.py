"""The one solve of penalized, constrained normal equations (funcnets.learn.tensor._equations).

Oracle: scipy.linalg.lstsq on the stacked system ``[A; sqrt(lam) L] c = [b; 0]``
with the constraints ``C c = d`` eliminated by an explicit null space
(``c = c0 + Z y``, ``Z = scipy.linalg.null_space(C)``), which shares no code
with either back-end.  The back-ends are compared with it and with each other,
directly and through their callers: the general learner (``solve_lstsq``,
``solve_normal``) and the tensor block (``solve_tensor_normal``).
"""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.interpolate import BSpline

import funcnets.learn.tensor._equations as equations
from funcnets.errors import SingularSystemError
from funcnets.learn.lstsq import MatrixSystem, solve_lstsq, solve_normal
from funcnets.learn.solvers.lstsq import _gradient, normal_equations, weighted_residuals
from funcnets.learn.tensor import solve_tensor_normal, tensor_normal_equations
from funcnets.learn.tensor._equations import Augmented, NullSpace, refine
from funcnets.learn.tensor import _normal
from funcnets.learn.tensor._normal import face_splitting


def _refuse(factor, A):
    return AssertionError(f"refused: condition {factor.condition:.3g}")


def _oracle(A, b, L, lam, C, d):
    """Stacked least squares in the explicit null space of ``C`` (scipy.linalg.lstsq)."""
    c0 = np.linalg.lstsq(C, d, rcond=None)[0] if C is not None else np.zeros((A.shape[1], b.shape[1]))
    Z = sla.null_space(C) if C is not None else np.eye(A.shape[1])
    M = np.vstack([A @ Z, np.sqrt(lam) * L @ Z])
    rhs = np.vstack([b - A @ c0, -np.sqrt(lam) * L @ c0])
    return c0 + Z @ sla.lstsq(M, rhs)[0]


def _problem(seed, n=80, p=12, m=3, d=2):
    rng = np.random.default_rng(seed)
    A, b = rng.standard_normal((n, p)), rng.standard_normal((n, d))
    L = np.diff(np.eye(p), 2, axis=0)  # a second-difference penalty: P = L^T L, null space of dimension 2
    C, dv = rng.standard_normal((m, p)), rng.standard_normal((m, d))
    return A, b, L, 10.0 ** rng.uniform(-3, 1), C, dv


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("constrained", [False, True])
def test_both_back_ends_equal_the_stacked_oracle(seed, constrained):
    A, b, L, lam, C, d = _problem(seed)
    C, d = (C, d) if constrained else (None, None)
    ref = _oracle(A, b, L, lam, C, d)
    G, h, bb = A.T @ A, A.T @ b, np.sum(b * b, axis=0)
    P = L.T @ L
    constraints = None if C is None else (C, d)
    dense = NullSpace(G, h, bb, constraints, P).solve(lam, 1e12, _refuse).coefficients
    augmented = Augmented(sp.csr_array(G), h, constraints, sp.csr_array(P)).solve(lam, 1e12, _refuse).coefficients
    np.testing.assert_allclose(dense, ref, atol=1e-9)
    np.testing.assert_allclose(augmented, ref, atol=1e-9)
    np.testing.assert_allclose(dense, augmented, atol=1e-9)
    if constrained:
        np.testing.assert_allclose(C @ dense, d, atol=1e-10)
        np.testing.assert_allclose(C @ augmented, d, atol=1e-10)


@pytest.mark.parametrize("seed", range(4))
def test_the_general_learner_solves_through_the_null_space_back_end(seed):
    A, b, L, lam, C, d = _problem(seed)
    ref = _oracle(A, b, L, lam, C, d)
    sol = solve_lstsq(MatrixSystem(A, b, chunk_rows=17), C, d, penalty=lam, penalty_matrix=L.T @ L)
    np.testing.assert_allclose(sol.coefficients, ref, atol=1e-9)
    assert sol.method == "penalized-cholesky" and sol.n_constraints == 3
    # edf = trace of the hat matrix of the reduced, penalized fit (explicit, in the oracle's null space)
    Z = sla.null_space(C)
    AZ, LZ = A @ Z, L @ Z
    hat = AZ @ np.linalg.solve(AZ.T @ AZ + lam * LZ.T @ LZ, AZ.T)
    assert sol.edf == pytest.approx(np.trace(hat), rel=1e-9)
    np.testing.assert_allclose(sol.rss, np.sum((b - A @ ref) ** 2, axis=0), rtol=1e-9)


def _tensor_problem(seed, M=6, N=5, n=400, d=1):
    rng = np.random.default_rng(seed)
    u, v = rng.random(n), rng.random(n)
    ks = np.r_[0, 0, 0, np.linspace(0, 1, M - 1), 1, 1, 1]
    kt = np.r_[0, 0, 0, np.linspace(0, 1, N - 1), 1, 1, 1]
    Bs, Bt = BSpline.design_matrix(u, ks, 3), BSpline.design_matrix(v, kt, 3)
    z = np.sin(3 * u)[:, None] * np.cos(2 * v)[:, None] + 0.05 * rng.standard_normal((n, d))
    return Bs, Bt, z, rng


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("dense_limit", [400, 4])
def test_the_tensor_block_equals_the_oracle_dense_and_banded(seed, dense_limit, monkeypatch):
    monkeypatch.setattr(equations, "DENSE_LIMIT", dense_limit)  # 4: the banded Cholesky
    Bs, Bt, z, rng = _tensor_problem(seed)
    M, N = Bs.shape[1], Bt.shape[1]
    A = face_splitting(Bs.toarray(), Bt.toarray())
    Ds, Dt = np.diff(np.eye(M), 2, axis=0), np.diff(np.eye(N), 2, axis=0)
    L = np.vstack([np.kron(Ds, np.eye(N)), np.kron(np.eye(M), Dt)])
    C, d = rng.standard_normal((2, M * N)), rng.standard_normal(2)
    lam = 10.0 ** rng.uniform(-4, -1)
    sol = solve_tensor_normal(tensor_normal_equations(Bs, Bt, z), penalty=(sp.csr_array(L.T @ L), lam),
                              constraints=(C, d))
    ref = _oracle(A, z, L, lam, C, d[:, None])
    np.testing.assert_allclose(np.ravel(sol.coefficients), ref.ravel(), atol=1e-8)
    assert sol.method == "scattered-cholesky+penalty+constraints"


def test_refinement_is_one_step_for_both_back_ends():
    """An ill-conditioned plain system: one step with the exact residual's gradient moves both
    back-ends' Cholesky solutions to the QR answer, by the same :func:`refine`."""
    x = np.linspace(0, 1, 300)
    A = np.vander(x, 8, increasing=True)  # cond ~ 1e5: the normal equations lose ~10 digits
    c_true = np.arange(1.0, 9.0)[:, None]
    b = A @ c_true
    G, h = A.T @ A, A.T @ b
    for back_end in (NullSpace(G, h), Augmented(sp.csr_array(G), h)):
        solved = back_end.solve(0.0, 1e6, _refuse)
        before = np.max(np.abs(solved.coefficients - c_true))
        after, rss = refine(solved, G, A.T @ (b - A @ solved.coefficients), np.zeros(1))
        assert np.max(np.abs(after - c_true)) < min(before, 1e-7)
        assert rss.shape == (1,) and rss[0] >= 0


def test_summed_normal_equations_solve_as_the_rows_do():
    A, b, _, _, C, d = _problem(3)
    system = MatrixSystem(A, b, chunk_rows=11)
    G, h, bb = normal_equations(system)
    streamed = solve_normal(system, G, h, bb, C, d)
    np.testing.assert_allclose(streamed.coefficients, solve_lstsq(system, C, d, method="qr").coefficients,
                               atol=1e-10)
    np.testing.assert_allclose(streamed.coefficients, _oracle(A, b, np.zeros((0, 12)), 0.0, C, d), atol=1e-10)


def test_the_residual_pass_sums_the_weighted_rss():
    A, b, *_ = _problem(5)
    w = np.random.default_rng(0).random(len(A))
    coef = np.ones((A.shape[1], b.shape[1]))
    parts = list(weighted_residuals(MatrixSystem(A, b, chunk_rows=9), coef, w))
    np.testing.assert_allclose(sum(rss for *_, rss in parts), np.sum(w[:, None] * (b - A @ coef) ** 2, axis=0),
                               rtol=1e-12)
    np.testing.assert_allclose(np.vstack([r for _, r, _ in parts]), b - A @ coef)


def test_the_refinement_gradient_is_the_residual_pass_weighted():
    """The refinement's gradient and the error pass's residuals come from one pass over the
    chunks: the gradient is ``A^T W r`` of the residuals :func:`weighted_residuals` yields."""
    A, b, *_ = _problem(5)
    w = np.random.default_rng(1).random(len(A))
    coef = np.random.default_rng(2).standard_normal((A.shape[1], b.shape[1]))
    system = MatrixSystem(A, b, chunk_rows=9)
    r = np.vstack([r for _, r, _ in weighted_residuals(system, coef, w)])
    for weights, W in ((w, w), (None, np.ones(len(A)))):
        expected = A.T @ (W[:, None] * (b - A @ coef))  # the dense oracle
        np.testing.assert_allclose(_gradient(system, coef, weights), expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(A.T @ (W[:, None] * r), expected, rtol=1e-12, atol=1e-12)


def test_one_advice_for_the_general_and_the_tensor_refusals():
    A = np.ones((10, 2))  # two equal columns: singular
    with pytest.raises(SingularSystemError) as general:
        solve_lstsq(MatrixSystem(A, np.arange(10.0)), method="cholesky")
    Bs, Bt, z, _ = _tensor_problem(0)
    keep = Bs.toarray()[:, -1] == 0  # the last s-function sees no data
    with pytest.raises(SingularSystemError) as tensor:
        solve_tensor_normal(tensor_normal_equations(Bs[keep], Bt[keep], z[keep]))
    tail = "Add data where they are missing (in the unsupported knot intervals)"
    general, tensor = str(general.value), str(tensor.value)
    assert tail in general and tail in tensor
    assert general[general.index(tail):] == tensor[tensor.index(tail):]
    assert "Fix the gauge with constraints" in general and "Fix the gauge" not in tensor


@pytest.mark.parametrize("ill", [False, True])
def test_the_general_and_the_tensor_solves_agree_on_a_weighted_tensor_problem(ill, monkeypatch):
    """The same weighted problem as a general system and as a tensor block: Cholesky on both sides
    when well conditioned, QR of the rows on both sides when the normal equations cannot be
    trusted (the first s-function seen only where it is about 1e-6)."""
    from funcnets.learn.solvers import lstsq
    from funcnets.learn.tensor import solve_tensor_lstsq

    monkeypatch.setattr(lstsq, "QR_LIMIT", 10)  # the general learner starts from its normal equations too
    Bs, Bt, z, rng = _tensor_problem(1, n=1500)
    if ill:
        s = rng.random(4000)
        s, v = s[s > 0.244], rng.random(int(np.sum(s > 0.244)))
        knots = np.r_[0, 0, 0, np.linspace(0, 1, 5), 1, 1, 1]
        Bs, Bt = BSpline.design_matrix(s, knots, 3), BSpline.design_matrix(v, knots, 3)
        z = (np.cos(2 * s) * v)[:, None] + 1e-3 * rng.standard_normal((len(s), 1))
    w = rng.random(Bs.shape[0]) + 0.5
    A = face_splitting(Bs.toarray(), Bt.toarray())
    general = solve_lstsq(MatrixSystem(A, z), weights=w)
    tensor = solve_tensor_lstsq(Bs, Bt, z[:, 0], weights=w)
    oracle = sla.lstsq(A * np.sqrt(w)[:, None], z * np.sqrt(w)[:, None])[0]
    if ill:
        assert np.linalg.cond(A * np.sqrt(w)[:, None]) > 1e7  # the premise: past NORMAL_LIMIT
        assert (general.method, tensor.method) == ("qr", "scattered-qr")
    else:
        assert general.method.startswith("cholesky") and tensor.method.startswith("scattered-cholesky")
    for sol in (general, tensor):
        np.testing.assert_allclose(A @ np.ravel(sol.coefficients), (A @ oracle)[:, 0], atol=1e-9)
    np.testing.assert_allclose(general.rss, tensor.rss, rtol=1e-8)


def _tensor_gram(rng, M, N, n, squeeze):
    """The Gram matrix of a cubic tensor fit to ``n`` random points, crowded toward s = 0 by ``squeeze``."""
    knots = [np.r_[np.zeros(3), np.linspace(0, 1, K - 2), np.ones(3)] for K in (M, N)]
    s, t = rng.random(n) ** squeeze, rng.random(n)
    Bs, Bt = BSpline.design_matrix(s, knots[0], 3), BSpline.design_matrix(t, knots[1], 3)
    return tensor_normal_equations(Bs, Bt, rng.random(n)).G


@pytest.mark.parametrize("seed", range(12))
def test_the_banded_condition_estimate_is_lapacks_one_norm_estimate(seed):
    """The banded factorization's condition is ``sqrt`` of LAPACK's ``pocon`` estimate of ``cond_1(G)``
    (the dense path's, from the same algorithm), a lower bound within a factor 3 of the exact
    1-norm condition number (numpy), in at most 11 solves with the band."""
    rng = np.random.default_rng(seed)
    M, N = rng.integers(6, 18, 2)
    G = _tensor_gram(rng, M, N, int(rng.integers(4, 20) * M * N), rng.uniform(0.5, 2.5))
    dense = G.toarray()
    factor = equations._banded(sp.csr_array(G))
    lower, info = sla.lapack.dpotrf(dense, lower=1)
    assert info == 0
    rcond, _ = sla.lapack.dpocon(lower, np.max(np.abs(dense).sum(axis=0)), uplo="L")
    assert factor.condition == pytest.approx(np.sqrt(1 / rcond), rel=1e-6)  # (rounding x cond(G))
    exact = np.sqrt(np.linalg.cond(dense, 1))
    assert exact / 3 <= factor.condition <= exact * (1 + 1e-6)
    solves = []
    equations.inverse_norm(lambda b: solves.append(1) or factor.solve(b), G.shape[0])
    assert len(solves) <= 11


@pytest.mark.parametrize("seed", range(4))
def test_the_condition_estimate_takes_the_columns_of_the_inverse_from_the_band(seed, monkeypatch):
    """The estimate's columns ``G^-1 e_j`` come from the band's forward pass begun at ``j``: each is
    numpy's column of the inverse, and the condition is the one that full solves give."""
    rng = np.random.default_rng(seed)
    M, N = rng.integers(6, 14, 2)
    G = _tensor_gram(rng, M, N, int(rng.integers(4, 20) * M * N), rng.uniform(0.5, 2.5))
    K, dense = G.shape[0], G.toarray()
    real, caught = equations.inverse_norm, {}

    def spy(solve, K, max_steps=5, column=None):
        caught["column"] = column
        return real(solve, K, max_steps, column)

    monkeypatch.setattr(equations, "inverse_norm", spy)
    factor = equations._banded(sp.csr_array(G))
    inverse = np.linalg.inv(dense)
    for j in (0, 1, K // 2, K - 1):
        np.testing.assert_allclose(caught["column"](j), inverse[:, j], rtol=0, atol=1e-10 * np.max(np.abs(inverse)))
    full = np.sqrt(np.max(np.abs(dense).sum(axis=0)) * real(factor.solve, K))  # every solve a full one
    assert factor.condition == pytest.approx(full, rel=1e-10)


def test_the_banded_factor_solves_in_the_narrower_order(monkeypatch):
    """Reordered t-major (the narrower band) or not, the banded factor solves ``G`` and reports the
    same condition as the dense path on the same matrix (``pocon``, 1-norm)."""
    rng = np.random.default_rng(4)
    G = _tensor_gram(rng, 30, 8, 4000, 1.0)  # M N = 240 unknowns: t-major is the narrower band
    b = rng.standard_normal((240, 2))
    monkeypatch.setattr(equations, "DENSE_LIMIT", 4)
    banded = equations.factorize(G, ((4, 4), (30, 8)))
    monkeypatch.setattr(equations, "DENSE_LIMIT", 400)
    dense = equations.factorize(G, ((4, 4), (30, 8)))
    np.testing.assert_allclose(banded.solve(b), np.linalg.solve(G.toarray(), b), rtol=1e-9)
    assert banded.condition == pytest.approx(dense.condition, rel=1e-8)


def test_the_cell_index_table_is_every_cells_unknowns_and_kept_only_for_small_nets():
    for (M, N, ks, kt) in [(7, 5, 4, 4), (9, 6, 3, 2)]:
        table = _normal._cell_indices(M, N, ks, kt)
        naive = [[(ci + a) * N + (cj + b) for a in range(ks) for b in range(kt)]
                 for ci in range(M - ks + 1) for cj in range(N - kt + 1)]
        np.testing.assert_array_equal(table, naive)
        assert table is _normal._cell_indices(M, N, ks, kt) and not table.flags.writeable  # kept, shared
    M = 2 + int(np.sqrt(_normal.CACHED_CELL_INDICES))  # a net whose table is above the limit: made anew
    assert _normal._cell_indices(M, M, 4, 4) is not _normal._cell_indices(M, M, 4, 4)
