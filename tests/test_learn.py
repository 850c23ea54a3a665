"""End-to-end tests of fn.fit and FittedNetwork.

Oracles: exactly representable problems (held-out error near machine
precision), fits of the same system by another path (tensor fast path vs the
general solver, vector output vs column by column, weights vs repeated rows),
direct numpy/linprog solves of hand-built design matrices, and sympy
substitution of the learned functions.
"""

import json

import numpy as np
import pytest
import scipy.optimize
import sympy

import funcnets as fn
from funcnets.bases import BSpline, Polynomial
from funcnets.errors import (BasisError, DataError, FitError, NotMonotoneError, ParameterError,
                             SingularSystemError)
from funcnets.learn import FittedNetwork, ModelSpec, fit
from funcnets.learn.linear_form import LinearForm, linearize


def rng(seed=0):
    return np.random.default_rng(seed)


# -- the paper's exactly representable problems ------------------------------------------
@pytest.fixture(scope="module")
def associative_fit():
    x, y, w = rng(0).uniform(0.1, 1.0, (3, 200))
    data = {"x": x, "y": y, "w": w, "u": np.sqrt(x**2 + y**2 + w**2)}
    return fit(fn.models.associative(), data, bases=Polynomial(3))


def test_associative_operator_is_recovered_to_machine_precision(associative_fit):
    x, y, w = rng(1).uniform(0.1, 1.0, (3, 500))
    pred = associative_fit.predict(x=x, y=y, w=w)
    np.testing.assert_allclose(pred, np.sqrt(x**2 + y**2 + w**2), rtol=0, atol=1e-13)
    F = associative_fit.function("F")
    np.testing.assert_allclose(F(x, y), np.hypot(x, y), rtol=0, atol=1e-13)


def test_associative_generator_is_x_squared_up_to_the_gauge(associative_fit):
    a = associative_fit.coefficients("f")
    assert abs(a[2]) > 0.1
    np.testing.assert_allclose(np.delete(a, 2) / a[2], 0.0, atol=1e-12)
    gauge = associative_fit.diagnostics["gauge"]
    x0 = next(v for k, v in gauge.items() if k != "a")
    # the Step-4 constraint f(x_0) = a holds
    assert float(associative_fit.function("f")(x0)[0]) == pytest.approx(gauge["a"], abs=1e-12)


def test_generalized_associativity_with_polynomial_functions():
    x, y, z = rng(2).uniform(0.0, 1.0, (3, 300))
    u = np.sqrt(1 + x**2 + 2 * y + z**3)
    fitted = fit(fn.models.generalized_associative(), {"x": x, "y": y, "z": z, "u": u},
                 bases=Polynomial(3))
    xt, yt, zt = rng(3).uniform(0.05, 0.95, (3, 400))
    np.testing.assert_allclose(fitted.predict(x=xt, y=yt, z=zt), np.sqrt(1 + xt**2 + 2 * yt + zt**3),
                               atol=1e-12, rtol=0)
    # k(u) = p(x) + q(y) + r(z) holds for the learned functions (sympy substitution)
    funcs = fitted.functions
    X = sympy.Symbol("x")
    k_of_u = funcs["k"].subs(X, sympy.sqrt(1 + X**2 + 2 * sympy.Symbol("y") + sympy.Symbol("z") ** 3))
    total = funcs["p"] + funcs["q"].subs(X, sympy.Symbol("y")) + funcs["r"].subs(X, sympy.Symbol("z"))
    diff = sympy.lambdify(("x", "y", "z"), k_of_u - total)(xt, yt, zt)
    assert np.max(np.abs(diff)) < 1e-11


def _henon(n, a=1.4, b=0.3):
    s = [0.1, 0.2]
    for _ in range(n):
        s.append(1 - a * s[-1] ** 2 + b * s[-2])
    s = np.array(s)
    return {"a": s[1:-1], "b": s[:-2], "x": s[2:]}


def _henon_network():
    net = fn.Network("henon")
    a, b = net.inputs("a", "b")
    f, g = net.function("f"), net.function("g")
    net.output("x", net.neuron(fn.SUM, net.neuron(f, a), net.neuron(g, b)))
    return net


