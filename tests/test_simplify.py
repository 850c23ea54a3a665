"""simplify(): the paper's Fig. 1 -> Fig. 2 and the classic models, against independent oracles.

The oracles are written here from the paper and from Aczel's book, not from
the library: the expected sympy expression of Fig. 2 (eq. 10), a direct numpy
evaluation of sum_ij P_ij f_i(s) f*_j(t), the quasi-sum of associativity.
"""

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets.simplify import REGISTRY, Theorem, score, simplify
from funcnets.simplify.base import Match

SIZES = [(0, 0), (1, 1), (2, 3), (3, 2), (5, 5)]


def _fig2_oracle(m, n):
    s, t = sympy.symbols("s t")
    return sum(
        sympy.Symbol(f"P_{i}_{j}") * sympy.Function(f"f_{i}")(s) * sympy.Function(f"f*_{j}")(t)
        for i in range(m + 1)
        for j in range(n + 1)
    )


@pytest.mark.parametrize("m,n", SIZES)
def test_tensor_product_gives_fig2_expression(m, n):
    result = simplify(fn.models.tensor_product_surface(m, n))
    assert result.applied and result.steps[0].theorem == "tensor_product"
    assert sympy.expand(result.expressions["P"] - _fig2_oracle(m, n)) == 0
    assert len(result.network.constants) == (m + 1) * (n + 1)
    assert result.constraints == [] and result.gauge == {}
    assert result.unsolved == ()


@pytest.mark.parametrize("m,n", SIZES)
def test_tensor_product_network_follows_the_learner_conventions(m, n):
    net = simplify(fn.models.tensor_product_surface(m, n)).network
    assert net.input_names == ("s", "t") and net.output_names == ("P",)
    used = {nr.function.name for nr in net.neurons.values() if not nr.function.is_operator}
    assert used == {f"f_{i}" for i in range(m + 1)} | {f"f*_{j}" for j in range(n + 1)}
    assert all(net.neural_functions[name].is_given for name in used)
    tensors = [nr for nr in net.neurons.values() if nr.function is fn.TENSOR]
    assert len(tensors) == 1 and len(net.neurons) == (m + 1) + (n + 1) + 1  # Fig. 2: one tensor neuron
    rows = [net.neurons[a].function.name for a in tensors[0].args[:m + 1]]
    cols = [net.neurons[a].function.name for a in tensors[0].args[m + 1:]]
    assert rows == [f"f_{i}" for i in range(m + 1)] and cols == [f"f*_{j}" for j in range(n + 1)]
    expected = [f"P_{i}_{j}" for i in range(m + 1) for j in range(n + 1)]
    assert list(tensors[0].weights.names) == expected == list(net.constants)
    assert net.outputs["P"] == (tensors[0].name,)


@pytest.mark.parametrize("m,n", [(1, 2), (3, 3)])
def test_tensor_product_numerically_equals_a_direct_tensor_product(m, n):
    rng = np.random.default_rng(1)
    result = simplify(fn.models.tensor_product_surface(m, n))
    P = rng.normal(size=(m + 1, n + 1))
    s, t = rng.uniform(0, 1, 50), rng.uniform(0, 1, 50)
    fs = [lambda x, k=k: np.cos(k * x) for k in range(m + 1)]
    gs = [lambda x, k=k: x**k for k in range(n + 1)]
    functions = {**{f"f_{i}": fs[i] for i in range(m + 1)}, **{f"f*_{j}": gs[j] for j in range(n + 1)}}
    constants = {f"P_{i}_{j}": P[i, j] for i in range(m + 1) for j in range(n + 1)}
    got = result.network.evaluate({"s": s, "t": t}, functions, constants).outputs["P"]
    direct = np.einsum("ij,ik,jk->k", P, np.array([f(s) for f in fs]), np.array([g(t) for g in gs]))
    np.testing.assert_allclose(got, direct, rtol=1e-12, atol=1e-12)


