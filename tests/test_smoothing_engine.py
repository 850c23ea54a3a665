"""One smoothing engine: the general learner and the tensor learner choose the same weight.

The general path (``solve_lstsq(..., penalty="gcv")``, used by ``fn.fit`` for every model
that is not one tensor block, and by the streamed fit through ``solve_normal``) and the
tensor path (``solve_tensor_normal``, used by ``fit_surface``) search the smoothing weight
with the same code (:func:`funcnets.learn.tensor_gcv.choose_weight`).  Oracles: on random
tensor-product problems, with and without weights and constraints, both choose the same
weight and edf; the weight minimizes the GCV score computed naively (dense hat matrix,
explicit trace) and the constrained fit equals a KKT solve of the penalized problem.
"""

import numpy as np
import pytest
from scipy.interpolate import BSpline

from funcnets.learn.chunked import solve_normal
from funcnets.learn.lstsq import MatrixSystem, normal_equations, solve_lstsq
from funcnets.learn.tensor_normal import solve_tensor_normal, tensor_normal_equations


def _problem(seed):
    """A random scattered tensor problem: design, data, weights, thin-plate-like penalty, constraints."""
    rng = np.random.default_rng(seed)
    M, N = rng.integers(5, 9, size=2)
    n = int(rng.integers(60, 240))
    u, v = rng.random((2, n))
    ks = np.r_[[0.0] * 3, np.linspace(0, 1, M - 2), [1.0] * 3]
    kt = np.r_[[0.0] * 3, np.linspace(0, 1, N - 2), [1.0] * 3]
    Bs = BSpline.design_matrix(u, ks, 3).toarray()
    Bt = BSpline.design_matrix(v, kt, 3).toarray()
    z = np.sin(2 + 3 * u * rng.random()) * np.cos(2 * v) + 0.05 * rng.standard_normal(n)
    Ds, Dt = np.diff(np.eye(M), 2, axis=0), np.diff(np.eye(N), 2, axis=0)
    P = np.kron(Ds.T @ Ds, np.eye(N)) + np.kron(np.eye(M), Dt.T @ Dt)
    w = rng.uniform(0.5, 2.0, n) if seed % 2 else None
    C = d = None
    if seed % 3 == 0:  # the first row of control points fixed at 0 (a prescribed boundary curve)
        C = np.zeros((N, M * N))
        C[np.arange(N), np.arange(N)] = 1.0
        d = np.zeros(N)
    A = np.einsum("ri,rj->rij", Bs, Bt).reshape(n, M * N)
    return Bs, Bt, A, z, w, P, C, d


def _tensor(Bs, Bt, z, w, P, C, d):
    normal = tensor_normal_equations(Bs, Bt, z, weights=w)
    sol = solve_tensor_normal(normal, penalty=(P, "gcv"), constraints=None if C is None else (C, d))
    return sol.smoothing["weight"], sol.smoothing["edf"], np.asarray(sol.coefficients).reshape(-1)


@pytest.mark.parametrize("seed", range(20))
def test_general_and_tensor_paths_choose_the_same_weight(seed):
    Bs, Bt, A, z, w, P, C, d = _problem(seed)
    general = solve_lstsq(MatrixSystem(A, z), C, d, weights=w, penalty="gcv", penalty_matrix=P)
    weight, edf, coef = _tensor(Bs, Bt, z, w, P, C, d)
    assert general.penalty == pytest.approx(weight, rel=1e-6)
    assert general.edf == pytest.approx(edf, rel=1e-8, abs=1e-8)
    np.testing.assert_allclose(general.coefficients[:, 0], coef, rtol=1e-6, atol=1e-8 * np.abs(coef).max())


@pytest.mark.parametrize("seed", [0, 1, 3, 4])
def test_the_weight_minimizes_the_naive_gcv_score(seed):
    Bs, Bt, A, z, w, P, C, d = _problem(seed)
    sol = solve_lstsq(MatrixSystem(A, z), C, d, weights=w, penalty="gcv", penalty_matrix=P)
    sw = np.ones(len(z)) if w is None else np.sqrt(w)
    Aw, zw = A * sw[:, None], z * sw
    Z = np.eye(A.shape[1]) if C is None else np.linalg.svd(C)[2][len(C):].T  # null space of C

    def gcv(lam):  # constrained fit (c = Z y, d = 0), hat matrix of the weighted rows, explicitly
        AZ = Aw @ Z
        H = AZ @ np.linalg.solve(AZ.T @ AZ + lam * Z.T @ P @ Z, AZ.T)
        r = zw - H @ zw
        return len(z) * (r @ r) / (len(z) - np.trace(H)) ** 2, np.trace(H)

    score, edf = gcv(sol.penalty)
    assert sol.gcv == pytest.approx(score, rel=1e-7)
    assert sol.edf == pytest.approx(edf, rel=1e-8)
    for factor in (0.5, 0.8, 0.95, 1.05, 1.25, 2.0):  # a local minimum, beyond the search's tolerance
        assert gcv(sol.penalty * factor)[0] >= score * (1 - 1e-9)


