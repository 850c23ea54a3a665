"""An unknown inverse under a known invertible function, o = g(k^-1(S)), is learned from
k(g^-1(o)) = S (funcnets.learn.form.linearize). Oracles: the true operator on held-out points,
and the fitted network's own functions and inverses."""

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets import bases

T = sympy.Symbol("t")


def _associative_under(outer, name="assoc under g"):
    """o = g(m), m = F(F(a, b), c) = F(a, F(b, c)): the operator stored in a unit."""
    net = fn.Network(name)
    a, b, c = net.inputs("a", "b", "c")
    F = net.function("F", arity=2)
    m = net.unit("m", net.neuron(F, net.neuron(F, a, b), c), net.neuron(F, a, net.neuron(F, b, c)))
    g = net.function("g", known=sympy.Lambda(T, outer))
    net.output("o", net.neuron(g, m))
    return net


def _data(n, seed, outer, noise=0.0, low=0.2, high=1.0):
    rng = np.random.default_rng(seed)
    a, b, c = rng.uniform(low, high, (3, n))
    m = np.sqrt(a**2 + b**2 + c**2)  # f(t) = t^2
    return {"a": a, "b": b, "c": c}, outer(m) + noise * rng.standard_normal(n)


OUTERS = {"2 m": (2 * T, lambda m: 2 * m), "exp(m) + 1": (sympy.exp(T) + 1, lambda m: np.exp(m) + 1),
          "m^3": (T**3, lambda m: m**3)}


@pytest.mark.parametrize("key", list(OUTERS))
def test_an_associative_operator_under_a_known_function_fits_exact_data(key):
    symbolic, numeric = OUTERS[key]
    net = _associative_under(symbolic)
    inputs, o = _data(300, 0, numeric)
    fitted = fn.fit(net, {**inputs, "o": o}, bases=bases.Polynomial(2))
    held, truth = _data(200, 1, numeric, low=0.3, high=0.9)
    assert np.max(np.abs(fitted.predict(**held) - truth)) < 1e-8
    # what it hands out agrees with its predictions: o = g(f^-1(f(a) + f(b) + f(c)))
    f, finv = fitted.function("f"), fitted.function("f^-1")
    m = finv(f(held["a"]) + f(held["b"]) + f(held["c"]))
    assert np.allclose(sympy.lambdify(T, symbolic)(m), fitted.predict(**held), atol=1e-9)
    assert np.allclose(fitted.function("F")(fitted.function("F")(held["a"], held["b"]), held["c"]), m, atol=1e-9)


def test_noisy_data_fit_within_the_noise():
    symbolic, numeric = OUTERS["2 m"]
    inputs, o = _data(400, 2, numeric, noise=1e-3)
    fitted = fn.fit(_associative_under(symbolic), {**inputs, "o": o}, bases=bases.Polynomial(2))
    held, truth = _data(200, 3, numeric, low=0.3, high=0.9)
    assert np.sqrt(np.mean((fitted.predict(**held) - truth) ** 2)) < 2e-3


def test_outputs_outside_the_range_of_the_outer_function_are_refused():
    symbolic, numeric = OUTERS["exp(m) + 1"]
    inputs, o = _data(50, 0, numeric)
    o[:3] = 0.5  # exp(m) + 1 > 1
    with pytest.raises(fn.FitError, match="undefined at 3 sample"):
        fn.fit(_associative_under(symbolic), {**inputs, "o": o}, bases=bases.Polynomial(2))


def test_an_inverse_beside_an_unknown_is_still_refused():
    net = fn.Network("inverse beside an unknown")
    x, y = net.inputs("x", "y")
    f, g, h = net.function("f"), net.function("g"), net.function("h")
    net.output("u", net.neuron(fn.SUM, net.neuron(f.inverse, net.neuron(g, x)), net.neuron(h, y)))
    rng = np.random.default_rng(0)
    xv, yv = rng.random((2, 40))
    with pytest.raises(fn.FitError, match="the rest of the output is known and invertible"):
        fn.fit(net, {"x": xv, "y": yv, "u": xv + yv}, bases=bases.Polynomial(2))


def test_an_inverse_of_a_sum_under_exp_with_the_general_step_4():
    """o = exp(k^-1(f(x) + g(y))): no theorem, the gauge from the general Step 4, k learned at log o."""
    net = fn.Network("exp of an inverse")
    x, y = net.inputs("x", "y")
    f, g, k = net.function("f"), net.function("g"), net.function("k")
    e = net.function("e", known=sympy.Lambda(T, sympy.exp(T)))
    net.output("o", net.neuron(e, net.neuron(k.inverse, net.neuron(fn.SUM, net.neuron(f, x), net.neuron(g, y)))))
    rng = np.random.default_rng(4)
    xv, yv = rng.uniform(0.5, 1.5, (2, 300))
    truth = lambda x, y: np.exp(np.cbrt(x**2 + y + 1.0))  # k(m) = m^3
    fitted = fn.fit(net, {"x": xv, "y": yv, "o": truth(xv, yv)},
                    bases={"f": bases.Polynomial(2), "g": bases.Polynomial(1), "k": bases.Polynomial(3)})
    assert len(fitted._form.general_constraints) == 3  # two levels and the scale
    xi, yi = rng.uniform(0.6, 1.4, (2, 100))
    assert np.max(np.abs(fitted.predict(x=xi, y=yi) - truth(xi, yi))) < 1e-8