def test_tensor_product_solutions_are_the_papers():
    result = simplify(fn.models.tensor_product_surface(1, 1))
    s, t = sympy.symbols("s t")
    f0, f1 = sympy.Function("f_0"), sympy.Function("f_1")
    g0, g1 = sympy.Function("f*_0"), sympy.Function("f*_1")
    P = sympy.symbols("P_0_0 P_0_1 P_1_0 P_1_1")
    alpha_1 = result.solutions["alpha_1"]
    beta_0 = result.solutions["beta_0"]
    assert sympy.expand(alpha_1(s) - (P[1] * f0(s) + P[3] * f1(s))) == 0
    assert sympy.expand(beta_0(t) - (P[0] * g0(t) + P[1] * g1(t))) == 0


def test_associative_becomes_a_quasi_sum():
    result = simplify(fn.models.associative())
    x, y, w = sympy.symbols("x y w")
    f, finv = sympy.Function("f"), sympy.Function("f^-1")
    assert result.expressions["u"] == finv(f(x) + f(y) + f(w))
    assert result.network.input_names == ("x", "y", "w")
    x0, a = sympy.symbols("x_0 a")
    assert result.constraints == [sympy.Eq(f(x0), a)]
    assert result.gauge == {x0: None, a: 1}
    F = result.solutions["F"]
    assert F(x, y) == finv(f(x) + f(y))


def test_generalized_associative_has_the_affine_gauge():
    result = simplify(fn.models.generalized_associative())
    x, y, z = sympy.symbols("x y z")
    k, kinv, p, q, r = (sympy.Function(n) for n in ("k", "k^-1", "p", "q", "r"))
    assert result.expressions["u"] == kinv(p(x) + q(y) + r(z))
    rels = set(result.constraints)
    u0, u1, x0, y0, a = sympy.symbols("u_0 u_1 x_0 y_0 a")
    assert rels == {sympy.Eq(k(u0), 0), sympy.Eq(k(u1), a), sympy.Eq(p(x0), 0), sympy.Eq(q(y0), 0)}
    assert result.gauge[a] == 1 and result.gauge[x0] is None
    assert set(result.solutions) == {"F", "G", "K", "N"}


def test_additive_uniqueness_fixes_all_but_one_function():
    result = simplify(fn.models.additive(3))
    assert result.network == fn.models.additive(3)
    f1, f2 = sympy.Function("f_1"), sympy.Function("f_2")
    x10, x20 = sympy.symbols("x_1_0 x_2_0")
    assert result.constraints == [sympy.Eq(f1(x10), 0), sympy.Eq(f2(x20), 0)]
    assert result.gauge == {x10: None, x20: None}


def test_separable_needs_no_constraint():
    result = simplify(fn.models.separable(2, 1))
    assert [s.theorem for s in result.steps] == ["separable_uniqueness"]
    assert result.constraints == [] and result.network == fn.models.separable(2, 1)


def test_simplify_never_returns_a_worse_network():
    class Worse(Theorem):
        name, step = "worse", 3

        def candidates(self, net):
            yield Match(self.name, net.output_names[0], sympy.Eq(0, 0))

        def apply(self, net, match):
            bigger = fn.models.tensor_product_surface(4, 4)  # more unknown functions
            return self.make_step(match, network=bigger)

    net = fn.models.tensor_product_surface(1, 1)
    result = simplify(net, theorems=[Worse()])
    assert not result.applied and result.network is net
    assert any("scores" in text for text in result.rejected)
    assert score(net) < score(fn.models.tensor_product_surface(4, 4))


def test_simplify_repeats_until_nothing_applies():
    # Cauchy's additive equation inside Pexider's: after solving one output,
    # the other output is solved in a second round.
    net = fn.Network("two equations")
    x, y = net.inputs("x", "y")
    f, g, h, k = (net.function(n) for n in "fghk")
    net.output("z1", net.neuron(f, net.neuron(fn.SUM, x, y)), net.neuron(fn.SUM, net.neuron(f, x), net.neuron(f, y)))
    net.output("z2", net.neuron(g, net.neuron(fn.PRODUCT, x, y)), net.neuron(fn.SUM, net.neuron(h, x), net.neuron(k, y)))
    result = simplify(net)
    assert [s.theorem for s in result.steps] == ["cauchy_additive", "pexider_logarithmic"]
    assert result.unsolved == ()
    result.verify()


def test_simplify_rejects_what_is_not_a_network():
    with pytest.raises(fn.FuncNetError, match="needs a funcnets Network"):
        simplify("tensor_product_surface")


