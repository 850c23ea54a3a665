"""The one nonlinear least-squares core (``funcnets.learn.solvers.nonlinear``) and what runs on it.

Oracles: scipy's ``least_squares`` over every unknown at once (no elimination), and finite
differences of the projected residual for Kaufman's Jacobian.  Also the capabilities of the
rank-limited learner that coverage found untested: a basis per side (its refusals are rows of
tests/test_bad_inputs.py), its gauge points given by name, the functions as sympy expressions.
"""

import numpy as np
import pytest
import scipy.optimize
import sympy

import funcnets as fn
from funcnets.bases import Polynomial
from funcnets.learn.form.spec import ModelSpec
from funcnets.learn.rank import fit_rank
from funcnets.learn.solvers.nonlinear import (UNDEFINED, eliminate, minimize, projected_jacobian,
                                              walled)
from funcnets.simplify.aczel import AczelBilinear

T = np.linspace(0.0, 3.0, 60)


def _system(p):
    """Two decaying exponentials: the classic separable problem (amplitudes linear)."""
    return np.column_stack([np.exp(-p[0] * T), np.exp(-p[1] * T)])


def _moved(p, y):
    """d(M(p) y)/dp with y held."""
    return np.column_stack([-T * y[0] * np.exp(-p[0] * T), -T * y[1] * np.exp(-p[1] * T)])


def _projected(rhs):
    def residual(p):
        M = _system(p)
        return M @ eliminate(M, rhs)[0] - rhs

    def jacobian(p):
        M = _system(p)
        return projected_jacobian(M, _moved(p, eliminate(M, rhs)[0]))

    return residual, jacobian


def test_kaufman_jacobian_is_the_projected_residuals_at_an_exact_fit():
    truth = np.array([0.7, 2.1])
    rhs = _system(truth) @ np.array([1.5, -0.4])
    residual, jacobian = _projected(rhs)
    differences = scipy.optimize.approx_fprime(truth, residual, 1e-7)
    np.testing.assert_allclose(jacobian(truth), differences, atol=1e-6 * np.abs(differences).max())


def test_the_variable_projection_finds_the_full_problems_minimum():
    rng = np.random.default_rng(3)
    rhs = _system([0.7, 2.1]) @ np.array([1.5, -0.4]) + 0.01 * rng.standard_normal(len(T))
    residual, jacobian = _projected(rhs)
    report = minimize(residual, [0.5, 3.0], jacobian, tolerance=1e-14)
    assert report.converged and report.nfev >= 2
    y = eliminate(_system(report.x), rhs)[0]

    def full(x):  # the oracle: every unknown at once
        return _system(x[:2]) @ x[2:] - rhs

    oracle = scipy.optimize.least_squares(full, np.r_[report.x, y] + 0.05, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    assert report.cost == pytest.approx(oracle.cost, rel=1e-9)
    np.testing.assert_allclose(np.r_[report.x, y], oracle.x, rtol=1e-6)


def test_a_residual_that_fails_or_is_not_finite_is_a_wall():
    def residual(p):
        if p[0] < 0:
            raise np.linalg.LinAlgError("not here")
        return np.array([np.log(p[0]), 1.0])

    guarded = walled(residual, 2)
    np.testing.assert_array_equal(guarded([-1.0]), [UNDEFINED, UNDEFINED])
    np.testing.assert_array_equal(guarded([0.0]), [UNDEFINED, UNDEFINED])  # log(0) = -inf
    np.testing.assert_allclose(guarded([np.e]), [1.0, 1.0])


def test_refine_with_an_output_without_outer_function_minimizes_both_in_their_units():
    """z = exp(f(x) + g(y)) beside w = f(x) - g(y): refine keeps w's linear rows as they are."""
    x, y = sympy.symbols("x y")
    f, g = sympy.Function("f"), sympy.Function("g")
    spec = ModelSpec.from_expressions({"z": sympy.exp(f(x) + g(y)), "w": f(x) - g(y)}, inputs=["x", "y"])
    rng = np.random.default_rng(0)
    X, Y = rng.uniform(0, 1, (2, 200))
    F, G = 0.5 * X + 0.2 * X**2, 0.3 * Y
    data = {"x": X, "y": Y, "z": np.exp(F + G) + 0.01 * rng.standard_normal(200),
            "w": F - G + 0.01 * rng.standard_normal(200)}
    fitted = fn.fit(spec, data, bases=Polynomial(2))
    assert fitted.diagnostics["refined"]["status"] > 0
    Vx, Vy = np.vander(X, 3, increasing=True), np.vander(Y, 3, increasing=True)

    def residual(c):  # the oracle: both outputs in their own units, every coefficient free
        fx, gy = Vx @ c[:3], Vy @ c[3:]
        return np.r_[np.exp(fx + gy) - data["z"], fx - gy - data["w"]]

    oracle = scipy.optimize.least_squares(residual, np.zeros(6), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    predicted = fitted.predict(x=X, y=Y)
    mine = np.r_[predicted["z"] - data["z"], predicted["w"] - data["w"]]
    assert 0.5 * np.sum(mine**2) == pytest.approx(oracle.cost, rel=1e-6)


def _rank_data(seed=4, n=300):
    s, t = np.random.default_rng(seed).uniform(0, 1, (2, n))
    return {"s": s, "t": t, "P": (1 + s) * t**3 + s**2 * (1 - t)}  # p of degree 2, q of degree 3


def test_a_rank_limited_fit_takes_a_basis_per_side():
    data = _rank_data()
    bases = {"p_0": Polynomial(2), "p_1": Polynomial(2), "q_0": Polynomial(3), "q_1": Polynomial(3)}
    fitted = fit_rank(AczelBilinear.examples()[0], data, bases=bases, constraints={"s_0": 0.0, "s_1": 1.0})
    assert fitted.coefficients("p_0").shape == (3,) and fitted.coefficients("q_0").shape == (4,)
    s, t = np.random.default_rng(5).uniform(0, 1, (2, 50))
    np.testing.assert_allclose(fitted.predict(s=s, t=t), (1 + s) * t**3 + s**2 * (1 - t), atol=1e-9)
    # the gauge points by name: p_k(s_l) = delta_kl
    np.testing.assert_allclose(fitted.function("p_0")(np.array([0.0, 1.0])), [1.0, 0.0], atol=1e-10)
    # the functions as expressions agree with the functions as numbers
    x = sympy.Symbol("x")
    for name in ("p_1", "q_0"):
        expr = sympy.lambdify(x, fitted.functions[name])
        np.testing.assert_allclose(expr(s), fitted.function(name)(s), atol=1e-10)
