"""The scale of a homogeneous system (implicit outputs ``S - k(u) = 0``) is fixed on any data.

On exact, exactly representable data the solution is a null direction of the design and the
rank test of :func:`funcnets.learn.gauge.gauge_rows` keeps the scale constraint; on noisy or
inexactly represented data it is not, and dropping ``k(u_1) = a`` left ``c = 0``: a fit whose
predictions were off by the size of the outputs, silently.
"""

import numpy as np
import pytest

import funcnets as fn
from funcnets import bases
from funcnets.simplify import get


def _truth(x, y, z):
    return np.exp(0.5 * x + np.sin(y) + z**2 / 3)


@pytest.mark.parametrize("noise", [0.0, 1e-3])
def test_generalized_associativity_keeps_its_scale_on_inexact_data(noise):
    rng = np.random.default_rng(1)
    x, y, z = rng.uniform(0.5, 1.5, (3, 400))
    u = _truth(x, y, z) + noise * rng.standard_normal(400)
    fitted = fn.fit(get("generalized_associativity").examples()[0], {"x": x, "y": y, "z": z, "u": u},
                    bases.BSpline(10))
    assert not fitted.diagnostics.get("dropped_constraints")
    xi, yi, zi = rng.uniform(0.7, 1.3, (3, 200))  # held out, inside the range k^-1 is learned on
    error = np.sqrt(np.mean((fitted.predict(x=xi, y=yi, z=zi) - _truth(xi, yi, zi)) ** 2))
    assert error < 1e-3  # the outputs are about 5; a zero fit is off by that much


def test_a_user_scale_constraint_replaces_the_automatic_one():
    rng = np.random.default_rng(2)
    w, x, y = rng.uniform(0.5, 1.5, (3, 300))
    net = get("associativity").examples()[0]
    data = {"w": w, "x": x, "y": y, "u": w * x * y + 1e-3 * rng.standard_normal(300)}
    auto = fn.fit(net, data, bases.BSpline(8))
    own = fn.fit(net, data, bases.BSpline(8), constraints=["f(1.2) - 2"])
    assert own.diagnostics.get("dropped_constraints")  # f(x_0) = a: the user's row fixes the scale
    wi, xi, yi = rng.uniform(0.7, 1.3, (3, 100))
    for fitted in (auto, own):
        assert np.max(np.abs(fitted.predict(w=wi, x=xi, y=yi) - wi * xi * yi)) < 0.02
    assert np.isclose(own.function("f")(np.array([1.2]))[0], 2.0)


def _upstream_associativity():
    net = fn.Network("associativity after an unknown h")
    x, y, w = net.inputs("x", "y", "w")
    F, h = net.function("F", arity=2), net.function("h")
    hx = net.neuron(h, x)
    net.output("u", net.neuron(F, net.neuron(F, hx, y), w), net.neuron(F, hx, net.neuron(F, y, w)))
    return net


@pytest.mark.parametrize("noise", [0.0, 1e-3])
def test_the_level_row_is_kept_beside_the_scale_row(noise):
    """f(h(x)) + f(y) + f(w) = f(u): a constant f with f(h(x)) = -f fits any data exactly
    unless the level row f(x_c0) = 0 is kept; the scale row must not stand in for it."""
    rng = np.random.default_rng(1)
    d = {"x": rng.uniform(0, 1, 300), "y": rng.uniform(0.3, 1.3, 300), "w": rng.uniform(0.3, 1.3, 300)}
    truth = np.sqrt((1 + d["x"]) ** 2 + d["y"] ** 2 + d["w"] ** 2)   # f = square, h(x) = (1 + x)
    fitted = fn.fit(_upstream_associativity(), {**d, "u": truth + noise * rng.standard_normal(300)},
                    bases.Polynomial(2))
    assert not fitted.diagnostics.get("dropped_constraints")
    x, y, w = rng.uniform(0.2, 0.8, 100), rng.uniform(0.5, 1.1, 100), rng.uniform(0.5, 1.1, 100)
    error = np.max(np.abs(fitted.predict(x=x, y=y, w=w) - np.sqrt((1 + x) ** 2 + y**2 + w**2)))
    assert error < (1e-10 if noise == 0 else 0.01)  # a constant f is off by about 1


@pytest.mark.parametrize("noise", [0.0, 1e-6])
def test_exact_data_do_not_make_the_scale_direction_look_like_gauge(noise):
    """On exact data the solution is a null direction of the design; the gauge test shuffles
    the outputs so that it is not mistaken for a free level (that dropped a needed row and
    left the system singular)."""
    rng = np.random.default_rng(0)
    d = {k: rng.uniform(0, 1, 600) for k in "xyz"}
    u = np.log(2 + np.exp(d["x"]) + d["y"] ** 2 + d["z"]) + noise * rng.standard_normal(600)
    fitted = fn.fit(fn.models.generalized_associative(), {**d, "u": u}, bases.BSpline(6))
    assert fitted.diagnostics["rank"] == 20 and not fitted.diagnostics.get("dropped_constraints")