def test_cached_results_are_independent_copies():
    net = fn.models.tensor_product_surface(2, 2)
    first = simplify(net)
    second = simplify(net)
    assert first.network == second.network and first.network is not second.network
    second.network.input("extra")
    assert simplify(net).network.input_names == ("s", "t")


def test_registry_order_is_the_documented_one():
    names = [t.name for t in REGISTRY]
    assert len(set(names)) == len(names)
    assert names.index("cauchy_additive") < names.index("pexider_additive")
    assert names.index("associativity") < names.index("generalized_associativity")
    assert all(t.step == 3 for t in REGISTRY[: names.index("additive_uniqueness")])


def test_coincident_intermediate_unit_is_solved_and_used_downstream():
    net = fn.Network("inner associativity")
    x, y, w = net.inputs("x", "y", "w")
    F, g = net.function("F", arity=2), net.function("g", known=True)
    m = net.unit("m", net.neuron(F, net.neuron(F, x, y), w), net.neuron(F, x, net.neuron(F, y, w)))
    net.output("z", net.neuron(g, m))
    result = simplify(net)
    assert result.steps[0].site == "m" and result.unsolved == ()
    sx, sy, sw = sympy.symbols("x y w")
    f, finv, gg = sympy.Function("f"), sympy.Function("f^-1"), sympy.Function("g")
    assert result.expressions["z"] == gg(finv(f(sx) + f(sy) + f(sw)))
    result.verify()


def test_an_unsolvable_intermediate_unit_blocks_rewriting_with_a_reason():
    net = fn.models.associative()
    x, y = net.input_names[:2]
    f, g = net.function("f1"), net.function("g1")
    net.unit("m", net.neuron(f, x), net.neuron(g, y))
    result = simplify(net)
    assert not result.simplified and result.network is net
    assert any("coincident intermediate units ['m']" in text for text in result.rejected)


def _random_fig1(rng):
    """Fig. 1 typed in by someone else: random names, sizes, term/factor/link order, upstream neurons."""
    pool = [f"{a}{b}" for a in "abcdeghkmnuvw" for b in "xyz"]
    names = list(rng.permutation(pool))
    m, n = (int(k) for k in rng.integers(0, 4, 2))
    net = fn.Network("random fig1")
    s_in, t_in = net.inputs(names.pop(), names.pop())
    s = net.neuron(net.function(names.pop(), known=True), s_in) if rng.random() < 0.5 else s_in
    f = net.functions(names.pop(), m + 1, known=True)
    g = net.functions(names.pop(), n + 1, known=True)
    alpha, beta = net.functions(names.pop(), n + 1), net.functions(names.pop(), m + 1)

    def product(a, b):
        return net.neuron(fn.PRODUCT, *((a, b) if rng.random() < 0.5 else (b, a)))

    left = [product(net.neuron(alpha[j], s), net.neuron(g[j], t_in)) for j in rng.permutation(n + 1)]
    right = [product(net.neuron(beta[i], t_in), net.neuron(f[i], s)) for i in rng.permutation(m + 1)]
    links = [net.neuron(fn.SUM, *left), net.neuron(fn.SUM, *right)]
    net.output(names.pop(), *(links if rng.random() < 0.5 else links[::-1]))
    return net, m, n


@pytest.mark.parametrize("seed", range(6))
def test_tensor_product_matches_on_structure_not_names(seed):
    net, m, n = _random_fig1(np.random.default_rng(seed))
    result = simplify(net)
    assert [s.theorem for s in result.steps] == ["tensor_product", "separable_uniqueness"]
    assert len(result.network.constants) == (m + 1) * (n + 1)
    assert result.network.input_names == net.input_names
    assert result.network.output_names == net.output_names
    assert not any(f.is_unknown for f in result.network.neural_functions.values())
    result.verify(n_points=16)


def test_theorems_parameter_is_checked():
    with pytest.raises(fn.ParameterError, match="'theorems' parameter of simplify must be a sequence"):
        simplify(fn.models.associative(), theorems=["associativity"])
    with pytest.raises(fn.ParameterError, match="'max_steps' parameter of simplify must be an int >= 0"):
        simplify(fn.models.associative(), max_steps=-1)
    assert not simplify(fn.models.associative(), max_steps=0).simplified
