"""B-spline curves: fit_curve through the curve network, BSplineCurve, and spline spaces.

Oracles: scipy's make_lsq_spline (the same least-squares problem), a chord
length computed by hand, scipy's BSpline evaluation, and random splines moved
into larger spaces and evaluated in both.
"""

import numpy as np
import pytest
from scipy.interpolate import BSpline, make_lsq_spline

import funcnets as fn
from funcnets.errors import BasisError, DataError, ParameterError
from funcnets.surface.curve import (BSplineCurve, common_space, curve_network, embedding_matrix,
                                    space_difference)
from funcnets.surface.knots import uniform_knots


def _noisy_curve(n, d, seed=0):
    rng = np.random.default_rng(seed)
    u = np.sort(rng.random(n))
    u[0], u[-1] = 0.0, 1.0
    X = np.c_[np.cos(3 * u), np.sin(2 * u), u**2, np.exp(u)][:, :d]
    return u, X + 0.01 * rng.standard_normal(X.shape)


# ---------------------------------------------------------------- fit_curve against scipy


@pytest.mark.parametrize("d", [1, 2, 3])
@pytest.mark.parametrize("size, degree", [(4, 3), (9, 3), (12, 2), (6, 1)])
def test_fit_curve_equals_make_lsq_spline(d, size, degree):
    u, X = _noisy_curve(300, d, seed=size + d)
    curve = fn.surface.fit_curve(X, size=size, degree=degree, params=u)
    scipy_spline = make_lsq_spline(u, X, curve.knots, degree)
    np.testing.assert_allclose(curve.control_points, scipy_spline.c.reshape(size, d), atol=1e-10, rtol=0)


def test_fit_curve_with_weights_and_averaging_knots_equals_make_lsq_spline():
    u, X = _noisy_curve(200, 3, seed=5)
    w = np.random.default_rng(6).uniform(0.1, 2.0, 200)
    curve = fn.surface.fit_curve(X, size=8, params=u, knots="averaging", weights=w)
    scipy_spline = make_lsq_spline(u, X, curve.knots, 3, w=np.sqrt(w))   # scipy weighs residuals
    np.testing.assert_allclose(curve.control_points, scipy_spline.c, atol=1e-10, rtol=0)
    assert not np.allclose(curve.knots, uniform_knots(8, 3))    # the rule was applied


def test_fit_curve_on_given_knots_and_interior_knots():
    u, X = _noisy_curve(150, 2, seed=7)
    interior = [0.2, 0.25, 0.7]
    a = fn.surface.fit_curve(X, size=7, params=u, knots=interior)
    b = fn.surface.fit_curve(X, size=7, params=u, knots=np.r_[[0] * 4, interior, [1] * 4])
    assert a == b
    np.testing.assert_allclose(a.control_points, make_lsq_spline(u, X, a.knots, 3).c, atol=1e-10)


def test_fit_curve_goes_through_fn_fit(monkeypatch):
    import funcnets.surface.curve as curve  # the engine's fit, as curve.py binds it

    calls = []
    real = curve.fit

    def spy(network, data, **kwargs):
        calls.append((network.name, sorted(data)))
        return real(network, data, **kwargs)

    monkeypatch.setattr(curve, "fit", spy)
    u, X = _noisy_curve(50, 3)
    fn.surface.fit_curve(X, size=5, params=u)
    assert calls == [("parametric_curve(4)", ["s", "x"])]


def test_curve_network_is_the_models_curve():
    net = curve_network(3)
    assert net == fn.models.parametric_curve(2)
    assert [str(e) for e in net.expressions()["x"]] == [
        "P_0*f_0(s) + P_1*f_1(s) + P_2*f_2(s)"]


def test_parametric_curve_model():
    net = fn.models.parametric_curve(3)
    assert list(net.inputs) == ["s"] and net.output_names == ("x",)
    assert net.constants == ("P_0", "P_1", "P_2", "P_3")
    assert not net.equations()
    with pytest.raises(ParameterError, match="'m' parameter of parametric_curve"):
        fn.models.parametric_curve(-1)


def test_a_polynomial_of_the_degree_is_recovered_exactly():
    s = np.linspace(0, 1, 25)
    X = np.c_[1 - 2 * s + s**3, s**2]
    curve = fn.surface.fit_curve(X, size=6, params=s)
    assert curve.metadata["max_error"] < 1e-12
    np.testing.assert_allclose(curve(s), X, atol=1e-12)


