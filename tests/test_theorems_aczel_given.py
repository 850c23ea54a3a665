"""Aczel's sum of products with one family given (issue 26, part 3).

sum_k a_k(s) b_k(t) = sum_i alpha_i(s) f_i(t), the f_i given: the output is
the given side when the unknown side has enough products, and a surface of
rank n (constants Q learned by variable projection) when it has fewer.
Networks are built as a user would, from the equation text with
``equation_network(..., given=...)`` or neuron by neuron, and fitted against
the true surface on held-out points.
"""

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets.bases import Polynomial
from funcnets.network import PRODUCT, SUM
from funcnets.simplify.equation import equation_network

RANK_TWO_OF_THREE = "a(s)*b(t) + c(s)*d(t) = alpha_0(s)*f_0(t) + alpha_1(s)*f_1(t) + alpha_2(s)*f_2(t)"


def _simplified(text, given="f"):
    return fn.simplify(equation_network(text, given=[given]))


@pytest.mark.parametrize("text, given, expected", [
    ("a(s)*b(t) + c(s)*d(t) + e(s)*h(t) = alpha_0(s)*f_0(t) + alpha_1(s)*f_1(t)", "f",
     "alpha_0(s)*f_0(t) + alpha_1(s)*f_1(t)"),
    (RANK_TWO_OF_THREE, "f",
     "(Q_0_2*f_2(t) + f_0(t))*p_0(s) + (Q_1_2*f_2(t) + f_1(t))*p_1(s)"),
    ("B(y)*g_1(x) + A(y)*g_0(x) + C(y)*g_2(x) = a(x)*b(y)", "g",
     "(Q_0_1*g_1(x) + Q_0_2*g_2(x) + g_0(x))*p_0(y)"),
])
def test_typed_equations_are_solved_and_verify(text, given, expected):
    result = _simplified(text, given)
    assert [s.theorem for s in result.steps] == ["aczel_partly_given"]
    (expr,) = result.expressions.values()
    assert sympy.expand(expr - sympy.sympify(expected)) == 0
    assert result.verify(n_points=30).ok


def test_the_rank_solution_satisfies_the_equation_by_substitution():
    result = _simplified(RANK_TWO_OF_THREE)
    sol = result.solutions
    s, t = sympy.symbols("s t")
    f = [sympy.Function(f"f_{i}") for i in range(3)]
    left = sol["a"](s) * sol["b"](t) + sol["c"](s) * sol["d"](t)
    right = sum(sol[f"alpha_{i}"](s) * f[i](t) for i in range(3))
    assert sympy.expand(left - right) == 0


@pytest.mark.parametrize("text, given", [
    ("a(s)*b(t) + c(s)*d(t) = alpha_0(s)*g_0(t) + alpha_1(s)*g_1(t)", "h"),  # nothing given: refused
])
def test_given_must_name_functions_of_the_equation(text, given):
    with pytest.raises(fn.ParameterError, match="'given' parameter of equation_network"):
        equation_network(text, given=[given])


@pytest.mark.parametrize("text, given", [
    ("a(s)*b(t) + c(s)*d(t) = alpha_0(s)*f_0(t) + alpha_1(s)*f_1(t)", None),     # all unknown: Aczel
    ("a(s)*b(t) + a(s)*d(t) = alpha_0(s)*f_0(t) + alpha_1(s)*f_1(t)", "f"),      # a twice
    ("a(s)*b(t) + c(s)*d(t) = alpha_0(s)*f_0(t) + alpha_0(s)*f_1(t)", "f"),      # alpha twice
    ("a(s)*b(t) + c(s)*d(t) = alpha_0(s)*f_0(t) + alpha_1(s)*f_0(t)", "f"),      # f_0 twice
    ("a(s)*b(t) + c(s)*d(t) = alpha_0(s)*f_0(t) + alpha_1(t)*f_1(s)", "f"),      # given on both
    ("a(s)*b(s) + c(s)*d(t) = alpha_0(s)*f_0(t) + alpha_1(s)*f_1(t)", "f"),      # a product on s
])
def test_lookalikes_are_not_solved_by_this_theorem(text, given):
    result = fn.simplify(equation_network(text, given=[given] if given else ()))
    assert "aczel_partly_given" not in [s.theorem for s in result.steps]
    if result.simplified:
        assert result.verify(n_points=20).ok


def _data(rng, truth, n):
    s, t = rng.uniform(-1, 1, (2, n))
    return {"s": s, "t": t}, truth(s, t)


def _held_out(fitted, truth, rng):
    data, z = _data(rng, truth, 300)
    return fitted.predict(**data) - z


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_enough_products_fit_the_given_side(noise):
    """f = (1, t): z = (1 + s^2) + s^3 t, alpha_i learned in cubics."""
    def truth(s, t):
        return 1 + s**2 + s**3 * t

    result = _simplified("a(s)*b(t) + c(s)*d(t) + e(s)*h(t) = alpha_0(s)*f_0(t) + alpha_1(s)*f_1(t)")
    rng = np.random.default_rng(3)
    data, z = _data(rng, truth, 400)
    fitted = fn.fit(result, {**data, "z": z + noise * rng.standard_normal(400)},
                    bases={"alpha_0": Polynomial(3), "alpha_1": Polynomial(3), "f": Polynomial(1)})
    error = _held_out(fitted, truth, rng)
    if noise == 0:
        assert np.max(np.abs(error)) < 1e-8
        assert abs(fitted.function("alpha_1")(0.5) - 0.125) < 1e-8
    else:
        assert np.sqrt(np.mean(error**2)) < noise


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_fewer_products_fit_a_surface_of_that_rank_by_variable_projection(noise):
    """g = (1, s, s^2) on s, two products: z = p_0(t) (1 + 0.5 s^2) + p_1(t) (s - 0.3 s^2)."""
    def truth(s, t):
        return (1 + t) * (1 + 0.5 * s**2) + t**2 * (s - 0.3 * s**2)

    net = fn.Network("user rank two")  # built neuron by neuron, as the docs do
    s, t = net.inputs("s", "t")
    g = net.functions("g", 3, known=True)
    beta = net.functions("beta", 3)
    a, b = net.functions("a", 2), net.functions("b", 2)
    given = net.neuron(SUM, *[net.neuron(PRODUCT, net.neuron(g[i], s), net.neuron(beta[i], t)) for i in range(3)])
    unknown = net.neuron(SUM, *[net.neuron(PRODUCT, net.neuron(a[k], s), net.neuron(b[k], t)) for k in range(2)])
    net.output("z", given, unknown)
    result = fn.simplify(net)
    assert [st.theorem for st in result.steps] == ["aczel_partly_given"]
    rng = np.random.default_rng(5)
    data, z = _data(rng, truth, 400)
    fitted = fn.fit(result, {**data, "z": z + noise * rng.standard_normal(400)},
                    bases={"p_0": Polynomial(2), "p_1": Polynomial(2), "g": Polynomial(2)})
    Q = [float(fitted.coefficients(name)) for name in ("Q_0_2", "Q_1_2")]
    error = _held_out(fitted, truth, rng)
    if noise == 0:
        assert np.max(np.abs(error)) < 1e-8
        assert np.allclose(Q, [0.5, -0.3], atol=1e-8)
    else:
        assert np.sqrt(np.mean(error**2)) < noise
        assert np.allclose(Q, [0.5, -0.3], atol=0.05)
