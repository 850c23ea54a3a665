"""The Network builder: structure, validation messages, expressions, equations, evaluation."""

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets.errors import NetworkStructureError, UnusedInputWarning


def associativity():
    net = fn.Network("associativity")
    x, y, w = net.inputs("x", "y", "w")
    F = net.function("F", arity=2)
    left = net.neuron(F, net.neuron(F, x, y), w)
    right = net.neuron(F, x, net.neuron(F, y, w))
    net.output("u", left, right)
    return net


def fig1_by_hand(m, n):
    """Fig. 1 of the paper typed in another order and with other neuron names."""
    net = fn.Network("fig1")
    s, t = net.inputs("s", "t")
    f = net.functions("f", m + 1, known=True)
    fs = net.functions("f*", n + 1, known=True)
    beta = net.functions("beta", m + 1)
    alpha = net.functions("alpha", n + 1)
    right = [net.neuron(fn.PRODUCT, net.neuron(beta[i], t), net.neuron(f[i], s)) for i in range(m + 1)]
    left = [net.neuron(fn.PRODUCT, net.neuron(alpha[j], s), net.neuron(fs[j], t)) for j in range(n + 1)]
    net.output("P", net.neuron(fn.SUM, *left, name="left"), net.neuron(fn.SUM, *right, name="right"))
    return net


def test_issue_example_gives_associativity_equation():
    F = sympy.Function("F")
    x, y, w = sympy.symbols("x y w")
    assert associativity().equations() == [sympy.Eq(F(F(x, y), w), F(x, F(y, w)))]


@pytest.mark.parametrize("m,n", [(1, 1), (2, 3), (5, 5)])
def test_fig1_gives_paper_equation_4(m, n):
    s, t = sympy.symbols("s t")
    lhs = sum(sympy.Function(f"alpha_{j}")(s) * sympy.Function(f"f*_{j}")(t) for j in range(n + 1))
    rhs = sum(sympy.Function(f"beta_{i}")(t) * sympy.Function(f"f_{i}")(s) for i in range(m + 1))
    expected = [sympy.Eq(lhs, rhs)]
    assert fig1_by_hand(m, n).equations() == expected
    assert fn.models.tensor_product_surface(m, n).equations() == expected


def test_read_only_views():
    net = associativity()
    assert list(net.inputs) == ["x", "y", "w"]
    assert "F" in net.functions and net.functions["F"].arity == 2
    assert list(net.outputs) == ["u"] and len(net.outputs["u"]) == 2
    assert len(net.neurons) == 4
    assert len(net.links) == 8 + 2
    assert net.layers[0] == ["x", "y", "w"] and net.layers[-1] == ["u"]
    with pytest.raises(TypeError):
        net.outputs["v"] = ()


def test_family_and_kinds_of_functions():
    net = fn.Network("n")
    fam = net.functions("f", 3, known=True)
    assert [f.name for f in fam] == ["f_0", "f_1", "f_2"]
    assert all(f.is_given and f.family == "f" for f in fam)
    assert net.families()["f"] == fam
    a = sympy.Symbol("a")
    g = net.function("g", known=a**2 + 1)
    assert g.is_concrete and g.apply(sympy.Symbol("z")) == sympy.Symbol("z") ** 2 + 1


def test_weighted_sum_constants_and_inverse():
    net = fn.Network("n")
    x, y = net.inputs("x", "y")
    f = net.function("f")
    total = net.neuron(fn.SUM, net.neuron(f, x), net.neuron(f, y), weights=["a", 2])
    net.output("z", net.neuron(f.inverse, total))
    assert net.constants == ("a",)
    X, Y, A = sympy.symbols("x y a")
    finv, F = sympy.Function("f^-1"), sympy.Function("f")
    assert net.expressions() == {"z": [finv(A * F(X) + 2 * F(Y))]}


