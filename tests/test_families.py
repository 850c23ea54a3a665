"""Families as symbolic objects: indexed forms, the tensor neuron, Theorem 1 at family level.

Oracles: the written-out (expanded) forms of today's API, sympy substitution,
and the term-by-term matcher that the family-level one replaces.
"""

import json
from pathlib import Path

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets.bases import BSpline, Polynomial
from funcnets.learn import FittedNetwork, fit
from funcnets.network.families import Member, expand, family_sum, family_sums
from funcnets.simplify.tensor import TensorProduct

RELEASE = Path(__file__).parent / "data" / "release-0.1.0"


def hand_built(M, N, seed=0):
    """Fig. 1 typed by a user: other names, a loop with net.functions, shuffled terms, links swapped."""
    rng = np.random.default_rng(seed)
    net = fn.Network("hand-built")
    u, v = net.inputs("u", "v")
    a, b = net.functions("a", M, known=True), net.functions("b", N, known=True)
    p, q = net.functions("p", N), net.functions("q", M)
    right = [net.neuron(fn.PRODUCT, net.neuron(q[i], v), net.neuron(a[i], u)) for i in rng.permutation(M)]
    left = [net.neuron(fn.PRODUCT, net.neuron(b[j], v), net.neuron(p[j], u)) for j in rng.permutation(N)]
    net.output("height", net.neuron(fn.SUM, *right), net.neuron(fn.SUM, *left))
    return net


@pytest.mark.parametrize("m,n", [(0, 0), (1, 2), (3, 3)])
def test_indexed_equations_and_expressions_expand_to_the_written_out_ones(m, n):
    net = fn.models.tensor_product_surface(m, n)
    assert [expand(e) for e in net.equations(indexed=True)] == net.equations()
    for out, links in net.expressions(indexed=True).items():
        assert [expand(e) for e in links] == net.expressions()[out]
    fig2 = fn.simplify(net).network
    (link,) = fig2.expressions(indexed=True)["P"]
    assert isinstance(link, sympy.Sum) and expand(link) == fig2.expressions()["P"][0]


def test_indexed_forms_do_not_grow_with_the_families():
    small = fn.models.tensor_product_surface(2, 2).equations(indexed=True)[0]
    large = fn.models.tensor_product_surface(99, 99).equations(indexed=True)[0]
    assert sympy.count_ops(small) == sympy.count_ops(large)
    fig2 = fn.simplify(fn.models.tensor_product_surface(99, 99)).network
    assert sympy.count_ops(fig2.expressions(indexed=True)["P"][0]) < 20


def test_family_sums_are_recognized_in_any_order_and_only_over_whole_families():
    net = hand_built(4, 3)
    sums = family_sums(net)
    assert sorted(fs.factors for fs in sums.values()) == [(("a", "u"), ("q", "v")), (("b", "v"), ("p", "u"))]
    partial = fn.Network("partial")
    s, t = partial.inputs("s", "t")
    f, g = partial.functions("f", 3, known=True), partial.functions("g", 3)
    terms = [partial.neuron(fn.PRODUCT, partial.neuron(f[k], s), partial.neuron(g[k], t)) for k in (0, 1)]
    total = partial.neuron(fn.SUM, *terms)
    assert family_sum(partial, total.name) is None  # f_2 g_2 missing: not a sum over the families


def test_member_substitution_and_expansion():
    i, s = sympy.symbols("i s")
    m = Member(sympy.Symbol("f*"), i, s)
    assert str(m) == "f*_i(s)" and m.subs(i, 4).expand_member() == sympy.Function("f*_4")(s)
    assert sympy.latex(m) == r"f^{*}_{i}\left(s\right)"  # the star a superscript, as in the paper
    assert sympy.latex(Member(sympy.Symbol("alpha"), i, s)) == r"\alpha_{i}\left(s\right)"


