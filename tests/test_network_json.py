"""Networks round-trip through JSON exactly: equal structure, equations and evaluation."""

import numpy as np
import pytest
import sympy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import funcnets as fn

MODEL_ARGS = {
    "tensor_product_surface": [(0, 0), (2, 3), (5, 5)],
    "associative": [()],
    "generalized_associative": [()],
    "additive": [(1,), (4,)],
    "separable": [(0, 2), (3, 3)],
}
CASES = [(name, args) for name, arglist in MODEL_ARGS.items() for args in arglist]


def test_every_model_is_covered():
    assert set(MODEL_ARGS) == set(fn.models.MODELS)


def _random_functions(net, rng):
    table = {}
    for name, f in net.functions.items():
        if f.is_concrete:
            continue
        c = rng.normal(size=f.arity + 1)
        table[name] = (lambda *a, c=c: c[0] + sum(ci * np.tanh(ai) for ci, ai in zip(c[1:], a)))
        table[fn.network.inverse_name(name)] = np.arcsinh
    return table


def _evaluate(net, seed):
    rng = np.random.default_rng(seed)
    data = {x: rng.uniform(0.1, 1.0, 16) for x in net.inputs}
    consts = {c: rng.normal() for c in net.constants}
    return net.evaluate(data, functions=_random_functions(net, np.random.default_rng(seed + 1)), constants=consts)


@pytest.mark.parametrize("name,args", CASES)
def test_models_round_trip(name, args):
    net = fn.models.MODELS[name](*args)
    back = fn.Network.from_json(net.to_json())
    assert back == net
    assert back.equations() == net.equations()
    assert back.expressions() == net.expressions()
    a, b = _evaluate(net, 3), _evaluate(back, 3)
    for out in net.output_names:
        np.testing.assert_array_equal(a.outputs[out], b.outputs[out])


def test_save_and_load(tmp_path):
    net = fn.models.tensor_product_surface(2, 2)
    path = tmp_path / "fig1.json"
    net.save(path)
    assert fn.Network.load(path) == net


@st.composite
def random_networks(draw):
    """Random valid networks: functions of arity 1-3, sums with weights, products, inverses, coincident units."""
    net = fn.Network(draw(st.sampled_from(["n", "random", "my_net"])))
    n_inputs = draw(st.integers(1, 3))
    units = [net.input(f"x{i}") for i in range(n_inputs)]
    a = sympy.Symbol("a")
    funcs = [net.function("g", known=sympy.Lambda(a, a**2 + sympy.Rational(1, 2)))]
    for i in range(draw(st.integers(1, 4))):
        funcs.append(net.function(f"F{i}", arity=draw(st.integers(1, 3)), known=draw(st.sampled_from([None, True]))))
    for k in range(draw(st.integers(1, 8))):
        choice = draw(st.integers(0, 3))
        if choice == 0:
            f = draw(st.sampled_from(funcs))
            args = [draw(st.sampled_from(units)) for _ in range(f.arity)]
            units.append(net.neuron(f, *args))
        elif choice == 1:
            args = draw(st.lists(st.sampled_from(units), min_size=1, max_size=3))
            weights = [draw(st.sampled_from([f"c{k}_{j}", 2, -1.5])) for j in range(len(args))]
            units.append(net.neuron(fn.SUM, *args, weights=weights if draw(st.booleans()) else None))
        elif choice == 2:
            args = draw(st.lists(st.sampled_from(units), min_size=1, max_size=3))
            units.append(net.neuron(fn.PRODUCT, *args))
        else:
            one = [f for f in funcs if f.arity == 1 and not f.is_concrete]
            if one:
                units.append(net.neuron(draw(st.sampled_from(one)).inverse, draw(st.sampled_from(units))))
    candidates = [u for u in units[n_inputs:]] or units
    links = draw(st.lists(st.sampled_from(candidates), min_size=1, max_size=3, unique_by=lambda u: u.name))
    net.output("out", *links)
    return net


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_networks(), st.integers(0, 1000))
def test_random_networks_round_trip(net, seed):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fn.UnusedInputWarning)
        text = net.to_json()
        back = fn.Network.from_json(text)
        assert back == net
        assert back.to_json() == text
        assert back.equations() == net.equations()
        with np.errstate(all="ignore"):
            a, b = _evaluate(net, seed), _evaluate(back, seed)
        np.testing.assert_array_equal(a.outputs["out"], b.outputs["out"])