@pytest.mark.parametrize("method", ["lstsq", "minimax", "l1"])
def test_henon_map_coefficients(method):
    fitted = fit(_henon_network(), _henon(300), bases={"f": Polynomial(2), "g": Polynomial(1)},
                 constraints=["g(0)"], method=method)
    np.testing.assert_allclose(fitted.coefficients("f"), [1.0, 0.0, -1.4], atol=1e-9)
    np.testing.assert_allclose(fitted.coefficients("g"), [0.0, 0.3], atol=1e-9)


# -- a user-built network, end to end ----------------------------------------------------------
def _user_network():
    net = fn.Network("user")
    x, y = net.inputs("x", "y")
    f, g = net.function("f"), net.function("g")
    xy = net.neuron(fn.PRODUCT, x, y)
    net.output("z", net.neuron(fn.SUM, net.neuron(f, x), net.neuron(g, xy), y, weights=[1, 1, "c"]))
    return net


def test_user_built_network_end_to_end():
    x, y = rng(4).uniform(-1, 1, (2, 150))
    data = {"x": x, "y": y, "z": x**2 - x + (x * y) ** 3 + 0.5 * y + 2}
    fitted = fit(_user_network(), data, bases=Polynomial(3), constraints=["g(0)"])
    assert fitted.coefficients("c") == pytest.approx(0.5, abs=1e-12)
    np.testing.assert_allclose(fitted.coefficients("f"), [2, -1, 1, 0], atol=1e-12)
    np.testing.assert_allclose(fitted.coefficients("g"), [0, 0, 0, 1], atol=1e-12)
    xt, yt = rng(5).uniform(-1, 1, (2, 100))
    np.testing.assert_allclose(fitted.predict(x=xt, y=yt), xt**2 - xt + (xt * yt) ** 3 + 0.5 * yt + 2,
                               atol=1e-12)
    again = FittedNetwork.from_json(fitted.to_json())
    np.testing.assert_array_equal(again.predict(x=xt, y=yt), fitted.predict(x=xt, y=yt))
    assert again.network == fitted.network


def test_gauge_freedom_without_constraint_is_fixed_by_the_general_step_4():
    x, y = rng(4).uniform(-1, 1, (2, 50))
    data = {"x": x, "y": y, "z": x**2 + (x * y) ** 2 + 0.5 * y}
    fitted = fit(_user_network(), data, bases=Polynomial(2))  # f + k, g - k fit alike
    assert [str(r) for r in fitted._form.general_constraints] == ["Eq(f(x_g0), 0)"]
    assert fitted.training_errors["z"]["max"] < 1e-12
    with pytest.raises(SingularSystemError, match=r"condition number .* f.*g|condition number .* g.*f"):
        fit(_user_network(), {**data, "y": x}, bases=Polynomial(2))  # y = x: more is free than the gauge


def test_homogeneous_residual_gets_a_scale_where_no_constraint_sets_one():
    x, y = rng(0).random((2, 30))
    spec = ModelSpec.from_expressions({"u": sympy.Function("f^-1")(
        sympy.Function("f")(sympy.Symbol("x")) + sympy.Function("f")(sympy.Symbol("y")))}, inputs=["x", "y"])
    fitted = fit(spec, {"x": x, "y": y, "u": np.hypot(x, y)}, bases=Polynomial(3))
    assert [str(r) for r in fitted._form.general_constraints] == ["Eq(-f(x_g0) + f(x_g1), 1)"]
    assert fitted.training_errors["u"]["max"] < 1e-10
    zero = ModelSpec.from_expressions({"z": sympy.Symbol("a") * sympy.Symbol("x")}, inputs=["x"])
    with pytest.raises(FitError, match="zero solution"):  # no function whose scale Step 4 could fix
        fit(zero, {"x": x, "z": np.zeros(30)}, bases=Polynomial(3))


def test_not_monotone_learned_function_cannot_be_inverted():
    x, y, w = rng(6).uniform(-1.0, 1.0, (3, 200))
    fitted = fit(fn.models.associative(), {"x": x, "y": y, "w": w, "u": np.sqrt(x**2 + y**2 + w**2)},
                 bases=Polynomial(3), constraints={"x_0": 0.8})
    with pytest.raises(NotMonotoneError, match="'f' is not monotone"):
        fitted.predict(x=x, y=y, w=w)
    assert fitted.training_errors["u"]["residual"] is True
    assert fitted.training_errors["u"]["max"] < 1e-12


