"""Networks round-trip through JSON exactly: equal structure, equations and evaluation."""

import numpy as np
import pytest

import funcnets as fn

MODEL_ARGS = {
    "tensor_product_surface": [(0, 0), (2, 3), (5, 5)],
    "parametric_curve": [(0,), (4,)],
    "rational_surface": [(1, 1, 1), (2, 2, 3)],
    "rational_curve": [(2, 2)],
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


# Random valid networks built by hypothesis round-trip in tests/test_properties.py.
