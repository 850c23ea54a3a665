"""Engine defects of issue 24, each against an oracle: the true function, sympy, a brute-force fit.

Every network here is built as a user would, with the public API.

- bisymmetry with a < 0: the outputs fix (a, b) only up to a common sign; the
  original operator is offered as both representatives, never one in silence;
- a sum of products of unknown functions built directly (no equation, so no
  Step 4 of its own) and a time series' product f(x_t) g(x_{t-1}): fitted, the
  gauge p_k(s_l) = delta_kl fixed by the rank learner;
- Pexider with unknown weights, f(a x + b y) = g(x) + h(y): fitted with Step 4's
  c = 1, and a constraint may fix any constant the fit determines.
"""

import numpy as np
import pytest
import scipy.optimize
import sympy

import funcnets as fn
from funcnets.bases import Polynomial
from funcnets.learn import FittedNetwork


# ------------------------------------------------------------------ bisymmetry, a < 0

A, B, C = -0.4, 0.6, 0.5


def mean(a, b, c):
    """The true operator M(x, y) = f^-1(a f(x) + b f(y) + c) with f(t) = t^3."""
    return lambda x, y: np.cbrt(a * x**3 + b * y**3 + c)


def bisymmetric_network():
    net = fn.Network("bisymmetric")
    p, q, r, s = net.inputs("p", "q", "r", "s")
    M = net.function("M", arity=2)
    net.output("w", net.neuron(M, net.neuron(M, p, r), net.neuron(M, q, s)),
               net.neuron(M, net.neuron(M, p, q), net.neuron(M, r, s)))
    return net


def bisymmetric_data(n=300, seed=1):
    P, Q, R, S = np.random.default_rng(seed).uniform(0.2, 1.0, (4, n))
    M = mean(A, B, C)
    return {"p": P, "q": Q, "r": R, "s": S, "w": M(M(P, R), M(Q, S))}


@pytest.fixture(scope="module")
def bisymmetric():
    return fn.fit(bisymmetric_network(), bisymmetric_data(), bases=Polynomial(3))


def test_the_undetermined_operator_is_refused_with_both_choices(bisymmetric):
    with pytest.raises(fn.ParameterError) as err:
        bisymmetric.function("M")
    message = str(err.value)
    assert "not determined by the fit" in message
    assert "values={'a': 0.4}" in message and "values={'a': -0.4}" in message


def test_either_choice_is_an_operator_consistent_with_the_data(bisymmetric):
    """The oracle (sympy): (a, b, c) and (-a, -b, c (1 + a + b) / (1 - a - b)) compose alike."""
    a, b, c, X, Y, U, V = sympy.symbols("a b c X Y U V")
    composed = lambda a, b, c: a * (a * X + b * Y + c) + b * (a * U + b * V + c) + c  # noqa: E731
    assert sympy.simplify(composed(a, b, c) - composed(-a, -b, c * (1 + a + b) / (1 - a - b))) == 0
    x, y = np.random.default_rng(9).uniform(0.2, 1.0, (2, 60))
    true = bisymmetric.function("M", values={"a": A})
    np.testing.assert_allclose(true(x, y), mean(A, B, C)(x, y), rtol=1e-8, atol=1e-10)
    other = bisymmetric.function("M", values={"a": -A})
    np.testing.assert_allclose(other(x, y), mean(-A, -B, C * (1 + A + B) / (1 - A - B))(x, y),
                               rtol=1e-8, atol=1e-10)
    assert np.max(np.abs(other(x, y) - true(x, y))) > 0.1  # two different operators
    test = bisymmetric_data(n=50, seed=5)  # both compose to the true outputs
    for M in (true, other):
        np.testing.assert_allclose(M(M(test["p"], test["r"]), M(test["q"], test["s"])), test["w"],
                                   rtol=1e-8, atol=1e-10)


def test_a_saved_fit_keeps_the_choices():
    fitted = fn.fit(bisymmetric_network(), bisymmetric_data(n=200), bases=Polynomial(3))
    back = FittedNetwork.from_json(fitted.to_json())
    with pytest.raises(fn.ParameterError, match="not determined by the fit"):
        back.function("M")
    x, y = np.random.default_rng(4).uniform(0.2, 1.0, (2, 30))
    np.testing.assert_allclose(back.function("M", values={"a": A})(x, y), mean(A, B, C)(x, y),
                               rtol=1e-8, atol=1e-10)