# -- tensor products: fast path against the general path -----------------------------------
def _surface_data(n=600, seed=7):
    s, t = rng(seed).random((2, n))
    P = np.column_stack([s, t, np.sin(2 * s) * np.cos(3 * t)])
    return {"s": s, "t": t, "P": P}


def test_grid_requires_a_tensor_model():
    x = np.linspace(0, 1, 5)
    with pytest.raises(ParameterError, match="'grid' parameter of fit"):
        fit(fn.models.additive(2), {"x_1": x, "x_2": x, "z": np.zeros((5, 5))}, bases=Polynomial(2), grid=True)


def test_family_basis_size_must_match_the_family():
    with pytest.raises(ParameterError, match="family 'f' must have 4 functions"):
        fit(fn.models.tensor_product_surface(3, 3), _surface_data(), bases=BSpline(5))


# -- data layouts, weights, penalties ---------------------------------------------------------
def test_vector_output_equals_column_by_column_fits():
    data = _surface_data(300)
    net = fn.models.separable(2, 2)
    sep = {"x": data["s"], "y": data["t"], "z": data["P"]}
    both = fit(net, sep, bases=Polynomial(2), constraints=["c_0_0 - c_0_0"])
    for k in range(3):
        single = fit(net, {**sep, "z": data["P"][:, k]}, bases=Polynomial(2), constraints=["c_0_0 - c_0_0"])
        np.testing.assert_allclose(both.coefficients("c")[..., k], single.coefficients("c"), atol=1e-10)  # normal equations: rounding of multi- vs single-column solves
    assert both.predict(x=sep["x"][:4], y=sep["y"][:4]).shape == (4, 3)


def test_integer_weights_equal_repeated_rows():
    x1, x2 = rng(9).random((2, 40))
    z = np.sin(3 * x1) + x2**2
    w = rng(10).integers(1, 4, 40)
    net = fn.models.additive(2)
    weighted = fit(net, {"x_1": x1, "x_2": x2, "z": z}, bases=Polynomial(3), constraints=["f_2(0)"], weights=w)
    rep = {"x_1": np.repeat(x1, w), "x_2": np.repeat(x2, w), "z": np.repeat(z, w)}
    repeated = fit(net, rep, bases=Polynomial(3).fitted(x1), constraints=["f_2(0)"])
    np.testing.assert_allclose(weighted.coefficients("f_1"), repeated.coefficients("f_1"), atol=1e-11)


def test_minimax_fit_agrees_with_independent_linprog_of_the_design_matrix():
    x1, x2 = rng(11).random((2, 80))
    z = np.cos(2 * x1) + np.sqrt(x2)
    fitted = fit(fn.models.additive(2), {"x_1": x1, "x_2": x2, "z": z},
                 bases={"f_1": Polynomial(2), "f_2": Polynomial(2, constant=False)}, method="minimax")
    A = np.column_stack([np.ones(80), x1, x1**2, x2, x2**2])
    p = A.shape[1]
    res = scipy.optimize.linprog(np.r_[np.zeros(p), 1.0],
                                 A_ub=np.block([[A, -np.ones((80, 1))], [-A, -np.ones((80, 1))]]),
                                 b_ub=np.r_[z, -z], bounds=[(None, None)] * p + [(0, None)], method="highs-ipm")
    achieved = np.max(np.abs(fitted.predict(x_1=x1, x_2=x2) - z))
    assert achieved == pytest.approx(res.fun, rel=1e-7)
    assert fitted.training_errors["z"]["max"] == pytest.approx(res.fun, rel=1e-7)


def test_bspline_gap_is_a_basis_error_unless_penalized():
    x1 = np.concatenate([np.linspace(0, 0.3, 30), np.linspace(0.8, 1, 30)])
    x2 = rng(12).random(60)
    data = {"x_1": x1, "x_2": x2, "z": np.sin(3 * x1) + x2}
    bases = {"f_1": BSpline(10, degree=1), "f_2": Polynomial(1, constant=False)}
    with pytest.raises(BasisError, match="Add data points in the unsupported knot intervals"):
        fit(fn.models.additive(2), data, bases=bases)
    fitted = fit(fn.models.additive(2), data, bases=bases, penalty="gcv")
    assert fitted.diagnostics["penalty"] > 0 and fitted.training_errors["z"]["rmse"] < 1e-2


