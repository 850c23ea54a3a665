"""One reduction of linear constraints (``funcnets.learn._null_space``), penalized or not.

The general learner (``solve_lstsq``), the tensor-block learner (``solve_tensor_normal``) and
the smoothing weight's search (``choose_weight``) meet equality constraints ``C c = d`` by the
one ``null_space``: dependent constraints count once, inconsistent ones are refused with one
error and one message, with or without a penalty, fixed or searched.  Oracle: the problem
reduced by hand -- scipy's ``null_space`` of the independent constraints and scipy's ``lstsq``
on the stacked, penalized rows ``[A Z; sqrt(lam) L Z]`` (``P = L^T L``).
"""

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.interpolate import BSpline

import funcnets as fn
from funcnets.learn.lstsq import MatrixSystem, null_space, solve_lstsq
from funcnets.learn.smoothing import NormalEquations, choose_weight
from funcnets.learn.tensor import solve_tensor_normal, tensor_normal_equations


def _problem(seed=0, M=6, N=5, n=300):
    """A scattered tensor problem, its roughness ``P = L^T L`` and two independent constraints."""
    rng = np.random.default_rng(seed)
    u, v = rng.random((2, n))
    ks = np.r_[[0.0] * 3, np.linspace(0, 1, M - 2), [1.0] * 3]
    kt = np.r_[[0.0] * 3, np.linspace(0, 1, N - 2), [1.0] * 3]
    Bs, Bt = BSpline.design_matrix(u, ks, 3).toarray(), BSpline.design_matrix(v, kt, 3).toarray()
    z = np.sin(3 * u) * np.cos(2 * v) + 0.05 * rng.standard_normal(n)
    Ds, Dt = np.diff(np.eye(M), 2, axis=0), np.diff(np.eye(N), 2, axis=0)
    L = np.vstack([np.kron(Ds, np.eye(N)), np.kron(np.eye(M), Dt)])
    C = np.zeros((2, M * N))
    C[0, 0], C[1, [1, 2]] = 1.0, (1.0, -1.0)  # c_0 = 0.1 and c_1 - c_2 = 0.2
    A = np.einsum("ri,rj->rij", Bs, Bt).reshape(n, M * N)
    return Bs, Bt, A, z, L, C, np.array([0.1, 0.2])


def _dependent(C, d):
    """The constraints with a third row: twice the first plus the second (same values)."""
    return np.vstack([C, 2 * C[0] + C[1]]), np.r_[d, 2 * d[0] + d[1]]


def _oracle(A, z, L, C, d, lam):
    """The penalized constrained fit, reduced by hand: ``c = c0 + Z y`` and scipy's lstsq on the rows."""
    c0, Z = np.linalg.lstsq(C, d, rcond=None)[0], sla.null_space(C)
    rows = np.vstack([A @ Z, np.sqrt(lam) * L @ Z])
    rhs = np.r_[z - A @ c0, -np.sqrt(lam) * L @ c0]
    return c0 + Z @ sla.lstsq(rows, rhs)[0]


def _fits(A, Bs, Bt, z, P, C, d, penalty):
    """The general and the tensor learner's ``(coefficients, weight, constraints counted)`` for ``penalty``."""
    general = solve_lstsq(MatrixSystem(A, z), C, d, penalty=penalty, penalty_matrix=P)
    tensor = solve_tensor_normal(tensor_normal_equations(Bs, Bt, z), penalty=(P, penalty), constraints=(C, d))
    return [(general.coefficients[:, 0], general.penalty, general.n_constraints),
            (np.asarray(tensor.coefficients).reshape(-1), tensor.smoothing["weight"],
             tensor.smoothing.get("constraints"))]