@pytest.mark.parametrize("noise", [0.0, 1e-3])
def test_step4_constraints_on_an_absorbed_function_move_to_its_composite(noise):
    """A(B(h(x), y), z) = C(h(x), D(y, z)): p is learned only inside p(h(x)); Step 4's
    p(x_0) = 0 fixes the level of p(h(x)) instead (it was a FitError naming 'p')."""
    from funcnets.learn import FittedNetwork

    net = fn.Network("generalized associativity after h")
    x, y, z = net.inputs("x", "y", "z")
    A, B, C, D = (net.function(k, arity=2) for k in "ABCD")
    hx = net.neuron(net.function("h"), x)
    net.output("u", net.neuron(A, net.neuron(B, hx, y), z), net.neuron(C, hx, net.neuron(D, y, z)))
    rng = np.random.default_rng(0)
    d = {k: rng.uniform(0, 1, 300) for k in "xyz"}

    def truth(x, y, z):
        return np.sqrt(3 + x**2 + 2 * y + z**2)

    u = truth(d["x"], d["y"], d["z"]) + noise * rng.standard_normal(300)
    fitted = fn.fit(net, {**d, "u": u}, bases.Polynomial(2))
    assert "p(h(x))" in fitted.functions and not fitted.diagnostics.get("dropped_constraints")
    xi, yi, zi = rng.uniform(0.2, 0.8, (3, 100))
    error = np.max(np.abs(fitted.predict(x=xi, y=yi, z=zi) - truth(xi, yi, zi)))
    assert error < (1e-10 if noise == 0 else 1e-2)
    again = FittedNetwork.from_json(fitted.to_json())
    assert np.allclose(again.predict(x=xi, y=yi, z=zi), fitted.predict(x=xi, y=yi, z=zi), rtol=0, atol=1e-12)


def test_an_implicit_output_is_predicted_at_its_training_points():
    """Near the ends of the training range the model's error carries f(x) + f(y) + f(w) just past
    f's end values; a B-spline f is inverted on its tangent line there (it was a DataError, and
    training_errors fell back to residuals in f's units)."""
    from funcnets.learn.invert import TANGENT_MARGIN, invert_monotone

    rng = np.random.default_rng(21)
    d = {k: rng.uniform(0.2, 1.5, 600) for k in ("x", "y", "w")}
    truth = np.cbrt(d["x"] ** 3 + d["y"] ** 3 + d["w"] ** 3)
    fitted = fn.fit(fn.models.associative(), {**d, "u": truth + 1e-3 * rng.standard_normal(600)},
                    bases.BSpline(6))
    assert "residual" not in fitted.training_errors["u"]
    assert fitted.training_errors["u"]["rmse"] < 2e-3  # in u's units: about the noise
    predicted = fitted.predict(x=d["x"], y=d["y"], w=d["w"])
    assert np.max(np.abs(predicted - truth)) < 0.02
    # the tangent line is exact for a linear f, and bounded: further out is an error
    line = bases.BSpline(4, degree=1, domain=(0.0, 1.0))
    coef = np.linspace(0.0, 3.0, 4)  # f(x) = 3 x
    x = invert_monotone(line, coef, np.array([-0.15, 1.5, 3.2]), (0.0, 1.0))
    assert np.allclose(x, [-0.05, 0.5, 3.2 / 3], rtol=0, atol=1e-12)
    with pytest.raises(fn.DataError, match="tangent lines"):
        invert_monotone(line, coef, np.array([3.0 * (1 + 2 * TANGENT_MARGIN)]), (0.0, 1.0))


def _chunks(data, k=4):
    n = len(next(iter(data.values())))
    return [{key: v[i] for key, v in data.items()} for i in np.array_split(np.arange(n), k)]


@pytest.mark.parametrize("noise", [0.0, 1e-3])
def test_a_streamed_homogeneous_fit_takes_the_same_gauge_as_in_memory(noise, monkeypatch):
    """The streamed fit finds the gauge from the summed normal equations of the design with
    each chunk's outputs shuffled, as the in-memory fit does from the whole design."""
    from funcnets.learn.solvers import streamed as chunked  # the streamed passes

    rng = np.random.default_rng(1)
    d = {"x": rng.uniform(0, 1, 300), "y": rng.uniform(0.3, 1.3, 300), "w": rng.uniform(0.3, 1.3, 300)}
    u = np.sqrt((1 + d["x"]) ** 2 + d["y"] ** 2 + d["w"] ** 2) + noise * rng.standard_normal(300)
    data = {**d, "u": u}
    memory = fn.fit(_upstream_associativity(), data, bases.Polynomial(2))
    shuffled, calls = chunked.shuffled_outputs, []
    monkeypatch.setattr(chunked, "shuffled_outputs", lambda form, data: calls.append(1) or shuffled(form, data))
    streamed = fn.fit(_upstream_associativity(), _chunks(data), bases.Polynomial(2))
    assert len(calls) == 4  # once per chunk
    assert streamed.diagnostics.get("dropped_constraints") == memory.diagnostics.get("dropped_constraints")
    x, y, w = rng.uniform(0.2, 0.8, (3, 100))
    assert np.allclose(streamed.predict(x=x, y=y, w=w), memory.predict(x=x, y=y, w=w), rtol=0, atol=1e-10)