def test_gcv_does_not_count_rows_of_weight_zero_as_data():
    """In memory and streamed, weights of zero give the GCV fit without those rows (the gauge
    given, so that its point does not move with the rows)."""
    r = rng(13)
    x1, x2 = r.random((2, 300))
    data = {"x_1": x1, "x_2": x2, "z": np.sin(3 * x1) + x2**2 + 0.05 * r.standard_normal(300)}
    weights = np.where(np.arange(300) % 3 == 0, 0.0, 1.0)
    keep = weights > 0
    bases = {"f_1": BSpline(12, domain=(0, 1)), "f_2": BSpline(12, domain=(0, 1))}
    gauge = {"bases": bases, "penalty": "gcv", "constraints": ["f_1(0.5)"]}
    fewer = fit(fn.models.additive(2), {k: v[keep] for k, v in data.items()}, **gauge)
    chunks = [{k: v[a:a + 100] for k, v in data.items()} for a in range(0, 300, 100)]
    chunk_weights = [weights[a:a + 100] for a in range(0, 300, 100)]
    for fitted in (fit(fn.models.additive(2), data, weights=weights, **gauge),
                   fit(fn.models.additive(2), chunks, weights=chunk_weights, **gauge)):
        assert fitted.diagnostics["penalty"] == pytest.approx(fewer.diagnostics["penalty"], rel=1e-6)  # a grid point
        x = np.linspace(0.05, 0.95, 7)
        assert np.allclose(fitted.predict(x_1=x, x_2=x), fewer.predict(x_1=x, x_2=x), rtol=0, atol=1e-8)


def test_penalty_is_refused_for_lp_methods():
    with pytest.raises(ParameterError, match="'penalty' parameter of fit"):
        fit(_henon_network(), _henon(20), bases=Polynomial(2), method="l1", penalty=1.0)


def test_missing_and_extra_data_are_named():
    with pytest.raises(DataError, match=r"Missing: \['b'\].*Not in the network: \['q'\]"):
        fit(_henon_network(), {"a": np.ones(3), "x": np.ones(3), "q": np.ones(3)}, bases=Polynomial(1))


def test_unknown_gauge_key_is_a_parameter_error():
    with pytest.raises(ParameterError, match="gauge symbols"):
        fit(fn.models.associative(), {"x": np.ones(3), "y": np.ones(3), "w": np.ones(3), "u": np.ones(3)},
            bases=Polynomial(3), constraints={"nope": 1.0})


def test_missing_basis_is_named():
    with pytest.raises(ParameterError, match="Missing: g"):
        fit(_henon_network(), _henon(20), bases={"f": Polynomial(2)})


# -- the linear form ------------------------------------------------------------------------
def test_linearize_reassembles_the_expression():
    x, y, c = sympy.symbols("x y c")
    f, g = sympy.Function("f"), sympy.Function("g")
    expr = (x + 1) * (f(x) + 2 * g(x * y)) + c * y**2 - 3 * x
    lin = linearize(expr, {"f", "g"}, ("c",), "z")
    rebuilt = lin.sympy(("c",))
    assert sympy.expand(rebuilt - expr) == 0


def test_nonlinear_outputs_are_refused_with_a_reason():
    x, y = sympy.symbols("x y")
    f, g = sympy.Function("f"), sympy.Function("g")
    for expr, match in [(f(x) * g(y), "multiplies the unknowns f"),
                        (sympy.exp(f(x)) * g(y), "multiplies the unknowns"),
                        (sympy.sin(f(x) + g(y)), "applies the nonlinear function sin"),
                        (sympy.exp(f(x) * g(y)), "what it wraps is still not linear"),
                        (f(g(x) + y), "itself contains unknowns"),
                        (sympy.Function("F")(x, y), "2 arguments")]:
        with pytest.raises(FitError, match=match):
            LinearForm(ModelSpec.from_expressions({"z": expr}, inputs=["x", "y"]))


