"""Bisymmetry learned by variable projection (issue 13): exact data recover a, b, c (up to the
stated gauge) and F at held-out points to 1e-8, on a network typed by hand with other names and
construction order than the theorem's examples; noisy data give a sensible fit; the sign gauge
(a, b) ~ (-a, -b) is fixed by a > 0; data that do not determine the constants are refused."""

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets.bases import Polynomial
from funcnets.learn.projection import ProjectedFittedNetwork, fit_projected, projected_constants
from funcnets.learn.spec import ModelSpec


def hand_typed():
    """o = M(M(a, c), M(b, d)) = M(M(a, b), M(c, d)); inputs declared d, c, b, a; the exchanged
    link built and given first."""
    net = fn.Network("my quasi-linear mean")
    d, c, b, a = net.inputs("d", "c", "b", "a")
    M = net.function("M", arity=2)
    exchanged = net.neuron(M, net.neuron(M, a, c), net.neuron(M, b, d))
    net.output("o", exchanged, net.neuron(M, net.neuron(M, a, b), net.neuron(M, c, d)))
    return net


def g(t):
    """The generating f: t^3 + t (strictly increasing, in a cubic basis)."""
    return t**3 + t


def g_inverse(s):
    """The real root of t^3 + t = s (Cardano)."""
    root = np.sqrt(s**2 / 4 + 1 / 27)
    return np.cbrt(s / 2 + root) + np.cbrt(s / 2 - root)


def mean(A, B, C):
    return lambda x, y: g_inverse(A * g(x) + B * g(y) + C)


def sample(A, B, C, n=300, seed=0, noise=0.0):
    rng = np.random.default_rng(seed)
    a, b, c, d = rng.uniform(-1, 1, (4, n))
    M = mean(A, B, C)
    o = M(M(a, b), M(c, d)) + noise * rng.standard_normal(n)
    return {"a": a, "b": b, "c": c, "d": d, "o": o}


def held_out(seed=9, n=40):
    return np.random.default_rng(seed).uniform(-0.9, 0.9, (2, n))


def test_the_simplified_output_projects_a_and_b():
    spec = ModelSpec.coerce(fn.simplify(hand_typed()))
    assert projected_constants(spec) == ("a_1", "b_1")  # renamed: a, b are inputs of this network