def test_storing_unit_equations_and_connect():
    net = fn.Network("n")
    x = net.input("x")
    f, g, h = net.function("f"), net.function("g"), net.function("h")
    m = net.unit("m", net.neuron(f, x))
    net.connect(net.neuron(g, x), m)
    net.output("z", net.neuron(h, m))
    X = sympy.Symbol("x")
    assert net.equations() == [sympy.Eq(sympy.Function("f")(X), sympy.Function("g")(X))]
    assert net.expressions()["z"] == [sympy.Function("h")(sympy.Function("f")(X))]


# ------------------------------------------------------------- validation table
def _cycle():
    net = fn.Network("cyc")
    x = net.input("x")
    f = net.function("f")
    m = net.unit("m", x)
    net.connect(net.neuron(f, m, name="n1"), m)


def _other_network():
    a, b = fn.Network("A"), fn.Network("B")
    x = a.input("x")
    b.output("z", b.neuron(fn.SUM, x))


def _unknown_name():
    net = fn.Network("n")
    net.input("speed")
    net.neuron(net.function("f"), "sped")


def _wrong_arity():
    net = fn.Network("n")
    x = net.input("x")
    net.neuron(net.function("F", arity=2), x, name="bad")


def _different_arities():
    net = fn.Network("n")
    x, y, z = net.inputs("x", "y", "z")
    F = net.function("F", arity=2)
    net.neuron(F, x, y)
    net.neuron(F, x, y, z, name="n3")


def _duplicate_unit():
    net = fn.Network("n")
    net.input("x")
    net.input("x")


def _duplicate_function():
    net = fn.Network("n")
    net.function("F", arity=2)
    net.function("F", arity=3)


def _link_into_input():
    net = fn.Network("n")
    x, y = net.inputs("x", "y")
    net.connect(net.neuron(net.function("f"), x), y)


def _output_no_link():
    fn.Network("n").output("z")


def _weights_on_product():
    net = fn.Network("n")
    x = net.input("x")
    net.neuron(fn.PRODUCT, x, x, weights=[1, 2], name="p")


def _foreign_function():
    a, b = fn.Network("A"), fn.Network("B")
    f = a.function("f")
    b.neuron(f, b.input("x"))


def _no_output():
    net = fn.Network("n")
    net.neuron(net.function("f"), net.input("x"))
    net.expressions()


def _concrete_arity():
    a, b = sympy.symbols("a b")
    fn.Network("n").function("g", arity=1, known=sympy.Lambda((a, b), a * b))


STRUCTURE_ERRORS = [
    (_cycle, ["cycle", "'m'", "n1"]),
    (_other_network, ["belongs to network 'A'"]),
    (_unknown_name, ["no unit named 'sped'", "Did you mean 'speed'"]),
    (_wrong_arity, ["'F'", "arity 2", "'bad'", "1 unit"]),
    (_different_arities, ["'F'", "arity 2", "'n3'", "3 unit"]),
    (_duplicate_unit, ["already has a unit named 'x'"]),
    (_duplicate_function, ["already has a function named 'F'"]),
    (_link_into_input, ["input unit 'y'"]),
    (_output_no_link, ["output unit 'z' has no link"]),
    (_weights_on_product, ["only fn.SUM", "'p'"]),
    (_foreign_function, ["'f' belongs to 'A'"]),
    (_no_output, ["no output unit"]),
    (_concrete_arity, ["'g'", "2 argument", "arity 1"]),
]


@pytest.mark.parametrize("build,fragments", STRUCTURE_ERRORS, ids=[b.__name__ for b, _ in STRUCTURE_ERRORS])
def test_structural_errors_are_refused_with_a_helpful_message(build, fragments):
    with pytest.raises(NetworkStructureError) as info:
        build()
    for fragment in fragments:
        assert fragment in str(info.value)
    assert isinstance(info.value, fn.FuncNetError)


def test_cycle_refused_leaves_network_usable():
    net = fn.Network("cyc")
    x = net.input("x")
    f = net.function("f")
    m = net.unit("m", x)
    n1 = net.neuron(f, m)
    with pytest.raises(NetworkStructureError):
        net.connect(n1, m)
    net.output("z", n1)
    assert net.expressions() == {"z": [sympy.Function("f")(sympy.Symbol("x"))]}


