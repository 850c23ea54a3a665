"""Every file that a release wrote still loads, and computes what it computed then.

The files in tests/data/release-*/ were written by that release with
tests/data/make_release_files.py; ``expected.json`` beside them holds the
values the release computed.
"""

import json
from pathlib import Path

import numpy as np
import pytest

import funcnets as fn
from funcnets.learn import FittedNetwork

RELEASES = sorted((Path(__file__).parent / "data").glob("release-*"))


def expected(folder):
    return json.loads((folder / "expected.json").read_text())


@pytest.mark.parametrize("folder", RELEASES, ids=[f.name for f in RELEASES])
def test_network_files_load_and_evaluate_as_written(folder):
    values = expected(folder)
    x, y = np.array(values["x"]), np.array(values["y"])
    net = fn.Network.load(folder / "network_concrete.json")
    out = net.evaluate({"x": x, "y": y}, constants={"c": 0.5}).outputs["z"]
    np.testing.assert_allclose(out, values["network_concrete"], rtol=1e-12, atol=1e-12)
    for name in ("network_tensor_3x3", "network_associative", "simplified_tensor_3x3"):
        loaded = fn.Network.load(folder / f"{name}.json")
        assert fn.Network.from_json(loaded.to_json()) == loaded


@pytest.mark.parametrize("folder", RELEASES, ids=[f.name for f in RELEASES])
def test_a_loaded_model_network_equals_the_one_built_today(folder):
    assert fn.Network.load(folder / "network_tensor_3x3.json") == fn.models.tensor_product_surface(3, 3)
    assert fn.Network.load(folder / "network_associative.json") == fn.models.associative()


@pytest.mark.parametrize("name", ["fitted_henon_polynomial", "fitted_henon_bspline",
                                  "fitted_henon_custom"])
@pytest.mark.parametrize("folder", RELEASES, ids=[f.name for f in RELEASES])
def test_fitted_files_load_and_predict_as_written(folder, name):
    values = expected(folder)
    x, y = np.array(values["x"]), np.array(values["y"])
    fitted = FittedNetwork.from_json((folder / f"{name}.json").read_text())
    np.testing.assert_allclose(fitted.predict(a=x, b=y), values[name], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("folder", RELEASES, ids=[f.name for f in RELEASES])
def test_a_fitted_file_with_constraints_and_solutions_loads(folder):
    values = expected(folder)
    x, y = np.array(values["x"]), np.array(values["y"])
    fitted = FittedNetwork.from_json((folder / "fitted_associative.json").read_text())
    assert fitted.spec.constraints and fitted.spec.solutions
    np.testing.assert_allclose(fitted.predict(x=x, y=y, w=x * y), values["fitted_associative"],
                               rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("folder", RELEASES, ids=[f.name for f in RELEASES])
def test_surface_files_load_and_evaluate_as_written(folder):
    values = expected(folder)
    x, y = np.array(values["x"]), np.array(values["y"])
    surface = fn.surface.BSplineSurface.from_json(folder / "surface.json")
    np.testing.assert_allclose(surface(x, y), values["surface"], rtol=1e-12, atol=1e-12)


def test_fitted_files_whose_solutions_name_free_constants_and_operators_round_trip():
    # a Pexider solution keeps a free constant 'a'; generalized associativity names operators
    import numpy as np

    import funcnets as fn
    from funcnets.bases import Polynomial
    from funcnets.learn import FittedNetwork

    net = fn.Network("pexider")
    x, y = net.inputs("x", "y")
    f, g, h = net.function("f"), net.function("g"), net.function("h")
    net.output("z", net.neuron(f, net.neuron(fn.SUM, x, y)), net.neuron(fn.SUM, net.neuron(g, x), net.neuron(h, y)))
    r = np.random.default_rng(0)
    X, Y = r.random((2, 60))
    fitted = fn.fit(fn.simplify(net), {"x": X, "y": Y, "z": 2 * (X + Y) + 1}, bases=Polynomial(2))
    back = FittedNetwork.from_json(fitted.to_json())
    np.testing.assert_allclose(back.predict(x=X, y=Y), fitted.predict(x=X, y=Y), atol=1e-12)
