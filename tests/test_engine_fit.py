"""fit, select and the estimator run Steps 3-4 on a plain Network; the automatic gauge is added
only where it fixes a free direction; a penalty never meets an undetermined gauge (issue 13,
items 1 and 5)."""

import numpy as np
import pytest

import funcnets as fn
from funcnets.bases import BSpline, Polynomial
from funcnets.errors import SingularSystemError
from funcnets.learn import FunctionalNetworkRegressor, select


def henon_like():
    """out = q(v) + p(u), typed in another order than the Henon example."""
    net = fn.Network("henon typed again")
    v, u = net.inputs("v", "u")
    p, q = net.function("p"), net.function("q")
    net.output("out", net.neuron(fn.SUM, net.neuron(q, v), net.neuron(p, u)))
    return net


def series(n=300):
    s = [0.1, 0.2]
    for _ in range(n):
        s.append(1 - 1.4 * s[-1] ** 2 + 0.3 * s[-2])
    s = np.array(s)
    return {"u": s[1:-1], "v": s[:-2], "out": s[2:]}


def test_a_plain_additive_network_fits_without_constraints():
    data = series()
    fitted = fn.fit(henon_like(), data, bases={"p": Polynomial(2), "q": Polynomial(1)})
    u, v = np.random.default_rng(0).uniform(-1, 1, (2, 50))
    np.testing.assert_allclose(fitted.predict(u=u, v=v), 1 - 1.4 * u**2 + 0.3 * v, atol=1e-10)
    # Step 4's constraint q(v_0) = 0 fixed the level: q is 0.3 v up to that shift
    (rel,) = fitted.spec.constraints
    assert str(rel) == "Eq(q(v_0), 0)"
    v0 = fitted.diagnostics["gauge"]["v_0"]
    np.testing.assert_allclose(fitted.function("q")(v), 0.3 * (v - v0), atol=1e-10)


@pytest.mark.parametrize("method", ["lstsq", "minimax", "l1"])
def test_your_own_gauge_replaces_the_automatic_one(method):
    fitted = fn.fit(henon_like(), series(), bases={"p": Polynomial(2), "q": Polynomial(1)},
                    constraints=["q(0)"], method=method)
    np.testing.assert_allclose(fitted.coefficients("p"), [1.0, 0.0, -1.4], atol=1e-9)
    np.testing.assert_allclose(fitted.coefficients("q"), [0.0, 0.3], atol=1e-9)
    assert fitted.diagnostics["dropped_constraints"] == ["Eq(q(v_0), 0)"]


def test_bases_that_fix_the_gauge_are_not_over_constrained():
    data = series()
    fitted = fn.fit(henon_like(), data, bases={"p": Polynomial(2), "q": Polynomial(1, constant=False)})
    np.testing.assert_allclose(fitted.coefficients("p"), [1.0, 0.0, -1.4], atol=1e-9)
    np.testing.assert_allclose(fitted.coefficients("q"), [0.3], atol=1e-9)  # q(v_0) = 0 would break it
    assert fitted.diagnostics["dropped_constraints"] == ["Eq(q(v_0), 0)"]


def additive3():
    net = fn.Network("three inputs")
    c, a, b = net.inputs("c", "a", "b")
    fs = [net.function(n) for n in ("h", "f", "g")]
    net.output("y", net.neuron(fn.SUM, *[net.neuron(f, x) for f, x in zip(fs, (c, a, b))]))
    return net


@pytest.mark.parametrize("penalty", ["gcv", 1e-6])
def test_a_penalty_meets_a_fixed_gauge(penalty):
    rng = np.random.default_rng(1)
    a, b, c = rng.uniform(0, 1, (3, 500))
    truth = np.sin(3 * a) + b**2 + np.exp(c)
    data = {"a": a, "b": b, "c": c, "y": truth + 0.01 * rng.standard_normal(500)}
    fitted = fn.fit(additive3(), data, bases=BSpline(8), penalty=penalty)
    assert fitted.diagnostics["rank"] == fitted.diagnostics["n_free"] == 24 - 2
    assert fitted.training_errors["y"]["rmse"] < 0.013
    at, bt, ct = rng.uniform(0.05, 0.95, (3, 100))
    err = fitted.predict(a=at, b=bt, c=ct) - (np.sin(3 * at) + bt**2 + np.exp(ct))
    assert np.sqrt(np.mean(err**2)) < 0.01


def test_a_plain_associative_network_keeps_its_scale_constraint():
    rng = np.random.default_rng(2)
    x, y, w = rng.uniform(0.1, 1.0, (3, 100))
    data = {"x": x, "y": y, "w": w, "u": np.sqrt(x**2 + y**2 + w**2)}
    fitted = fn.fit(fn.models.associative(), data, bases=Polynomial(3), constraints={"x_0": 0.5})
    np.testing.assert_allclose(fitted.function("F")(np.array([0.3]), np.array([0.4])), [0.5], atol=1e-10)
    assert "dropped_constraints" not in fitted.diagnostics


def test_select_and_the_estimator_fit_a_plain_network():
    data = series()
    sel = select(lambda m: henon_like(), data, {"m": [1, 2]}, bases=lambda m: Polynomial(m),
                 progress=False)
    assert sel.best == {"m": 2}
    X = np.column_stack([data["v"], data["u"]])
    est = FunctionalNetworkRegressor(network=henon_like(), bases=Polynomial(2)).fit(X, data["out"])
    assert est.score(X, data["out"]) > 1 - 1e-12


def test_a_model_without_step_4_gets_the_general_one_and_a_penalty_chooses_nothing():
    import sympy

    from funcnets.learn import ModelSpec

    a, b = sympy.symbols("a b")
    spec = ModelSpec.from_expressions({"z": sympy.Function("f")(a) + sympy.Function("g")(b)},
                                      inputs=["a", "b"])
    x, y = np.random.default_rng(3).uniform(0, 1, (2, 200))
    fitted = fn.fit(spec, {"a": x, "b": y, "z": x + y}, bases=BSpline(6), penalty="gcv")
    assert [str(r) for r in fitted._form.general_constraints] == ["Eq(f(x_g0), 0)"]  # the general Step 4's
    assert fitted.training_errors["z"]["max"] < 1e-8
    with pytest.raises(SingularSystemError, match="A penalty cannot choose"):  # b = a: more than the gauge
        fn.fit(spec, {"a": x, "b": x, "z": 2 * x}, bases=BSpline(6), penalty="gcv")