@pytest.mark.parametrize("M,N", [(1, 1), (3, 2), (4, 4)])
def test_the_family_matcher_agrees_with_the_term_by_term_matcher(M, N):
    net = hand_built(M, N)
    theorem = TensorProduct()
    (match,) = list(theorem._family_candidates(net))
    family = theorem.apply(net, match)
    old = [m for m in _term_candidates(theorem, net)]
    assert len(old) == 1
    by_terms = theorem.apply(net, old[0])
    assert family.network.expressions() == by_terms.network.expressions()
    assert dict(family.solution) == dict(by_terms.solution)
    assert expand(family.result) == sympy.expand(by_terms.result)
    assert expand(match.equation) in (old[0].equation, sympy.Eq(old[0].equation.rhs, old[0].equation.lhs))


def _term_candidates(theorem, net):
    """The term-by-term matches (what the family-level matcher replaces)."""
    from funcnets.simplify.bilinear import bilinear_sites

    for site, form in bilinear_sites(net, lambda sides: sides == ["s", "t"]):
        found = theorem._families(net, form)
        if found is not None:
            from funcnets.simplify.base import Match

            yield Match(theorem.name, site.name, site.equation(), {"form": form, **found})


def test_hand_built_and_model_built_fig1_simplify_and_fit_alike():
    rng = np.random.default_rng(3)
    s, t = rng.random((2, 600))
    z = np.sin(3 * s) * np.cos(2 * t)
    bases = {"f": BSpline(5, domain=(0, 1)), "f*": BSpline(4, domain=(0, 1))}
    model = fit(fn.simplify(fn.models.tensor_product_surface(4, 3)), {"s": s, "t": t, "P": z}, bases=bases)
    mine = fn.simplify(hand_built(5, 4))
    assert [st.theorem for st in mine.steps] == ["tensor_product", "separable_uniqueness"]
    fitted = fit(mine, {"u": s, "v": t, "height": z},
                 bases={"a": BSpline(5, domain=(0, 1)), "b": BSpline(4, domain=(0, 1))})
    np.testing.assert_allclose(fitted.coefficients("height"), model.coefficients("P"), rtol=1e-10, atol=1e-12)
    assert fitted.diagnostics["solver"].startswith("tensor-")


def test_the_tensor_neuron_round_trips_evaluates_and_is_v2():
    net = fn.simplify(fn.models.tensor_product_surface(2, 1)).network
    data = json.loads(net.to_json())
    assert data["version"] == 2 and any(n.get("function") == "TENSOR" for n in data["nodes"])
    again = fn.Network.from_json(net.to_json())
    assert again == net and again.constants == net.constants
    rng = np.random.default_rng(0)
    P = rng.normal(size=(3, 2))
    funcs = {"f": [np.sin, np.cos, np.exp], "f*": [np.square, np.sqrt]}
    x, y = rng.random(7), rng.random(7)
    constants = {f"P_{i}_{j}": P[i, j] for i in range(3) for j in range(2)}
    out = again.evaluate({"s": x, "t": y}, functions=funcs, constants=constants).outputs["P"]
    ref = sum(P[i, j] * funcs["f"][i](x) * funcs["f*"][j](y) for i in range(3) for j in range(2))
    np.testing.assert_allclose(out, ref, rtol=1e-13)


def test_a_release_0_1_0_fig2_with_product_neurons_still_fits_the_same():
    old = fn.Network.load(RELEASE / "simplified_tensor_3x3.json")  # written out: 16 products
    assert not any(n.function is fn.TENSOR for n in old.neurons.values())
    new = fn.simplify(fn.models.tensor_product_surface(3, 3)).network
    assert old.expressions() == new.expressions()
    rng = np.random.default_rng(1)
    s, t = rng.random((2, 300))
    data = {"s": s, "t": t, "P": np.exp(s - t)}
    bases = {"f": BSpline(4, domain=(0, 1)), "f*": BSpline(4, domain=(0, 1))}
    a, b = fit(old, data, bases=bases), fit(new, data, bases=bases)
    np.testing.assert_allclose(a.coefficients("P"), b.coefficients("P"), rtol=1e-10, atol=1e-12)