def test_a_penalized_fit_with_dependent_constraints_is_the_reduced_fit():
    Bs, Bt, A, z, L, C, d = _problem()
    P, (C3, d3) = L.T @ L, _dependent(C, d)
    for penalty in (1e-3, "gcv"):
        for (coef, lam, count), (_, lam2, _) in zip(_fits(A, Bs, Bt, z, P, C3, d3, penalty),
                                                    _fits(A, Bs, Bt, z, P, C, d, penalty)):
            assert lam == pytest.approx(lam2, rel=1e-8)  # the dependent row changes nothing
            assert count in (None, 2)  # counted once (the tensor path counts them where it searched)
            expected = _oracle(A, z, L, C, d, lam)
            np.testing.assert_allclose(coef, expected, rtol=0, atol=1e-8 * np.abs(expected).max())
            np.testing.assert_allclose(C3 @ coef, d3, atol=1e-10)
    normal = tensor_normal_equations(Bs, Bt, z)
    weight, info = choose_weight(normal, P, constraints=(C3, d3))
    assert info["constraints"] == 2  # the rank of C, as the general learner's n_constraints
    assert weight == pytest.approx(choose_weight(normal, P, constraints=(C, d))[0], rel=1e-8)


def _refusal(call):
    with pytest.raises(fn.ConstraintError) as info:
        call()
    return str(info.value)


def test_inconsistent_constraints_are_refused_alike_with_and_without_a_penalty():
    Bs, Bt, A, z, L, C, d = _problem(2)
    P, (C3, d3) = L.T @ L, _dependent(C, d)
    d3 = d3 + np.r_[0.0, 0.0, 0.5]  # the third row now contradicts the first two
    normal = tensor_normal_equations(Bs, Bt, z)
    messages = {_refusal(lambda: solve_lstsq(MatrixSystem(A, z), C3, d3)),
                _refusal(lambda: solve_tensor_normal(normal, constraints=(C3, d3)))}
    for penalty in (1e-3, "gcv"):
        messages |= {_refusal(lambda: solve_lstsq(MatrixSystem(A, z), C3, d3, penalty=penalty, penalty_matrix=P)),
                     _refusal(lambda: solve_tensor_normal(normal, penalty=(P, penalty), constraints=(C3, d3)))}
    messages.add(_refusal(lambda: choose_weight(normal, P, constraints=(C3, d3))))
    messages.add(_refusal(lambda: null_space(C3, d3, A.shape[1], 1)))
    assert len(messages) == 1, messages
    assert "The 3 equality constraints are inconsistent" in messages.pop()


def test_the_refusal_is_a_data_error_and_a_fit_error():
    C = np.array([[1.0, 0.0], [1.0, 0.0]])
    for kind in (fn.DataError, fn.FitError):
        with pytest.raises(kind, match="cannot all hold"):
            null_space(C, np.array([0.0, 1.0]), 2, 1)
    normal = NormalEquations(np.eye(2), np.ones((2, 1)), np.array([2.0]), 10)
    with pytest.raises(fn.DataError, match="cannot all hold"):
        choose_weight(normal, np.diag([0.0, 1.0]), constraints=(C, np.array([0.0, 1.0])))


def test_normal_rss_is_the_residual_sum_of_squares_of_every_learner():
    """The one rss from normal equations (``_null_space.normal_rss``), which the smoothing solve,
    the banded GCV curve, lstsq and the tensor solve all call, against the residual rows."""
    from funcnets.learn._null_space import normal_rss
    from funcnets.learn.smoothing import penalized_solve

    rng = np.random.default_rng(3)
    A, b, w = rng.standard_normal((40, 6)), rng.standard_normal((40, 2)), rng.random(40)
    c = rng.standard_normal((6, 2))
    G, h, bb = A.T @ (A * w[:, None]), A.T @ (b * w[:, None]), np.einsum("nd,nd->d", b, b * w[:, None])
    direct = np.einsum("nd,nd->d", b - A @ c, (b - A @ c) * w[:, None])
    assert np.allclose(normal_rss(G, h, bb, c), direct, rtol=1e-10)
    P = np.diag(np.r_[0.0, 0.0, np.ones(4)])
    y, rss, _ = penalized_solve(G, h, bb, P, 0.1)
    assert np.allclose(y, sla.solve(G + 0.1 * P, h), rtol=1e-10)
    assert np.allclose(rss, np.einsum("nd,nd->d", b - A @ y, (b - A @ y) * w[:, None]), rtol=1e-10)