# ---------------------------------------------------------------- parameters and metadata


def test_chord_parameters_are_the_normalized_cumulative_chord_length():
    rng = np.random.default_rng(2)
    X = np.cumsum(rng.random((40, 3)), axis=0)
    steps = np.linalg.norm(np.diff(X, axis=0), axis=1)
    u = np.r_[0.0, np.cumsum(steps)] / steps.sum()
    by_chord = fn.surface.fit_curve(X, size=6)               # the default
    by_hand = fn.surface.fit_curve(X, size=6, params=u)
    np.testing.assert_allclose(by_chord.control_points, by_hand.control_points, atol=1e-12)
    assert by_chord.metadata["parameterization"] == "chord"
    assert by_hand.metadata["parameterization"] == "given"


def test_uniform_parameters():
    X = np.c_[np.linspace(0, 1, 11) ** 2, np.zeros(11)]
    a = fn.surface.fit_curve(X, size=4, params="uniform")
    b = fn.surface.fit_curve(X, size=4, params=np.linspace(0, 1, 11))
    assert np.array_equal(a.control_points, b.control_points)


def test_metadata_errors_are_the_distances_at_the_data():
    u, X = _noisy_curve(120, 3, seed=11)
    curve = fn.surface.fit_curve(X, size=7, params=u)
    dist = np.linalg.norm(make_lsq_spline(u, X, curve.knots, 3)(u) - X, axis=1)
    meta = curve.metadata
    assert meta["n_points"] == 120 and meta["size"] == 7 and meta["degree"] == 3
    assert meta["rms_error"] == pytest.approx(np.sqrt(np.mean(dist**2)), rel=1e-9)
    assert meta["mean_error"] == pytest.approx(np.mean(dist), rel=1e-9)
    assert meta["max_error"] == pytest.approx(np.max(dist), rel=1e-9)


# ---------------------------------------------------------------- bad inputs


@pytest.mark.parametrize("points, kwargs, error, match", [
    (np.zeros((10, 3, 2)), {}, DataError, r"\(n, d\) array"),
    (np.zeros((1, 3)), {}, DataError, "at least 2 points"),
    ([[0, 1], [1]], {}, DataError, "numeric"),
    ("points.csv", {}, DataError, "read_points"),
    (np.full((10, 2), np.nan), {}, DataError, "non-finite"),
    (np.random.default_rng(0).random((5, 2)), {"size": 6}, DataError, "5 points cannot determine 6"),
    (np.random.default_rng(0).random((9, 2)), {"size": 3}, ParameterError, "'size' parameter of fit_curve must be an int >= 4"),
    (np.random.default_rng(0).random((9, 2)), {"degree": -1}, ParameterError, "'degree' parameter of fit_curve"),
    (np.random.default_rng(0).random((9, 2)), {"params": "plane"}, ParameterError, "'params' parameter of fit_curve"),
    (np.random.default_rng(0).random((9, 2)), {"knots": "even"}, ParameterError, "'knots' parameter of fit_curve"),
    (np.random.default_rng(0).random((9, 2)), {"params": np.linspace(0, 1, 8)}, DataError, r"shape \(9,\)"),
    (np.random.default_rng(0).random((9, 2)), {"params": np.linspace(0, 2, 9)}, DataError, r"outside \[0, 1\]"),
    (np.random.default_rng(0).random((9, 2)), {"params": [0, .1, .2, .5, .4, .6, .7, .8, 1]}, DataError,
     r"nondecreasing along the points.*params\[4\] = 0.4 < params\[3\] = 0.5"),
    (np.random.default_rng(0).random((9, 2)), {"weights": -np.ones(9)}, DataError, "weights. parameter of fit_curve must be finite and nonnegative"),
    (np.random.default_rng(0).random((9, 2)), {"knots": [0.5, 0.6, 0.7]}, BasisError, "knot vector"),
])
def test_bad_inputs_are_refused_with_a_message(points, kwargs, error, match):
    kwargs = {"size": 4, **kwargs}
    with pytest.raises(error, match=match):
        fn.surface.fit_curve(points, **kwargs)


def test_a_basis_function_without_data_is_refused():
    u = np.r_[np.linspace(0, 0.2, 20), np.linspace(0.9, 1, 20)]
    X = np.c_[u, u**2]
    with pytest.raises(BasisError, match="no data in the knot spans"):
        fn.surface.fit_curve(X, size=12, params=u)


# ---------------------------------------------------------------- BSplineCurve