def test_a_determined_sign_leaves_the_operator_as_it_was():
    """f(x) / a + f(y): no sign symmetry, no choices; the solution answers without values."""
    x, y = sympy.symbols("x y")
    f = sympy.Function("f")
    spec = fn.learn.ModelSpec.from_expressions({"z": f(x) / sympy.Symbol("a") + f(y)}, inputs=["x", "y"],
                                               constraints=(sympy.Eq(f(0), 1),))
    u, v = np.random.default_rng(1).uniform(-1, 1, (2, 100))
    fitted = fn.fit(spec, {"x": u, "y": v, "z": (1 + u) / 2 + (1 + v)}, bases=Polynomial(2))
    assert fitted.choices is None


# ------------------------------------------------------------------ sums of products built directly


def products_network(r):
    net = fn.Network(f"sum of {r} products")
    x, y = net.inputs("x", "y")
    terms = [net.neuron(fn.PRODUCT, net.neuron(net.function(f"u{k}"), x), net.neuron(net.function(f"v{k}"), y))
             for k in range(r)]
    net.output("z", terms[0] if r == 1 else net.neuron(fn.SUM, *terms))
    return net


def test_a_sum_of_two_products_is_fitted_up_to_its_gl2_gauge():
    rng = np.random.default_rng(2)
    X, Y = rng.uniform(0, 1, (2, 300))
    truth = lambda x, y: (1 + x) * y**2 + x**2 * (1 - y)  # noqa: E731
    fitted = fn.fit(products_network(2), {"x": X, "y": Y, "z": truth(X, Y)}, bases=Polynomial(2))
    Xt, Yt = rng.uniform(0, 1, (2, 50))
    np.testing.assert_allclose(fitted.predict(x=Xt, y=Yt), truth(Xt, Yt), atol=1e-10)
    points = np.array(fitted.diagnostics["rank_limited"]["gauge_points"])
    U = np.column_stack([fitted.function(f"u{k}")(points) for k in range(2)])
    np.testing.assert_allclose(U, np.eye(2), atol=1e-10)  # the gauge u_k(x_l) = delta_kl
    # the u_k span the true (1 + x, x^2): u = [1 + x, x^2] G with G invertible
    t = np.linspace(0, 1, 20)
    true_u = np.column_stack([1 + t, t**2])
    fit_u = np.column_stack([fitted.function(f"u{k}")(t) for k in range(2)])
    G = np.linalg.lstsq(true_u, fit_u, rcond=None)[0]
    np.testing.assert_allclose(true_u @ G, fit_u, atol=1e-10)
    assert abs(np.linalg.det(G)) > 1e-6


def test_a_time_series_product_is_fitted_up_to_its_scale():
    """x_t = f(x_{t-1}) g(x_{t-2}): f(s_0) = 1 fixes the scale; f, g are the truth rescaled."""
    f_true = lambda t: 1 + t + 0.5 * t**2  # noqa: E731
    g_true = lambda t: 0.9 - 0.3 * t  # noqa: E731
    s = [0.5, 0.6]
    for _ in range(300):
        s.append(f_true(s[-1]) * g_true(s[-2]) - 0.55)  # a bounded orbit; the offset makes it move
    s = np.array(s)
    net = fn.Network("product series")
    a, b = net.inputs("x1", "x2")
    f, g = net.function("f"), net.function("g")
    net.output("x0", net.neuron(fn.PRODUCT, net.neuron(f, a), net.neuron(g, b)))
    data = {"x1": s[1:-1], "x2": s[:-2], "x0": f_true(s[1:-1]) * g_true(s[:-2])}
    fitted = fn.fit(net, data, bases=Polynomial(2))
    (s0,) = fitted.diagnostics["rank_limited"]["gauge_points"]
    t = np.linspace(s.min(), s.max(), 20)
    np.testing.assert_allclose(fitted.function("f")(t), f_true(t) / f_true(s0), rtol=1e-9)
    np.testing.assert_allclose(fitted.function("g")(t), g_true(t) * f_true(s0), rtol=1e-9)


def test_a_noisy_product_fit_is_as_good_as_a_brute_force_fit():
    """scipy.optimize.least_squares on the product of two quadratics, from the truth: the
    learner's residual sum of squares is not larger."""
    rng = np.random.default_rng(7)
    X, Y = rng.uniform(-1, 1, (2, 400))
    z = (1 + 0.5 * X + X**2) * (2 - Y + 0.3 * Y**2) + 0.01 * rng.standard_normal(400)
    fitted = fn.fit(products_network(1), {"x": X, "y": Y, "z": z}, bases=Polynomial(2))
    V = lambda t: np.vander(t, 3, increasing=True)  # noqa: E731
    brute = scipy.optimize.least_squares(lambda c: (V(X) @ c[:3]) * (V(Y) @ c[3:]) - z,
                                         [1, 0.5, 1, 2, -1, 0.3], xtol=1e-15, ftol=1e-15, gtol=1e-15)
    rss = float(np.sum((fitted.predict(x=X, y=Y) - z) ** 2))
    assert rss <= 2 * brute.cost * (1 + 1e-8)


