"""The Levi-Civita equation f(s + t) = sum_k a_k(s) b_k(t) (issue 26, part 3).

Its solutions are exponential polynomials; the network states the branch of n
distinct real exponents (the others are branches of the step, fitted in
tests/test_branches.py).  Checked by sympy substitution, by the exponential
polynomials of the other branches, and by the lookalikes it must decline.
"""

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets.bases import Polynomial


@pytest.mark.parametrize("text, n", [
    ("f(x + y) = a(x)*b(y) + c(x)*d(y)", 2),
    ("h(2*p - q) = u(q)*v(p) + w(p)*k(q) + m(p)*n(q)", 3),
    ("q(y)*p(x) + s(x)*r(y) + e(x)*g(y) + m(x)*n(y) = F(y + x)", 4),
    ("f(x - y) = a(x)*b(y) + c(x)*d(y)", 2),
])
def test_typed_variants_are_solved_with_n_exponents_and_verify(text, n):
    result = fn.simplify(text)
    assert [s.theorem for s in result.steps] == ["levi_civita_equation"]
    assert result.verify(n_points=30).ok
    (expr,) = result.expressions.values()
    assert len(expr.atoms(sympy.exp)) == n
    exponents = {s.name for s in expr.free_symbols if s.name.startswith("lambda")}
    assert len(exponents) == n


def test_the_solution_satisfies_the_equation_by_substitution():
    result = fn.simplify("f(x + y) = a(x)*b(y) + c(x)*d(y) + g(x)*h(y)")
    sol = result.solutions
    x, y = sympy.symbols("x y")
    right = sum(sol[p](x) * sol[q](y) for p, q in (("a", "b"), ("c", "d"), ("g", "h")))
    assert sympy.simplify(sympy.powsimp(sympy.expand(sol["f"](x + y) - right))) == 0


def test_the_general_solution_includes_branches_the_network_does_not_state():
    """Order-2 exponential polynomials the docstring lists: they satisfy the two-term equation."""
    s, t = sympy.symbols("s t")
    for f, a, b in (
        (lambda u: u * sympy.exp(u), [s * sympy.exp(s), sympy.exp(s)], [sympy.exp(t), t * sympy.exp(t)]),
        (sympy.cos, [sympy.cos(s), -sympy.sin(s)], [sympy.cos(t), sympy.sin(t)]),
    ):
        residual = f(s + t) - sum(ak * bk for ak, bk in zip(a, b))
        assert sympy.simplify(sympy.expand_trig(sympy.expand(residual))) == 0


@pytest.mark.parametrize("text", [
    "f(x + y) = a(x)*b(y)",                          # n = 1: Pexider's exponential equation
    "f(x*y) = a(x)*b(y) + c(x)*d(y)",                # a product of the arguments
    "f(x + y) = a(x)*b(y) + c(x)*d(x)",              # a product on one variable
    "f(x + y) = a(x)*b(y) + a(x)*d(y)",              # one function twice
    "f(x + y) = f(x)*b(y) + c(x)*d(y)",              # f on both sides
    "f(x + y) = a(x)*b(y) + c(x)*d(y) + 1",          # a constant term
    "f(x + y) = 2*a(x)*b(y) + c(x)*d(y)",            # a coefficient
    "f(x + y**2) = a(x)*b(y) + c(x)*d(y)",           # not a weighted sum
    "f(x + y) = a(x)*b(y) + c(x)*d(w)",              # three variables
])
def test_lookalikes_are_not_solved_by_levi_civita(text):
    result = fn.simplify(text)
    assert "levi_civita_equation" not in [s.theorem for s in result.steps]
    if result.simplified:
        assert result.verify(n_points=20).ok  # another theorem, soundly (Pexider for n = 1)


def _pairs(seed, truth, noise=0.0, n=400):
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(-1, 1, (2, n))
    return {"x": x, "y": y, "z": truth(x + y) + noise * rng.standard_normal(n)}


def _two_exponentials(u):
    return 2 * np.exp(0.5 * u) - np.exp(-u)


@pytest.mark.parametrize("noise", [0.0, 0.02])
def test_two_exponentials_are_fitted_exact_and_noisy_the_exponents_ascending(noise):
    result = fn.simplify("f(x + y) = a(x)*b(y) + c(x)*d(y)")
    fitted = fn.fit(result, _pairs(0, _two_exponentials, noise), bases=Polynomial(1))
    lam = [float(fitted.coefficients(k)) for k in ("lambda_1", "lambda_2")]
    c = [float(fitted.coefficients(k)) for k in ("c_1", "c_2")]
    held = _pairs(1, _two_exponentials, n=300)
    error = np.max(np.abs(fitted.predict(x=held["x"], y=held["y"]) - held["z"]))
    u = np.linspace(-2, 2, 41)
    f_error = np.max(np.abs(fitted.function("f")(u) - _two_exponentials(u)))
    if noise == 0:  # the pairs (c_k, lambda_k) are unique up to their order: ascending
        assert np.allclose(lam, [-1.0, 0.5], atol=1e-8) and np.allclose(c, [-1.0, 2.0], atol=1e-8)
        assert error < 1e-8 and f_error < 1e-8
    else:
        assert np.allclose(lam, [-1.0, 0.5], atol=0.02) and np.allclose(c, [-1.0, 2.0], atol=0.02)
        assert error < 0.02 and f_error < 0.05


def test_a_zero_exponent_is_a_constant_term_not_a_degenerate_fit():
    result = fn.simplify("f(x + y) = a(x)*b(y) + c(x)*d(y)")
    fitted = fn.fit(result, _pairs(2, lambda u: 2 + np.exp(-u)), bases=Polynomial(1))
    assert np.allclose([float(fitted.coefficients(k)) for k in ("lambda_1", "lambda_2")], [-1, 0], atol=1e-8)
    assert np.allclose([float(fitted.coefficients(k)) for k in ("c_1", "c_2")], [1, 2], atol=1e-8)


# The branches the network does not state (one exponential, polynomial factors, cosines) are
# fitted and chosen by the data: tests/test_branches.py.
