"""Max- and min-stability with unknown constants a(n), b(n) (issue 26, part 3).

F(x)^n = F(a(n) x + b(n)) for every n: the generalized extreme value family
(max_stability); with a shift only, F(x)^n = F(x + b(n)): the Gumbel
distribution (gumbel_stability), learned from samples of maxima.  Checked by
substitution, against the distribution of the maximum of n draws, and on the
forms that must be declined (one fixed n, constant stability equations).
"""

import numpy as np
import pytest
import scipy.optimize
import sympy

import funcnets as fn
from funcnets.bases import Polynomial


@pytest.mark.parametrize("text, theorem", [
    ("F(x)**n = F(a(n)*x + b(n))", "max_stability"),
    ("G(p(m)*y + q(m)) = G(y)**m", "max_stability"),
    ("(1 - F(x))**n = 1 - F(a(n)*x + b(n))", "max_stability"),
    ("F(x)**n = F(x + b(n))", "gumbel_stability"),
    ("H(v + s(k)) = H(v)**k", "gumbel_stability"),
    ("(1 - F(x))**n = 1 - F(b(n) + x)", "gumbel_stability"),
])
def test_typed_stability_equations_are_solved_and_verify(text, theorem):
    result = fn.simplify(text)
    assert [s.theorem for s in result.steps] == [theorem]
    assert result.verify(n_points=30).ok


def test_the_gev_solution_satisfies_the_equation_at_random_points():
    """Independent of verify(): the solution evaluated by sympy.lambdify at random points."""
    result = fn.simplify("F(x)**n = F(a(n)*x + b(n))")
    F, a, b = (result.solutions[k] for k in "Fab")
    x, n = sympy.symbols("x n")
    residual = sympy.lambdify((x, n, *sympy.symbols("c d r")), F(x) ** n - F(a(n) * x + b(n)))
    rng = np.random.default_rng(2)
    for r in (-2.0, -0.5, 0.7):  # Frechet-type (r < 0) and Weibull-type shapes
        xs, ns = rng.uniform(0.5, 3, 50), rng.uniform(0.2, 20, 50)
        d = -np.sign(r) * 0.8  # F increasing
        c = 3.0 if d < 0 else 0.5  # c + d u > 0 on the points
        assert np.max(np.abs(residual(xs, ns, c, d, r))) < 1e-12


def test_the_gumbel_solution_is_the_law_of_the_maximum_of_n_draws():
    result = fn.simplify("F(x)**n = F(x + b(n))")
    F, b = result.solutions["F"], result.solutions["b"]
    u, n = sympy.symbols("u n")
    c, d = sympy.symbols("c d")
    mu, sigma = 0.5, 0.8  # Gumbel(mu, sigma): F(u) = exp(-exp(-(u - mu)/sigma))
    values = {c: -1 / sigma, d: mu / sigma}
    gumbel = sympy.exp(-sympy.exp(-(u - mu) / sigma))
    assert sympy.simplify(F(u).subs(values) - gumbel) == 0
    assert sympy.simplify(b(n).subs(values) + sigma * sympy.log(n)) == 0  # the max shifts by sigma log n


@pytest.mark.parametrize("text", [
    "F(x)**2 = F(a*x + b)",                      # one fixed n: Schroeder's equation, other solutions
    "F(a*x + b) = F(c*x + d)*F(e*x + f)",        # stability with constants only
    "F(x)**n = F(a(x)*x + b(n))",                # a scale that depends on x
    "F(x)**n = F(a(n)*x + a(n))",                # one function for scale and shift
    "F(x)**n = G(a(n)*x + b(n))",                # two distributions
    "F(x)**n = F(x + b(x))",                     # a shift that depends on x
    "F(x)**n = 1 - F(a(n)*x + b(n))",            # max on one side, min on the other
])
def test_forms_without_a_characterization_are_declined(text):
    result = fn.simplify(text)
    assert not {"max_stability", "gumbel_stability"} & {s.theorem for s in result.steps}
    if result.simplified:
        assert result.verify(n_points=20).ok


def _maxima_cdf(rng, mu, sigma, ns, size):
    """Empirical CDF of samples of the maximum of n Gumbel(mu, sigma) draws, for each n."""
    x, n, z = [], [], []
    for k in ns:
        draws = rng.gumbel(mu, sigma, (size, k)).max(axis=1)
        draws.sort()
        x.append(draws)
        n.append(np.full(size, float(k)))
        z.append((np.arange(1, size + 1) - 0.5) / size)
    return np.concatenate(x), np.concatenate(n), np.concatenate(z)