def test_implicit_output_residual_applies_the_function_to_both_sides():
    x, y, u = sympy.symbols("x y u")
    k, p = sympy.Function("k"), sympy.Function("p")
    form = LinearForm(ModelSpec.from_expressions({"u": sympy.Function("k^-1")(p(x) + y)}, inputs=["x", "y"]))
    out = form.outputs[0]
    assert out.outer == "k"
    residual = sum(t.factor * sympy.Function(t.block)(t.argument) for t in out.residual_terms()) + out.inner.offset
    assert sympy.expand(residual - (p(x) + y - k(u))) == 0


def test_fitted_network_json_is_plain_json_and_round_trips(associative_fit):
    text = associative_fit.to_json()
    assert json.loads(text)["format"] == "funcnets.FittedNetwork"
    again = FittedNetwork.from_json(text)
    x, y, w = rng(13).uniform(0.1, 1, (3, 20))
    np.testing.assert_array_equal(again.predict(x=x, y=y, w=w), associative_fit.predict(x=x, y=y, w=w))
    assert again.functions == associative_fit.functions


def test_bases_may_be_keyed_by_the_original_function_name(associative_fit):
    x, y, w = rng(0).uniform(0.1, 1.0, (3, 200))
    data = {"x": x, "y": y, "w": w, "u": np.sqrt(x**2 + y**2 + w**2)}
    by_original = fit(fn.models.associative(), data, bases={"F": Polynomial(3)})
    np.testing.assert_allclose(by_original.coefficients("f"), associative_fit.coefficients("f"), atol=1e-12)


def test_fitted_network_draws_its_network(associative_fit):
    import matplotlib

    matplotlib.use("Agg")
    figure = fn.draw(associative_fit)
    assert figure.axes
    assert associative_fit.network is not None and "f" in associative_fit.network.neural_functions


def test_bases_by_original_names_of_generalized_associativity():
    x, y, z = rng(2).uniform(0.0, 1.0, (3, 200))
    u = np.sqrt(1 + x**2 + 2 * y + z**3)
    cubic = Polynomial(3)
    fitted = fit(fn.models.generalized_associative(), {"x": x, "y": y, "z": z, "u": u},
                 bases={"F": cubic, "G": cubic, "K": cubic, "N": cubic})
    assert sorted(fitted.functions) == ["k", "p", "q", "r"]
    assert fitted.training_errors["u"]["max"] < 1e-12


@pytest.mark.parametrize("layout", ["scattered-small", "scattered-cells", "grid"])
def test_tensor_coverage_is_named_even_when_the_solve_is_tried_first(layout):
    """The tensor block's coverage check runs only when its solve fails; the error is the same."""
    from funcnets.surface.api import _spline_basis, surface_network
    from funcnets.surface.knots import uniform_knots

    U = uniform_knots(8, 3)
    family = {"f": _spline_basis(3, U.tobytes()), "f*": _spline_basis(3, U.tobytes())}
    rng = np.random.default_rng(4)
    if layout == "grid":
        s, t = np.linspace(0, 0.5, 40), np.linspace(0, 1, 40)
        data, grid = {"s": s, "t": t, "P": np.add.outer(s, t)}, True
    else:
        n = 500 if layout == "scattered-small" else 50_000
        s, t = 0.5 * rng.random(n), rng.random(n)
        data, grid = {"s": s, "t": t, "P": s + t}, False
    # no data beyond s = 0.5: basis functions 6 and 7 of s see nothing, whatever the condition limit
    with pytest.raises(BasisError, match=r"no data in the knot spans \[0.6, 0.8\), \[0.8, 1\)"):
        fn.fit(surface_network(8, 8), data, family, grid=grid, max_condition=np.inf)


def test_predict_on_no_samples_returns_empty_arrays():
    r = rng(14)
    x1, x2 = r.random((2, 40))
    fitted = fit(fn.models.additive(2), {"x_1": x1, "x_2": x2, "z": x1**2 + x2}, bases=Polynomial(2))
    assert fitted.predict(x_1=np.array([]), x_2=np.array([])).shape == (0,)