def test_a_constrained_penalized_fit_is_the_kkt_solution_at_its_weight():
    """The particular solution is P-orthogonal to the constraints' null space, so the reduced
    problem is the penalized fit itself (before, a weight-dependent term was dropped)."""
    Bs, Bt, A, z, w, P, C, d = _problem(3)
    d = np.linspace(-0.5, 0.5, len(d))  # a boundary curve that is not zero: the dropped term mattered
    for penalty in (0.3, "gcv"):
        sol = solve_lstsq(MatrixSystem(A, z), C, d, weights=w, penalty=penalty, penalty_matrix=P)
        lam, K = sol.penalty, A.shape[1]
        W = np.ones(len(z)) if w is None else w
        kkt = np.block([[A.T @ (A * W[:, None]) + lam * P, C.T], [C, np.zeros((len(C), len(C)))]])
        expected = np.linalg.solve(kkt, np.r_[A.T @ (W * z), d])[:K]
        np.testing.assert_allclose(sol.coefficients[:, 0], expected, rtol=1e-8, atol=1e-9)


def test_the_streamed_general_solve_is_the_in_memory_one():
    Bs, Bt, A, z, w, P, C, d = _problem(6)
    system = MatrixSystem(A, z)
    memory = solve_lstsq(system, C, d, weights=w, penalty="gcv", penalty_matrix=P)
    G, h, bb = normal_equations(system, w)
    blocks = [type("B", (), {"basis": type("Pen", (), {"penalty": lambda self, order: P})(),
                             "columns": slice(0, A.shape[1])})()]
    named = type("S", (), {"name": "demo", "labels": None, "n_rows": len(z), "n_columns": A.shape[1],
                           "n_data_rows": len(z), "blocks": blocks})()
    streamed = solve_normal(named, G, h, bb, C, d, "gcv", 1e12)
    assert streamed.penalty == pytest.approx(memory.penalty, rel=1e-10)
    assert streamed.edf == pytest.approx(memory.edf, rel=1e-10)
    np.testing.assert_allclose(streamed.coefficients, memory.coefficients, rtol=1e-10, atol=1e-12)



@pytest.mark.parametrize("n", [200, 38, 36])
def test_the_search_and_a_fixed_weight_fit_score_with_one_gcv_formula(n):
    """The search's curve (:func:`choose_weight`'s trial scores) and a fit at one of its trial
    weights report the GCV score of one function (:func:`funcnets.learn.smoothing.gcv_score`):
    equal where ``n - edf > 0.5``; where the fit (nearly) interpolates (36 coefficients) the
    curve holds NaN and the fit reports ``None`` (before: a huge number, or inf)."""
    from funcnets.learn.smoothing import NormalEquations, choose_weight, gcv_score

    rng = np.random.default_rng(n)
    u, v = rng.random((2, n))
    knots = np.r_[[0.0] * 3, np.linspace(0, 1, 4), [1.0] * 3]  # 6 x 6 coefficients
    Bs, Bt = (BSpline.design_matrix(x, knots, 3).toarray() for x in (u, v))
    A = np.einsum("ri,rj->rij", Bs, Bt).reshape(n, 36)
    z = np.sin(3 * u) * np.cos(2 * v) + 0.05 * rng.standard_normal(n)
    D = np.diff(np.eye(6), 2, axis=0)
    P = np.kron(D.T @ D, np.eye(6)) + np.kron(np.eye(6), D.T @ D)
    _, info = choose_weight(NormalEquations(A.T @ A, A.T @ z[:, None], np.array([z @ z]), n), P)
    undefined = 0
    for k in (0, 10, len(info["weights"]) // 2, len(info["weights"]) - 1):
        weight, score = info["weights"][k], info["scores"][k]
        sol = solve_lstsq(MatrixSystem(A, z), penalty=float(weight), penalty_matrix=P)
        if np.isnan(score):
            undefined += 1
            assert n - sol.edf <= 0.5 and sol.gcv is None
        elif n - sol.edf > 5:  # (nearer interpolation the curve's rss, from its spectrum, cancels)
            assert sol.gcv == pytest.approx(score, rel=1e-6)
        if sol.gcv is not None:
            assert sol.gcv == pytest.approx(float(gcv_score(n, np.sum(sol.rss), sol.edf)), rel=1e-12)
    assert undefined == (1 if n == 36 else 0)