# ------------------------------------------------------------------ Pexider with unknown weights


def weighted_pexider(outer=fn.SUM):
    net = fn.Network("weighted pexider")
    x, y = net.inputs("x", "y")
    f, g, h = net.function("f"), net.function("g"), net.function("h")
    net.output("z", net.neuron(f, net.neuron(fn.SUM, x, y, weights=["a", "b"])),
               net.neuron(outer, net.neuron(g, x), net.neuron(h, y)))
    return net


# the truth: f(t) = C0 t + D0 on t = A0 x + B0 y; only C0 A0, C0 B0 and D0 are determined
A0, B0, C0, D0 = 0.7, -1.3, 2.0, 0.4
X, Y = np.random.default_rng(3).uniform(-1, 1, (2, 200))
PEXIDER = {"x": X, "y": Y, "z": C0 * (A0 * X + B0 * Y) + D0}


def test_step_4_fixes_the_scale_of_unknown_weights():
    assert fn.simplify(weighted_pexider()).constraints == [sympy.Eq(sympy.Symbol("c"), 1)]
    assert fn.simplify(fn.simplify.get("pexider_additive").examples()[0]).constraints == []  # weights 1


def test_weighted_pexider_recovers_the_weights_up_to_the_gauge():
    fitted = fn.fit(weighted_pexider(), PEXIDER, bases=Polynomial(2))
    got = {k: float(fitted.coefficients(k)) for k in "abcd"}
    np.testing.assert_allclose([got["c"], got["a"], got["b"], got["d"]], [1.0, C0 * A0, C0 * B0, D0], rtol=1e-9)
    test_x, test_y = np.random.default_rng(8).uniform(-1, 1, (2, 40))
    np.testing.assert_allclose(fitted.predict(x=test_x, y=test_y), C0 * (A0 * test_x + B0 * test_y) + D0,
                               rtol=1e-9, atol=1e-12)


def test_a_constraint_may_fix_any_constant_the_fit_determines():
    """c (projected: it multiplies the weights) as well as a or b; a list replaces Step 4's c = 1."""
    for constraint, name, value in (("c - 1", "c", 1.0), ("a - 1", "a", 1.0), ("2*b + 1", "b", -0.5)):
        fitted = fn.fit(weighted_pexider(), PEXIDER, bases=Polynomial(2), constraints=[constraint])
        got = {k: float(fitted.coefficients(k)) for k in "abcd"}
        assert got[name] == pytest.approx(value, rel=1e-9)
        # the gauge-invariant quantities are the truth's
        assert got["c"] * got["a"] == pytest.approx(C0 * A0, rel=1e-9)
        assert got["a"] / got["b"] == pytest.approx(A0 / B0, rel=1e-9)
        assert got["d"] == pytest.approx(D0, rel=1e-9)
        assert fitted.training_errors["z"]["max"] < 1e-10


def test_weighted_exponential_pexider_is_fitted():
    z = 1.5 * np.exp(0.8 * (0.7 * X - 1.3 * Y))
    fitted = fn.fit(weighted_pexider(fn.PRODUCT), {"x": X, "y": Y, "z": z}, bases=Polynomial(2))
    got = {k: float(fitted.coefficients(k)) for k in "abcd"}
    np.testing.assert_allclose([got["c"], got["a"], got["b"], got["d"]], [1.0, 0.56, -1.04, 1.5], rtol=1e-8)


def test_a_constraint_on_a_projected_constant_of_bisymmetry_fits_the_rest():
    """a fixed to its true value: only b is projected; the operator is then determined."""
    fitted = fn.fit(bisymmetric_network(), bisymmetric_data(), bases=Polynomial(3), constraints=[f"a - ({A})"])
    assert float(fitted.coefficients("b")) == pytest.approx(B, rel=1e-8)
    x, y = np.random.default_rng(9).uniform(0.2, 1.0, (2, 30))
    np.testing.assert_allclose(fitted.function("M")(x, y), mean(A, B, C)(x, y), rtol=1e-8, atol=1e-10)
