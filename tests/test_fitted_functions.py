"""The functions a fit gives (funcnets.learn.fitted.FittedNetwork.function, .functions, .coefficients).

A rank-limited fit (funcnets.learn.rank.RankFittedNetwork) gives its p_k, q_k the way every fit
gives its learned functions (FittedNetwork's one mechanism): by name, as expressions, inverted; an
original function's callable keeps the free parts it was given.  Oracles: sympy's own lambdify of
the expressions, the truth of exact data, the composition of the learned callables."""

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets.learn.fitted import NEGLIGIBLE_COEFFICIENT
from funcnets.learn.rank import fit_rank
from funcnets.simplify.aczel import AczelBilinear


@pytest.fixture(scope="module")
def fitted():
    s, t = np.random.default_rng(0).uniform(0, 1, (2, 200))
    data = {"s": s, "t": t, "P": (1 + s) * t**2 + s**2 * (1 - t)}  # p_1 = s^2, q_0 = t^2 in this gauge
    return fit_rank(AczelBilinear.examples()[0], data, bases=fn.bases.Polynomial(2),
                    constraints={"s_0": 0.0, "s_1": 1.0})


def test_the_expressions_match_the_callables_and_leave_out_rounding_noise(fitted):
    x = sympy.Symbol("x")
    grid = np.linspace(0.05, 0.95, 7)
    for name in ("p_0", "p_1", "q_0", "q_1"):
        expr, coef = fitted.functions[name], fitted.coefficients(name)
        values = sympy.lambdify(x, expr)(grid) + 0 * grid
        np.testing.assert_allclose(values, fitted.function(name)(grid), rtol=1e-10, atol=1e-12)
        smallest = min((abs(float(c)) for c, _ in (t.as_coeff_Mul() for t in sympy.Add.make_args(expr))),
                       default=np.inf)
        assert smallest > NEGLIGIBLE_COEFFICIENT * np.max(np.abs(coef))  # as FittedNetwork.functions does
    for name in ("p_1", "q_0"):  # s^2 and t^2 alone: no rounding noise beside them
        assert len(sympy.Add.make_args(fitted.functions[name])) == 1


def test_a_learned_side_function_is_inverted_as_any_learned_function(fitted):
    x = np.linspace(0.1, 0.9, 9)
    q0 = fitted.function("q_0")
    np.testing.assert_allclose(q0(x), x**2, atol=1e-10)  # the truth in this gauge
    np.testing.assert_allclose(fitted.function("q_0^-1")(q0(x)), x, atol=1e-8)


def test_an_original_function_checks_its_arguments_as_every_fit_does(fitted):
    s = np.linspace(0.1, 0.9, 5)
    np.testing.assert_allclose(fitted.function("alpha_0")(s), fitted.function("p_0")(s), rtol=1e-12)
    with pytest.raises(fn.ParameterError, match="takes 1 argument. Got 2 instead"):
        fitted.function("alpha_0")(s, s)
    assert "learned p_0, p_1, q_0, q_1" in repr(fitted)


def test_a_callable_keeps_the_free_functions_it_was_given():
    """Two callables of one original function with different free parts: each keeps its own
    (the second used to overwrite the first's, which then answered with the second's)."""
    from funcnets.simplify import simplify

    x, y, z = np.random.default_rng(18).uniform(0.5, 1.5, (3, 300))
    fitted = fn.fit(simplify(fn.models.generalized_associative()), {"x": x, "y": y, "z": z, "u": x + y + z},
                    bases=fn.bases.Polynomial(2))
    k_inv, r = fitted.function("k^-1"), fitted.function("r")  # F = k^-1(f(x) + r(y))
    plain = fitted.function("F", values={"f": lambda v: v, "f^-1": lambda v: v})
    exp = fitted.function("F", values={"f": np.exp, "f^-1": np.log})
    a, b = np.array([0.7, 0.9]), np.array([0.8, 1.1])
    np.testing.assert_allclose(plain(a, b), k_inv(a + r(b)), rtol=1e-10)
    np.testing.assert_allclose(exp(a, b), k_inv(np.exp(a) + r(b)), rtol=1e-10)