def test_bspline_curve_evaluates_as_scipy():
    rng = np.random.default_rng(4)
    knots = np.r_[[0] * 4, 0.3, 0.6, [1] * 4]
    P = rng.standard_normal((6, 3))
    curve = BSplineCurve(P, knots, 3)
    x = np.linspace(0, 1, 33)
    np.testing.assert_allclose(curve(x), BSpline(knots, P, 3)(x), atol=1e-14)
    np.testing.assert_allclose(curve.bspline(x), curve(x), atol=1e-14)
    assert curve.size == 6 and curve.dim == 3 and repr(curve) == "BSplineCurve(size=6, degree=3, dim=3)"
    assert curve == BSplineCurve(P.copy(), knots, 3) and curve != BSplineCurve(P + 1, knots, 3)
    with pytest.raises(ValueError):
        curve.control_points[0, 0] = 1.0                      # a value: read-only
    with pytest.raises(DataError, match=r"outside \[0, 1\]"):
        curve([0.5, 1.5])


def test_bspline_curve_refuses_bad_construction():
    with pytest.raises(ParameterError, match="at least 4 control points"):
        BSplineCurve(np.zeros((3, 2)), [0, 0, 0, 1, 1, 1], 3)
    with pytest.raises(BasisError, match="must have 6 entries"):
        BSplineCurve(np.zeros((3, 2)), [0, 0, 1, 1], 2)
    with pytest.raises(DataError, match="finite"):
        BSplineCurve(np.full((2, 2), np.inf), [0, 0, 1, 1], 1)


# ---------------------------------------------------------------- spline spaces


@pytest.mark.parametrize("old, new", [
    ((np.r_[[0] * 4, [1] * 4], 3), (np.r_[[0] * 4, 0.5, [1] * 4], 3)),               # insertion
    ((np.r_[[0] * 3, 0.4, [1] * 3], 2), (np.r_[[0] * 4, 0.4, 0.4, [1] * 4], 3)),      # elevation
    ((np.r_[[0] * 2, 0.25, 0.5, [1] * 2], 1), (np.r_[[0] * 4, [.25] * 3, .3, [.5] * 3, .8, [1] * 4], 3)),
])
def test_embedding_keeps_the_curve(old, new):
    rng = np.random.default_rng(8)
    (T, p), (T2, p2) = old, new
    c = rng.standard_normal((len(T) - p - 1, 3))
    R = embedding_matrix(T, p, T2, p2)
    x = rng.random(100)
    np.testing.assert_allclose(BSpline(T2, R @ c, p2)(x), BSpline(T, c, p)(x), atol=1e-12)
    assert space_difference(T, p, T2, p2) is None


def test_common_space_holds_every_space():
    spaces = [(np.r_[[0] * 3, 0.5, [1] * 3], 2), (np.r_[[0] * 2, 0.25, 0.5, [1] * 2], 1),
              (np.r_[[0] * 4, [1] * 4], 3)]
    knots, degree = common_space(spaces)
    assert degree == 3
    # 0.25: linear, raised by 2 -> 3; 0.5: max(quadratic + 1, linear + 2) = 3
    assert knots.tolist() == [0, 0, 0, 0, 0.25, 0.25, 0.25, 0.5, 0.5, 0.5, 1, 1, 1, 1]
    assert all(space_difference(t, p, knots, degree) is None for t, p in spaces)


def test_space_difference_says_why():
    cubic = np.r_[[0] * 4, 0.5, [1] * 4]
    assert "degree 3 is higher" in space_difference(cubic, 3, np.r_[[0] * 3, 0.5, [1] * 3], 2)
    assert "missing 0.3" in space_difference(np.r_[[0] * 4, 0.3, [1] * 4], 3, cubic, 3)
    assert "once raised to degree 3" in space_difference(np.r_[[0] * 3, 0.5, [1] * 3], 2, cubic, 3)


def test_a_fitted_curve_round_trips_through_json(tmp_path):
    from funcnets.surface import BSplineCurve

    u = np.linspace(0, 1, 40)
    curve = fn.surface.fit_curve(np.c_[np.cos(2 * u), np.sin(2 * u), u], size=8)
    path = tmp_path / "curve.json"
    text = curve.to_json(path)
    for again in (BSplineCurve.from_json(text), BSplineCurve.from_json(path), BSplineCurve.from_json(str(path))):
        assert again == curve and again.metadata == curve.metadata
        np.testing.assert_array_equal(again(u), curve(u))  # lossless