def test_gumbel_fit_from_exact_values_and_from_samples_of_maxima():
    result = fn.simplify("F(x)**n = F(x + b(n))")
    mu, sigma = 0.5, 0.8

    def cdf(x, n):
        return np.exp(-n * np.exp(-(x - mu) / sigma))

    rng = np.random.default_rng(4)
    x, n = rng.uniform(-1, 4, 300), rng.integers(1, 20, 300).astype(float)
    exact = fn.fit(result, {"x": x, "n": n, "z": cdf(x, n)}, bases=Polynomial(1))
    xt, nt = rng.uniform(-0.5, 3.5, 200), rng.integers(1, 20, 200).astype(float)
    assert np.max(np.abs(exact.predict(x=xt, n=nt) - cdf(xt, nt))) < 1e-8
    assert abs(float(exact.coefficients("c")) + 1 / sigma) < 1e-8
    x, n, z = _maxima_cdf(rng, mu, sigma, (1, 2, 5, 10), 2000)
    sampled = fn.fit(result, {"x": x, "n": n, "z": z}, bases=Polynomial(1))
    c, d = (float(sampled.coefficients(k)) for k in "cd")
    assert abs(-1 / c - sigma) < 0.05 and abs(-d / c - mu) < 0.05  # scale and location
    grid = np.linspace(-1, 4, 101)
    assert np.max(np.abs(sampled.predict(x=grid, n=np.ones(101)) - cdf(grid, 1))) < 0.03


def test_min_stable_gumbel_fit_from_samples_of_minima():
    """(1 - F(x))^n = 1 - F(x + b(n)): minima of n draws of the Gumbel law for minima."""
    result = fn.simplify("(1 - F(x))**n = 1 - F(x + b(n))")
    rng = np.random.default_rng(6)
    mu, sigma = 1.0, 0.5
    xs, ns, zs = [], [], []
    for k in (1, 3, 8):
        minima = np.sort(-rng.gumbel(-mu, sigma, (2000, k)).max(axis=1))
        xs.append(minima)
        ns.append(np.full(2000, float(k)))
        zs.append(1 - (np.arange(1, 2001) - 0.5) / 2000)  # the survival function of the minimum
    fitted = fn.fit(result, {"x": np.concatenate(xs), "n": np.concatenate(ns), "z": np.concatenate(zs)},
                    bases=Polynomial(1))
    c, d = (float(fitted.coefficients(k)) for k in "cd")
    assert abs(1 / c - sigma) < 0.05 and abs(-d / c - mu) < 0.05
    F = fitted.function("F")  # the distribution of one draw, 1 - exp(-exp((x - mu) / sigma))
    grid = np.linspace(0, 2, 41)
    assert np.max(np.abs(F(grid) - (1 - np.exp(-np.exp((grid - mu) / sigma))))) < 0.03


def _frechet(x, n):
    """The Frechet-type law F(x) = exp(-(0.5 + 0.8 x)^-2) of one draw, to the power n."""
    return np.exp(-n * (0.5 + 0.8 * x) ** -2.0)


def test_gev_fit_from_exact_values():
    result = fn.simplify("F(x)**n = F(a(n)*x + b(n))")
    rng = np.random.default_rng(8)
    x, n = rng.uniform(0.2, 4, 400), rng.integers(1, 10, 400).astype(float)
    fitted = fn.fit(result, {"x": x, "n": n, "z": _frechet(x, n)}, bases=Polynomial(1))
    assert np.allclose([float(fitted.coefficients(k)) for k in "cdr"], [0.5, 0.8, -2.0], atol=1e-8)
    xt, nt = rng.uniform(0.3, 3.5, 200), rng.integers(1, 10, 200).astype(float)
    assert np.max(np.abs(fitted.predict(x=xt, n=nt) - _frechet(xt, nt))) < 1e-8


def test_gev_fit_from_samples_of_maxima_is_the_least_squares_fit_in_z():
    """The empirical CDF of maxima of 1, 3 and 9 draws: the fit is the one that minimizes the errors
    in z itself (scipy's least_squares on the three constants, the oracle), not in the linearised
    ((-log z) / n)^(1/r), where r -> -inf fits every row (the projection's old end, r ~ -3e6)."""
    result = fn.simplify("F(x)**n = F(a(n)*x + b(n))")
    rng = np.random.default_rng(0)
    xs, ns, zs = [], [], []
    for k in (1, 3, 9):
        draws = ((-np.log(rng.uniform(size=(3000, k)))) ** -0.5 - 0.5) / 0.8  # F^-1(u) of one draw
        xs.append(np.sort(draws.max(axis=1)))
        ns.append(np.full(3000, float(k)))
        zs.append((np.arange(3000) + 0.5) / 3000)
    x, n, z = map(np.concatenate, (xs, ns, zs))
    fitted = fn.fit(result, {"x": x, "n": n, "z": z}, bases=Polynomial(1))
    oracle = scipy.optimize.least_squares(lambda p: np.exp(-n * (p[0] + p[1] * x) ** p[2]) - z,
                                          (0.5, 0.8, -2.0), xtol=1e-14, ftol=1e-14, gtol=1e-14)
    got = np.array([float(fitted.coefficients(k)) for k in "cdr"])
    assert np.allclose(got, oracle.x, rtol=1e-5, atol=1e-6)
    assert np.allclose(got, [0.5, 0.8, -2.0], atol=0.05)
    xt, nt = rng.uniform(0.3, 3.5, 200), rng.integers(1, 10, 200).astype(float)
    assert np.max(np.abs(fitted.predict(x=xt, n=nt) - _frechet(xt, nt))) < 0.02  # the CDF's noise