def test_unused_input_warns():
    net = fn.Network("n")
    x, _ = net.inputs("x", "unused")
    net.output("z", net.neuron(net.function("f"), x))
    with pytest.warns(UnusedInputWarning, match="'unused'"):
        net.equations()


# ----------------------------------------------------------------- evaluation
def test_evaluation_reports_disagreement():
    net = associativity()
    rng = np.random.default_rng(1)
    data = {k: rng.uniform(0.1, 1, 50) for k in "xyw"}
    good = net.evaluate(data, functions={"F": lambda a, b: np.sqrt(a**2 + b**2)})
    assert good.max_disagreement < 1e-12
    np.testing.assert_allclose(good.outputs["u"], np.sqrt(data["x"] ** 2 + data["y"] ** 2 + data["w"] ** 2))
    bad = net.evaluate(data, functions={"F": lambda a, b: a - b})
    # F(F(x,y),w) - F(x,F(y,w)) = -2w for subtraction
    assert bad.disagreement["u"] == pytest.approx(2 * data["w"].max())
    assert len(bad.links["u"]) == 2


def test_evaluation_matches_sympy_substitution():
    net = fn.models.tensor_product_surface(2, 1)
    rng = np.random.default_rng(2)
    s, t = rng.uniform(0, 1, 20), rng.uniform(0, 1, 20)
    P = rng.normal(size=(3, 2))
    funcs = {"f": [lambda v, i=i: v**i for i in range(3)], "f*": [lambda v, j=j: np.cos(j * v) for j in range(2)]}
    funcs.update({f"alpha_{j}": (lambda v, j=j: sum(P[i, j] * v**i for i in range(3))) for j in range(2)})
    funcs.update({f"beta_{i}": (lambda v, i=i: sum(P[i, j] * np.cos(j * v) for j in range(2))) for i in range(3)})
    ev = net.evaluate({"s": s, "t": t}, functions=funcs)
    assert ev.max_disagreement < 1e-12
    S, T = sympy.symbols("s t")
    expr = net.expressions()["P"][0]
    repl = {sympy.Function(f"f*_{j}"): sympy.Lambda(T, sympy.cos(j * T)) for j in range(2)}
    repl.update({sympy.Function(f"alpha_{j}"): sympy.Lambda(S, sum(P[i, j] * S**i for i in range(3))) for j in range(2)})
    concrete = sympy.lambdify((S, T), expr.subs(repl), "numpy")
    np.testing.assert_allclose(ev.outputs["P"], concrete(s, t), rtol=1e-12)


def test_evaluation_errors_name_what_is_missing():
    net = associativity()
    with pytest.raises(fn.DataError, match="input 'w'"):
        net.evaluate({"x": [1.0], "y": [2.0]}, functions={"F": np.add})
    with pytest.raises(fn.DataError, match="function 'F'"):
        net.evaluate({"x": [1.0], "y": [2.0], "w": [3.0]})
    with pytest.raises(fn.DataError, match="do not broadcast"):
        net.evaluate({"x": [1.0, 2.0], "y": [2.0, 1.0, 3.0], "w": [3.0]}, functions={"F": np.add})
    sep = fn.models.separable(0, 0)
    with pytest.raises(fn.DataError, match="c_0_0"):
        sep.evaluate({"x": [1.0], "y": [1.0]}, functions={"phi_0": np.exp, "psi_0": np.exp})


def test_concrete_functions_evaluate_without_callables():
    a = sympy.Symbol("a")
    net = fn.Network("n")
    x = net.input("x")
    net.output("z", net.neuron(net.function("sq", known=sympy.Lambda(a, a**2)), x))
    np.testing.assert_allclose(net.evaluate({"x": [1.0, 3.0]}).outputs["z"], [1.0, 9.0])


def test_to_networkx_carries_kinds_and_weights():
    g = fn.models.separable(1, 0).to_networkx()
    kinds = {k for _, k in g.nodes(data="kind")}
    assert kinds == {"input", "neuron", "output"}
    weights = [w for _, _, w in g.edges(data="weight") if w]
    assert weights == ["c_0_0", "c_1_0"]