def test_a_fitted_tensor_model_saves_and_loads_on_the_structured_path():
    rng = np.random.default_rng(2)
    s, t = rng.random((2, 400))
    fitted = fit(fn.simplify(fn.models.tensor_product_surface(3, 3)), {"s": s, "t": t, "P": np.sin(s + t)},
                 bases={"f": BSpline(4, domain=(0, 1)), "f*": BSpline(4, domain=(0, 1))})
    text = fitted.to_json()
    assert json.loads(text)["version"] == 2 and "Sum(" in json.loads(text)["spec"]["expressions"]["P"]
    again = FittedNetwork.from_json(text)
    assert again._form.tensor is not None
    np.testing.assert_array_equal(again.predict(s=s, t=t), fitted.predict(s=s, t=t))
    np.testing.assert_array_equal(again.coefficients("P"), fitted.coefficients("P"))
    # the solutions of the original network, built on demand, agree with the tensor product
    alpha = again.function("alpha_2")(s)
    f_values = np.column_stack([again.function(f"f_{i}")(s) for i in range(4)])
    np.testing.assert_allclose(alpha, f_values @ fitted.coefficients("P")[:, 2], rtol=1e-10, atol=1e-12)


def test_max_condition_reaches_the_tensor_path():
    rng = np.random.default_rng(4)
    s, t = rng.random((2, 500))
    spec = fn.simplify(fn.models.tensor_product_surface(5, 5))
    bases = {"f": BSpline(6, domain=(0, 1)), "f*": BSpline(6, domain=(0, 1))}
    ok = fit(spec, {"s": s, "t": t, "P": s * t}, bases=bases)
    assert ok.diagnostics["solver"].startswith("tensor-") and ok.diagnostics["condition"] > 2
    with pytest.raises(fn.SingularSystemError):
        fit(spec, {"s": s, "t": t, "P": s * t}, bases=bases, max_condition=1.5)


def test_a_general_solver_still_takes_a_tensor_model_written_out():
    rng = np.random.default_rng(5)
    s, t = rng.random((2, 200))
    spec = fn.simplify(fn.models.tensor_product_surface(2, 2))
    bases = {"f": Polynomial(2), "f*": Polynomial(2)}
    exact = fit(spec, {"s": s, "t": t, "P": 1 + s * t**2}, bases=bases)
    minimax = fit(spec, {"s": s, "t": t, "P": 1 + s * t**2}, bases=bases, method="minimax")
    np.testing.assert_allclose(minimax.coefficients("P"), exact.coefficients("P"), atol=1e-7)
    assert not minimax.diagnostics["solver"].startswith("tensor-")


# -- the builder's records: what simplify reads instead of walking the families ---------------
def _graph_from_records(net):
    """The graph an independent reading of the public views gives: kinds, argument positions, links."""
    import networkx as nx

    g = nx.DiGraph()
    for name in net.input_names:
        g.add_node(name, kind="input")
    for name, neuron in net.neurons.items():
        g.add_node(name, kind="neuron")
    for kind, units in (("unit", net.units), ("output", net.outputs)):
        for name in units:
            g.add_node(name, kind=kind)
    for name, neuron in net.neurons.items():
        for pos, a in enumerate(neuron.args):
            g.add_edge(a, name, position=pos)
    for units in (net.units, net.outputs):
        for name, sources in units.items():
            for pos, a in enumerate(sources):
                g.add_edge(a, name, position=pos)
    return g


def test_the_graph_is_built_when_asked_for_and_kept_in_step_with_the_builder():
    net = hand_built(3, 2)
    early = fn.Network("early")
    x, y = early.inputs("x", "y")
    f = early.function("f", arity=2)
    first = early.neuron(f, x, y)
    assert early.layers == [["x", "y"], [first.name]]  # the graph exists from here on
    m = early.unit("m", early.neuron(f, first, y))
    early.output("z", early.neuron(f, m, x), early.neuron(f, y, x))
    for built in (net, early, early.copy()):
        expected = _graph_from_records(built)
        graph = built.to_networkx()
        assert dict(graph.nodes(data="kind")) == dict(expected.nodes(data="kind"))
        assert sorted(graph.edges(data="position")) == sorted(expected.edges(data="position"))
    with pytest.raises(fn.errors.NetworkStructureError, match="cycle"):
        early.connect(early.neurons[early.outputs["z"][0]].name, "m")
    assert sorted(early.to_networkx().edges) == sorted(_graph_from_records(early).edges)


