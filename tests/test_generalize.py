"""The simplifier runs again on what a substitution leaves (funcnets.simplify.generalize).
Oracles: sympy substitution into the original equations (verify), and the true functions."""

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets import bases


def _chained(first="additive"):
    """g(x + y) = g(x) + g(y) (or g(x) g(y)) beside f(x + y) = g(x) + h(y)."""
    net = fn.Network(f"chained {first}")
    x, y = net.inputs("x", "y")
    f, g, h = net.function("f"), net.function("g"), net.function("h")
    s = net.neuron(fn.SUM, x, y)
    combine = fn.SUM if first == "additive" else fn.PRODUCT
    net.output("u", net.neuron(g, s), net.neuron(combine, net.neuron(g, x), net.neuron(g, y)))
    net.output("v", net.neuron(f, s), net.neuron(fn.SUM, net.neuron(g, x), net.neuron(h, y)))
    return net


def test_what_cauchy_leaves_is_solved_by_pexider_generalized():
    result = fn.simplify(_chained())
    assert [step.theorem for step in result.steps] == ["cauchy_additive", "pexider_additive (generalized)"]
    assert result.unsolved == ()
    t, c = sympy.symbols("t c")
    assert sympy.simplify(result.solutions["f"](t) - result.solutions["h"](t)) == 0
    assert sympy.simplify(result.solutions["f"](t) - c * t).free_symbols <= {sympy.Symbol("d")}
    report = result.verify()
    assert report.ok, report


@pytest.mark.parametrize("noise", [0.0, 1e-3])
def test_the_chained_system_fits(noise):
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 1, (2, 200))
    data = {"x": x, "y": y, "u": 2 * (x + y) + noise * rng.standard_normal(200),
            "v": 2 * (x + y) + 0.5 + noise * rng.standard_normal(200)}
    fitted = fn.fit(_chained(), data, bases=bases.Polynomial(2))
    tol = 1e-10 if noise == 0 else 3 * noise
    assert abs(float(fitted.coefficients("c")) - 2) < tol and abs(float(fitted.coefficients("d")) - 0.5) < 5 * tol
    probe = np.array([0.3, 0.7])
    for name, truth in (("f", 2 * probe + 0.5), ("h", 2 * probe + 0.5), ("g", 2 * probe)):
        assert np.allclose(fitted.function(name)(probe), truth, atol=5 * tol)
    # what it hands out agrees with its predictions: v = f(x + y) = g(x) + h(y)
    xi, yi = rng.uniform(0, 1, (2, 20))
    v = fitted.predict(x=xi, y=yi)["v"]
    assert np.allclose(fitted.function("f")(xi + yi), v, atol=1e-9)
    assert np.allclose(fitted.function("g")(xi) + fitted.function("h")(yi), v, atol=1e-9)


def test_a_generalization_that_does_not_specialize_back_is_declined():
    """exp(c x) + h(y) = f(x + y): Pexider's G is linear, never exp(c x): the equation stays unsolved."""
    result = fn.simplify(_chained("multiplicative"))
    assert [step.theorem for step in result.steps] == ["cauchy_exponential"]
    assert len(result.unsolved) == 1 and "exp" in str(result.unsolved[0])
    with pytest.raises(fn.FitError, match="left equations unsolved"):
        fn.fit(_chained("multiplicative"), {"x": np.ones(5), "y": np.ones(5), "u": np.ones(5), "v": np.ones(5)},
               bases=bases.Polynomial(1))