def test_exact_data_recover_the_constants_and_the_mean():
    A, B, C = 0.6, 0.3, 0.2
    fitted = fn.fit(hand_typed(), sample(A, B, C), bases=Polynomial(3))
    assert isinstance(fitted, ProjectedFittedNetwork)
    np.testing.assert_allclose([fitted.coefficients("a_1"), fitted.coefficients("b_1")], [A, B],
                               rtol=1e-9)
    x, y = held_out()
    np.testing.assert_allclose(fitted.function("M", values={"a_1": A})(x, y), mean(A, B, C)(x, y),
                               rtol=1e-8, atol=1e-10)
    # f and c are the generating ones up to the stated gauge f -> p f + q, c -> p c + q (1 - a - b)
    f = fitted.function("f")
    p = (f(0.7) - f(-0.4)) / (g(0.7) - g(-0.4))
    q = f(0.0) - p * g(0.0)
    t = np.linspace(-1, 1, 25)
    np.testing.assert_allclose(f(t), p * g(t) + q, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(fitted.coefficients("c_1"), p * C + q * (1 - A - B), rtol=1e-8)
    gauge = fitted.diagnostics["gauge"]
    np.testing.assert_allclose(f(np.array([gauge[k] for k in sorted(gauge)])), [0.0, 1.0], atol=1e-10)


def test_predictions_at_held_out_points():
    A, B, C = 0.6, 0.3, 0.2
    fitted = fn.fit(hand_typed(), sample(A, B, C), bases=Polynomial(3))
    test = sample(A, B, C, n=50, seed=5)
    prediction = fitted.predict(**{k: test[k] for k in "abcd"})
    np.testing.assert_allclose(prediction, test["o"], rtol=1e-8, atol=1e-10)
    assert fitted.training_errors["o"]["max"] < 1e-10


def test_the_common_sign_is_a_gauge_fixed_by_a_positive():
    """(a, b, c) and (-a, -b, c (1 + a + b) / (1 - a - b)) give the same output (sympy), and the
    fit returns the representative with a > 0 whichever sign generated the data."""
    a, b, c, X, Y, U, V = sympy.symbols("a b c X Y U V")
    composed = lambda a, b, c: a * (a * X + b * Y + c) + b * (a * U + b * V + c) + c  # noqa: E731
    assert sympy.simplify(composed(a, b, c) - composed(-a, -b, c * (1 + a + b) / (1 - a - b))) == 0
    A, B, C = -0.5, 0.4, 0.1  # F decreasing in its first argument
    fitted = fn.fit(hand_typed(), sample(A, B, C), bases=Polynomial(3))
    np.testing.assert_allclose([fitted.coefficients("a_1"), fitted.coefficients("b_1")], [-A, -B],
                               rtol=1e-9)
    assert "a_1 > 0 chosen" in fitted.diagnostics["projected"]["sign"]
    x, y = held_out()
    other = mean(-A, -B, C * (1 + A + B) / (1 - A - B))
    np.testing.assert_allclose(fitted.function("M", values={"a_1": -A})(x, y), other(x, y),
                               rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(fitted.function("M", values={"a_1": A})(x, y), mean(A, B, C)(x, y),
                               rtol=1e-8, atol=1e-10)


def test_starts_of_either_sign_end_at_the_same_representative():
    result = fn.simplify(hand_typed())
    data = sample(0.6, 0.3, 0.2)
    ends = [fit_projected(result, data, Polynomial(3), starts=[s]).projected for s in ((-1, -1), (2, 1))]
    np.testing.assert_allclose(list(ends[0].values()), list(ends[1].values()), rtol=1e-9)


def test_weights_keep_an_exact_fit_exact():
    data = sample(0.6, 0.3, 0.2)
    weights = np.random.default_rng(2).uniform(0.5, 2.0, len(data["o"]))
    fitted = fn.fit(hand_typed(), data, bases=Polynomial(3), weights=weights)
    np.testing.assert_allclose(fitted.coefficients("a_1"), 0.6, rtol=1e-9)


def test_noisy_data_give_a_sensible_fit():
    A, B, C, noise = 0.6, 0.3, 0.2, 0.01
    fitted = fn.fit(hand_typed(), sample(A, B, C, n=600, noise=noise), bases=Polynomial(3))
    assert abs(fitted.coefficients("a_1") - A) < 0.05 and abs(fitted.coefficients("b_1") - B) < 0.05
    assert fitted.training_errors["o"]["rmse"] < 1.5 * noise
    test = sample(A, B, C, n=200, seed=7)
    errors = fitted.errors(test)["o"]
    assert errors["rmse"] < 1.5 * noise  # close to the noiseless truth, not only to the noise


def test_a_scale_that_trades_off_against_a_function_is_refused():
    """z = a f(x) + g(y): any a fits with f rescaled, so variable projection must refuse."""
    x, y = sympy.symbols("x y")
    f, g_ = sympy.Function("f"), sympy.Function("g")
    a = sympy.Symbol("a")
    spec = ModelSpec.from_expressions({"z": a * f(x) + g_(y)}, inputs=["x", "y"],
                                      constraints=(sympy.Eq(f(0), 0), sympy.Eq(g_(0), 0)))
    assert projected_constants(spec) == ("a",)
    u, v = np.random.default_rng(1).uniform(-1, 1, (2, 100))
    with pytest.raises(fn.FitError, match="do not determine the constants a"):
        fn.fit(spec, {"x": u, "y": v, "z": 2 * u + v**2}, bases=Polynomial(2))


def test_select_chooses_a_basis_size_for_the_bisymmetric_model():
    data = sample(0.6, 0.3, 0.2, n=200)
    selection = fn.select(hand_typed(), data, {"m": [2, 3]}, bases=lambda m: Polynomial(m), cv=3,
                          progress=False)
    assert selection.best == {"m": 3}
    assert isinstance(selection.best_fitted, ProjectedFittedNetwork)


def test_a_saved_fit_reloads_with_the_constants_as_numbers(tmp_path):
    from funcnets.learn.fitted import FittedNetwork

    data = sample(0.6, 0.3, 0.2)
    fitted = fn.fit(hand_typed(), data, bases=Polynomial(3))
    back = FittedNetwork.from_json(fitted.to_json())
    test = sample(0.6, 0.3, 0.2, n=30, seed=11)
    inputs = {k: test[k] for k in "abcd"}
    np.testing.assert_allclose(back.predict(**inputs), fitted.predict(**inputs), rtol=1e-12)
    x, y = held_out()
    np.testing.assert_allclose(back.function("M", values={"a_1": 0.6})(x, y), mean(0.6, 0.3, 0.2)(x, y),
                               rtol=1e-8)
    assert fitted.diagnostics["rank"] == fitted.diagnostics["n_free"]  # the summary's "rank r of n"


def test_a_constant_in_a_denominator_is_projected_without_the_interpolation_table():
    """z = f(x) / a + f(y): the system is not a polynomial in a (the table would need a = 0), so
    it is assembled per evaluation; the optimizer steps around a = 0 where it is undefined."""
    x, y = sympy.symbols("x y")
    f = sympy.Function("f")
    spec = ModelSpec.from_expressions({"z": f(x) / sympy.Symbol("a") + f(y)}, inputs=["x", "y"],
                                      constraints=(sympy.Eq(f(0), 1),))
    u, v = np.random.default_rng(1).uniform(-1, 1, (2, 100))
    fitted = fn.fit(spec, {"x": u, "y": v, "z": (1 + u) / 2 + (1 + v)}, bases=Polynomial(2))
    np.testing.assert_allclose(fitted.coefficients("a"), 2.0, rtol=1e-10)
    t = np.linspace(-1, 1, 9)
    np.testing.assert_allclose(fitted.function("f")(t), 1 + t, atol=1e-10)


def test_a_constant_fixed_through_the_right_hand_side_is_identifiable():
    """f(h(x) + y) = f(h(x)) + f(y) leaves z = c y + c h(x): c moves the residual through the
    c y term even though it trades off against h's scale in c h(x) (it was refused)."""
    net = fn.Network("Cauchy after an unknown h")
    x, y = net.inputs("x", "y")
    f, h = net.function("f"), net.function("h")
    hx = net.neuron(h, x)
    net.output("z", net.neuron(f, net.neuron(fn.SUM, hx, y)),
               net.neuron(fn.SUM, net.neuron(f, hx), net.neuron(f, y)))
    rng = np.random.default_rng(0)
    X, Y = rng.uniform(-1, 1, (2, 300))
    fitted = fn.fit(net, {"x": X, "y": Y, "z": 3 * (X**2 + Y)}, bases=Polynomial(2))
    assert abs(fitted.diagnostics["projected"]["constants"]["c"] - 3) < 1e-9
    xi, yi = rng.uniform(-0.8, 0.8, (2, 50))
    assert np.max(np.abs(fitted.predict(x=xi, y=yi) - 3 * (xi**2 + yi))) < 1e-8


def test_an_unknown_weight_of_pexider_is_learned_by_projection():
    """f(a + w b) = g(a) + h(b) leaves z = c (a + w b) + d, bilinear in c and w; it was refused."""
    net = fn.Network("Pexider with an unknown weight")
    a, b = net.inputs("a", "b")
    f, g, h = (net.function(k) for k in "fgh")
    net.output("z", net.neuron(f, net.neuron(fn.SUM, a, b, weights=[1, "w"])),
               net.neuron(fn.SUM, net.neuron(g, a), net.neuron(h, b)))
    rng = np.random.default_rng(0)
    A, B = rng.uniform(-1, 1, (2, 100))
    fitted = fn.fit(net, {"a": A, "b": B, "z": 0.7 * (A + 2.5 * B) - 2}, bases=Polynomial(1))
    assert np.isclose(float(fitted.coefficients("w")), 2.5, rtol=0, atol=1e-9)
    assert np.isclose(fitted.diagnostics["projected"]["constants"]["c"], 0.7, rtol=0, atol=1e-9)
    ai, bi = rng.uniform(-1, 1, (2, 20))
    assert np.max(np.abs(fitted.predict(a=ai, b=bi) - (0.7 * (ai + 2.5 * bi) - 2))) < 1e-9