def test_family_records_survive_copies_and_files():
    net = hand_built(3, 2)
    for other in (net.copy(), fn.Network.from_json(net.to_json())):
        assert family_sums(other) == family_sums(net)
        assert [s.theorem for s in fn.simplify(other, cache=False).steps] == \
            ["tensor_product", "separable_uniqueness"]
    fig2 = fn.simplify(net).network
    from funcnets.network.families import tensor_sides

    (tensor,) = [n for n in fig2.neurons.values() if n.function is fn.TENSOR]
    assert tensor_sides(fig2, tensor.name) == (("a", "u"), ("b", "v"))
    assert tensor_sides(fig2.copy(), tensor.name) == (("a", "u"), ("b", "v"))


def test_the_build_history_is_the_cache_key():
    one, two = hand_built(3, 2), hand_built(3, 2)
    assert one._key() == two._key() == one.copy()._key()
    assert one._key() != hand_built(3, 2, seed=1)._key()  # other order of the terms
    renamed = one.copy(name="other")
    assert renamed._key() != one._key()


def test_a_cached_result_changed_by_its_first_caller_is_not_handed_out_again():
    from funcnets.simplify import clear_cache

    clear_cache()
    first = fn.simplify(fn.models.tensor_product_surface(2, 2))
    reference = fn.simplify(fn.models.tensor_product_surface(2, 2), cache=False)
    hit = fn.simplify(fn.models.tensor_product_surface(2, 2))
    assert hit.network == reference.network and hit.network is not first.network
    first.network.input("extra")  # the first caller changes the network it got
    again = fn.simplify(fn.models.tensor_product_surface(2, 2))
    assert "extra" not in again.network.input_names and again.network == reference.network


@pytest.mark.parametrize("prefix, M, N", [("P", 1, 1), ("P", 3, 12), ("Q2", 11, 4), ("P", 247, 280)])
def test_tensor_weight_names_are_the_written_out_ones(prefix, M, N):
    """The names of a tensor neuron's constants (built row by row from stems) are the naive
    ``f"{prefix}_{i}_{j}"``, row-major, and one shared tuple per prefix and shape."""
    from funcnets.network.families import TensorWeights

    names = TensorWeights(prefix, (M, N)).names
    assert names == tuple(f"{prefix}_{i}_{j}" for i in range(M) for j in range(N))
    assert TensorWeights(prefix, (M, N)).names is names


def test_a_lone_tensor_lists_its_shared_names_and_others_follow_in_order():
    """``net.constants`` of Fig. 2 is the tensor's one tuple of names (no copy of its ``M N``
    names); with other weights it is every name in order of first use, as written out."""
    from funcnets.network.families import TensorWeights

    simp = fn.simplify(fn.models.tensor_product_surface(6, 4), cache=False)
    assert simp.network.constants is TensorWeights("P", (7, 5)).names
    net = fn.Network("both")
    s, t = net.inputs("s", "t")
    f, g = net.functions("f", 2, known=True), net.functions("g", 3, known=True)
    z = net.tensor([net.neuron(fi, s) for fi in f], [net.neuron(gj, t) for gj in g], constants="Q")
    net.output("w", net.neuron(fn.SUM, z, s, weights=["c", 1]))
    assert net.constants == tuple(f"Q_{i}_{j}" for i in range(2) for j in range(3)) + ("c",)


def test_the_simplifier_and_the_learner_share_one_tensor_sum():
    """The indexed Fig. 2 sum is made once per prefix, families, sizes and symbols (sympy
    expressions are immutable): the step's result and the learner's model are one object, equal
    to a sum made afresh and, written out, to the network's expressions."""
    from funcnets.learn.form.spec import ModelSpec
    from funcnets.network.families import expand, tensor_sum

    simp = fn.simplify(fn.models.tensor_product_surface(3, 2), cache=False)
    model = ModelSpec.coerce(simp).expressions["P"]
    assert next(st.result for st in simp.steps if st.theorem == "tensor_product") is model
    s, t, i, j = sympy.symbols("s t i j")
    assert model == tensor_sum.__wrapped__("P", ("f", 4), s, ("f*", 3), t, i, j)
    assert sympy.expand(expand(model) - simp.network.expressions()["P"][0]) == 0
