"""Gordon-Coons surfaces (gordon_surface, coons_patch) and isoparametric-curve constraints.

Oracles: a known B-spline surface and its isoparametric curves (extracted by
hand from the control net with scipy's design matrix), the bilinear patch,
surfaces that lie in the blending space (reproduced exactly), a KKT system
solved with numpy, and the project's null-space solver.
"""

import numpy as np
import pytest
from scipy.interpolate import BSpline

import funcnets as fn
from funcnets.errors import DataError, ParameterError
from funcnets.learn.lstsq import MatrixSystem, solve_lstsq
from funcnets.surface import BSplineSurface, coons_patch, gordon_surface, isocurve_constraints
from funcnets.surface.curve import BSplineCurve, embedding_matrix
from funcnets.surface.gordon import GordonSurface
from funcnets.surface.knots import uniform_knots

X = np.linspace(0, 1, 101)


def _surface(M=7, N=6, p=3, q=2, seed=3):
    rng = np.random.default_rng(seed)
    knots = (uniform_knots(M, p), uniform_knots(N, q))
    return BSplineSurface(rng.standard_normal((M, N, 3)), knots, (p, q))


def iso_s(surf, s):
    """The isoparametric curve t -> surf(s, t) as a scipy BSpline (from the control net)."""
    (U, V), (p, q) = surf.knots, surf.degree
    b = BSpline.design_matrix([s], U, p).toarray()[0]
    return BSpline(V, np.einsum("a,abd->bd", b, surf.control_points), q)


def iso_t(surf, t):
    """The isoparametric curve s -> surf(s, t)."""
    (U, V), (p, q) = surf.knots, surf.degree
    b = BSpline.design_matrix([t], V, q).toarray()[0]
    return BSpline(U, np.einsum("b,abd->ad", b, surf.control_points), p)


def _network(surf, s_values, t_values):
    return [iso_s(surf, s) for s in s_values], [iso_t(surf, t) for t in t_values]


def _interpolation_error(gordon, g, s_values, f, t_values):
    worst = 0.0
    for s, curve in zip(s_values, g):
        worst = max(worst, np.max(np.abs(gordon(s, X) - np.asarray(curve(X)).reshape(len(X), -1))))
    for t, curve in zip(t_values, f):
        worst = max(worst, np.max(np.abs(gordon(X, t) - np.asarray(curve(X)).reshape(len(X), -1))))
    return worst


# ---------------------------------------------------------------- Gordon surfaces


@pytest.mark.parametrize("s_values, t_values", [
    ([0.0, 0.2, 0.45, 0.7, 1.0], [0.1, 0.5, 0.9]),
    ([0.0, 1.0], [0.0, 1.0]),
    ([0.3, 0.6, 0.65], [0.0, 0.25, 0.5, 0.75]),
    ([0.5], [0.2, 0.8]),
])
def test_gordon_surface_of_isoparametric_curves_interpolates_them(s_values, t_values):
    surf = _surface()
    g, f = _network(surf, s_values, t_values)
    gordon = gordon_surface(g, s_values, f, t_values)
    assert isinstance(gordon, BSplineSurface)
    assert _interpolation_error(gordon, g, s_values, f, t_values) < 1e-10


def test_gordon_surface_is_exportable(tmp_path):
    surf = _surface(seed=4)
    g, f = _network(surf, [0, 0.5, 1], [0, 0.3, 1])
    gordon = gordon_surface(g, [0, 0.5, 1], f, [0, 0.3, 1])
    path = tmp_path / "gordon.json"
    gordon.to_json(path)
    again = BSplineSurface.from_json(path)
    assert again == gordon and again.metadata["construction"] == "gordon"
    gordon.to_obj(tmp_path / "gordon.obj", resolution=8)
    assert (tmp_path / "gordon.obj").stat().st_size > 0


def test_curves_of_one_family_on_different_knots_and_degrees():
    surf = _surface(seed=5)
    s_values, t_values = [0.0, 0.4, 1.0], [0.0, 0.6, 1.0]
    g, f = _network(surf, s_values, t_values)
    # g[1] refined by an extra knot, f[0] written as a BSplineCurve
    (U, V), (p, q) = surf.knots, surf.degree
    V2 = np.sort(np.r_[V, 0.55])
    g[1] = BSpline(V2, embedding_matrix(V, q, V2, q) @ g[1].c, q)
    f[0] = BSplineCurve(f[0].c, U, p)
    gordon = gordon_surface(g, s_values, f, t_values)
    assert isinstance(gordon, BSplineSurface) and 0.55 in gordon.knots[1]
    assert _interpolation_error(gordon, g, s_values, f, t_values) < 1e-10


def test_a_surface_in_the_blending_space_is_reproduced():
    # cubic (Bezier) in s and quadratic in t: 4 and 3 curves at any parameters span the
    # blending spaces, so the skinned surfaces and the Boolean sum are the surface itself.
    rng = np.random.default_rng(6)
    surf = BSplineSurface(rng.standard_normal((4, 3, 3)), (uniform_knots(4, 3), uniform_knots(3, 2)), (3, 2))
    s_values, t_values = [0.1, 0.3, 0.8, 0.9], [0.0, 0.4, 0.7]
    g, f = _network(surf, s_values, t_values)
    gordon = gordon_surface(g, s_values, f, t_values)
    np.testing.assert_allclose(gordon(X, X[::-1]), surf(X, X[::-1]), atol=1e-10)
    callables = gordon_surface([c.__call__ for c in g], s_values, [c.__call__ for c in f], t_values)
    np.testing.assert_allclose(callables(X, X[::-1]), surf(X, X[::-1]), atol=1e-10)


def test_gordon_with_callables_interpolates_and_agrees_with_the_bspline_result():
    surf = _surface(seed=7)
    s_values, t_values = [0.0, 0.3, 0.6, 1.0], [0.0, 0.5, 1.0]
    g, f = _network(surf, s_values, t_values)
    exact = gordon_surface(g, s_values, f, t_values)
    wrapped = gordon_surface([lambda t, c=c: c(t) for c in g], s_values,
                             [lambda s, c=c: c(s) for c in f], t_values)
    assert isinstance(wrapped, GordonSurface)
    assert repr(wrapped) == "GordonSurface(curves=(4, 3), blend_degree=(3, 2), dim=3)"
    assert _interpolation_error(wrapped, g, s_values, f, t_values) < 1e-10
    np.testing.assert_allclose(wrapped(X, X[::-1]), exact(X, X[::-1]), atol=1e-12)
    np.testing.assert_allclose(wrapped(X[:7], X[:5], grid=True), exact(X[:7], X[:5], grid=True), atol=1e-12)
    np.testing.assert_allclose(wrapped.crossings, surf(*np.meshgrid(s_values, t_values, indexing="ij")
                                                       ).reshape(4, 3, 3), atol=1e-12)


def test_gordon_with_analytic_curves_of_a_known_surface():
    def v(s, t):
        return np.stack(np.broadcast_arrays(s, t, np.sin(2 * s) * np.cos(3 * t)), axis=-1)

    s_values, t_values = np.linspace(0, 1, 5), np.linspace(0, 1, 4)
    g = [lambda t, s=s: v(s, t) for s in s_values]
    f = [lambda s, t=t: v(s, t) for t in t_values]
    gordon = gordon_surface(g, s_values, f, t_values)
    assert _interpolation_error(gordon, g, s_values, f, t_values) < 1e-10
    S, T = np.meshgrid(X, X, indexing="ij")
    assert np.max(np.abs(gordon(X, X, grid=True) - v(S, T))) < 2e-2   # and approximates between


def test_incompatible_curves_are_refused_naming_the_first_pair():
    surf = _surface(seed=8)
    s_values, t_values = [0.0, 0.5, 1.0], [0.2, 0.6]
    g, f = _network(surf, s_values, t_values)
    f[1] = BSpline(f[1].t, f[1].c + [0.0, 0.0, 0.01], f[1].k)
    with pytest.raises(DataError, match=r"g\[0\] \(at s = 0\) and f\[1\] \(at t = 0\.6\) do not meet"
                                        r".*0\.01 apart.*eq\. 19.*3 of the 6 pairs fail"):
        gordon_surface(g, s_values, f, t_values)
    # within the tolerance: accepted, and the mismatch is shared
    assert gordon_surface(g, s_values, f, t_values, tol=0.02) is not None


def test_a_mismatch_below_the_tolerance_is_accepted():
    surf = _surface(seed=9)
    g, f = _network(surf, [0.0, 1.0], [0.0, 1.0])
    g[0] = BSpline(g[0].t, g[0].c + 1e-11, g[0].k)
    gordon = gordon_surface(g, [0.0, 1.0], f, [0.0, 1.0])
    assert _interpolation_error(gordon, g, [0.0, 1.0], f, [0.0, 1.0]) < 1e-10


# ---------------------------------------------------------------- the Coons patch


def _line(a, b):
    return BSpline([0, 0, 1, 1], np.array([a, b], dtype=float), 1)


CORNERS = np.array([[[0.0, 0.0, 0.0], [0.2, 1.0, 0.5]], [[1.0, 0.1, -0.3], [1.2, 0.9, 1.0]]])  # [s, t]


def _bilinear(s, t):
    s, t = np.asarray(s)[:, None], np.asarray(t)[:, None]
    P = CORNERS
    return (1 - s) * (1 - t) * P[0, 0] + s * (1 - t) * P[1, 0] + (1 - s) * t * P[0, 1] + s * t * P[1, 1]


def test_coons_patch_of_four_lines_is_the_bilinear_patch():
    P = CORNERS
    patch = coons_patch(_line(P[0, 0], P[0, 1]), _line(P[1, 0], P[1, 1]),
                        _line(P[0, 0], P[1, 0]), _line(P[0, 1], P[1, 1]))
    assert isinstance(patch, BSplineSurface) and patch.degree == (1, 1)
    np.testing.assert_allclose(patch.control_points, P, atol=1e-14)
    rng = np.random.default_rng(0)
    s, t = rng.random(50), rng.random(50)
    np.testing.assert_allclose(patch(s, t), _bilinear(s, t), atol=1e-14)


def test_coons_patch_of_four_lines_as_callables_is_the_bilinear_patch():
    P = CORNERS

    def seg(a, b):
        return lambda x: (1 - x)[:, None] * a + x[:, None] * b

    patch = coons_patch(seg(P[0, 0], P[0, 1]), seg(P[1, 0], P[1, 1]),
                        seg(P[0, 0], P[1, 0]), seg(P[0, 1], P[1, 1]))
    assert isinstance(patch, GordonSurface) and patch.blend_degree == (1, 1)
    rng = np.random.default_rng(1)
    s, t = rng.random(50), rng.random(50)
    np.testing.assert_allclose(patch(s, t), _bilinear(s, t), atol=1e-14)


def test_coons_patch_of_curved_boundaries_interpolates_them():
    rng = np.random.default_rng(2)
    K = uniform_knots(5, 3)
    corners = rng.standard_normal((2, 2, 3))

    def curve(a, b):
        c = np.linspace(a, b, 5) + np.r_[0, 1, 1, 1, 0][:, None] * rng.standard_normal((5, 3))
        return BSpline(K, c, 3)

    g0, g1 = curve(corners[0, 0], corners[0, 1]), curve(corners[1, 0], corners[1, 1])
    f0, f1 = curve(corners[0, 0], corners[1, 0]), curve(corners[0, 1], corners[1, 1])
    patch = coons_patch(g0, g1, f0, f1)
    assert _interpolation_error(patch, [g0, g1], [0, 1], [f0, f1], [0, 1]) < 1e-10
    assert patch.degree == (3, 3) and patch.size == (5, 5)


def test_coons_patch_refuses_corners_that_do_not_agree():
    P = CORNERS
    with pytest.raises(DataError, match=r"g\[1\] \(at s = 1\) and f\[0\] \(at t = 0\) do not meet"):
        coons_patch(_line(P[0, 0], P[0, 1]), _line(P[1, 0] + 0.1, P[1, 1]),
                    _line(P[0, 0], P[1, 0]), _line(P[0, 1], P[1, 1]))


# ---------------------------------------------------------------- bad inputs


def _good():
    surf = _surface(seed=10)
    g, f = _network(surf, [0.0, 0.5, 1.0], [0.0, 1.0])
    return g, [0.0, 0.5, 1.0], f, [0.0, 1.0]


@pytest.mark.parametrize("change, error, match", [
    (lambda a: (a[0], [0.0, 0.6, 0.5], a[2], a[3]), DataError,
     r"s_values must be strictly increasing: s_values\[2\] = 0.5 <= s_values\[1\] = 0.6"),
    (lambda a: (a[0], [0.0, 0.5, 0.5], a[2], a[3]), DataError, "strictly increasing"),
    (lambda a: (a[0], [0.0, 1.0], a[2], a[3]), DataError, r"one parameter per curve of g: shape \(3,\)"),
    (lambda a: (a[0], a[1], a[2], [0.0, 1.5]), DataError, r"t_values must lie in \[0, 1\]"),
    (lambda a: ([], [], a[2], a[3]), DataError, "g holds no curves"),
    (lambda a: (a[0], a[1], a[2][0], a[3]), DataError, "f must be a list of curves"),
    (lambda a: (a[0][:2] + [3.0], a[1], a[2], a[3]), DataError, r"g\[2\] must be a scipy BSpline"),
    (lambda a: (a[0][:2] + [lambda t: np.zeros((len(t), 2))], a[1], a[2], a[3]), DataError,
     r"dimension of g\[0\] \(d = 3\); g\[2\] has d = 2"),
    (lambda a: (a[0][:2] + [lambda t: np.zeros(3)], a[1], a[2], a[3]), DataError,
     r"g\[2\] must map 2 parameters to a \(2, d\) array. Got shape \(3,\)"),
    (lambda a: (a[0][:2] + [lambda t: float(t)], a[1], a[2], a[3]), DataError,
     r"g\[2\] failed when called with a 1-D array of 2 parameters"),
    (lambda a: (a[0][:2] + [lambda t: np.full((len(t), 3), np.nan)], a[1], a[2], a[3]), DataError,
     "non-finite"),
    (lambda a: (a[0][:2] + [BSpline(np.r_[[-1] * 3, [2] * 3], np.zeros((3, 3)), 2)], a[1], a[2], a[3]),
     DataError, r"g\[2\] must be clamped on \[0, 1\]"),
])
def test_bad_inputs_are_refused_with_a_message(change, error, match):
    with pytest.raises(error, match=match):
        gordon_surface(*change(_good()))


@pytest.mark.parametrize("kwargs, match", [
    ({"tol": -1.0}, "'tol' parameter of gordon_surface"),
    ({"tol": "1e-8"}, "'tol' parameter of gordon_surface"),
    ({"blend_degree": 0}, "'blend_degree' parameter of gordon_surface must be an int >= 1"),
])
def test_bad_parameters_are_refused(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        gordon_surface(*_good(), **kwargs)


def test_the_callable_surface_checks_its_parameters():
    g, s, f, t = _good()
    surf = gordon_surface([c.__call__ for c in g], s, f, t)
    with pytest.raises(DataError, match=r"outside \[0, 1\]"):
        surf([0.5, 1.2], 0.3)


# ---------------------------------------------------------------- isocurve constraints


def _rows_oracle(surf, s_values, t_values):
    """The documented row layout of independent=False, built by hand."""
    (U, V), (p, q) = surf.knots, surf.degree
    M, N = surf.size
    rows = []
    for s in s_values:
        b = BSpline.design_matrix([s], U, p).toarray()[0]
        for col in range(N):
            r = np.zeros((M, N))
            r[:, col] = b
            rows.append(r.ravel())
    for t in t_values:
        b = BSpline.design_matrix([t], V, q).toarray()[0]
        for row in range(M):
            r = np.zeros((M, N))
            r[row, :] = b
            rows.append(r.ravel())
    return np.array(rows)


def _curves(surf, s_values, t_values):
    return {"s": [(s, iso_s(surf, s)) for s in s_values], "t": [(t, iso_t(surf, t)) for t in t_values]}


@pytest.mark.parametrize("s_values, t_values", [([0.0, 1.0], [0.0, 0.37]), ([0.5], []), ([], [0.2, 0.9]),
                                                ([0.1, 0.4, 0.9], [0.0, 0.5, 1.0])])
def test_constraints_hold_for_the_true_control_net(s_values, t_values):
    surf = _surface()
    M, N = surf.size
    curves = _curves(surf, s_values, t_values)
    C, d = isocurve_constraints(curves, surf.knots, surf.degree, independent=False)
    np.testing.assert_allclose(C, _rows_oracle(surf, s_values, t_values), atol=1e-15)
    assert C.shape == (len(s_values) * N + len(t_values) * M, M * N) and d.shape == (len(C), 3)
    assert np.max(np.abs(C @ surf.control_points.reshape(M * N, 3) - d)) < 1e-12
    Ci, di = isocurve_constraints(curves, surf.knots, surf.degree)
    # one equation per crossing of an s-curve and a t-curve is redundant, and dropped
    assert len(Ci) == len(C) - len(s_values) * len(t_values) == np.linalg.matrix_rank(C)
    assert np.linalg.matrix_rank(Ci) == len(Ci)
    assert np.max(np.abs(Ci @ surf.control_points.reshape(M * N, 3) - di)) < 1e-12


def _noisy_samples(surf, n=1500, seed=0):
    rng = np.random.default_rng(seed)
    s, t = rng.random(n), rng.random(n)
    (U, V), (p, q) = surf.knots, surf.degree
    A = np.einsum("na,nb->nab", BSpline.design_matrix(s, U, p).toarray(),
                  BSpline.design_matrix(t, V, q).toarray()).reshape(n, -1)
    return A, surf(s, t) + 0.01 * rng.standard_normal((n, 3))


def _curve_error(P, surf, curves):
    fitted = BSplineSurface(P.reshape(surf.control_points.shape), surf.knots, surf.degree)
    errs = [np.max(np.abs(fitted(s, X) - c(X))) for s, c in curves.get("s", [])]
    errs += [np.max(np.abs(fitted(X, t) - c(X))) for t, c in curves.get("t", [])]
    return max(errs)


def test_constrained_least_squares_meets_the_curves_kkt():
    surf = _surface(seed=11)
    curves = _curves(surf, [0.0, 1.0], [0.0, 0.4])              # two boundaries and two more
    C, d = isocurve_constraints(curves, surf.knots, surf.degree)
    A, Y = _noisy_samples(surf)
    k, n = C.shape
    K = np.block([[A.T @ A, C.T], [C, np.zeros((k, k))]])
    P = np.linalg.solve(K, np.vstack([A.T @ Y, d]))[:n]
    assert _curve_error(P, surf, curves) < 1e-10
    free = np.linalg.lstsq(A, Y, rcond=None)[0]
    rms = [np.sqrt(np.mean((A @ Q - Y) ** 2)) for Q in (P, free)]
    assert rms[0] < 1.05 * rms[1]                                # the data are fitted as well
    assert _curve_error(free, surf, curves) > 1e-4               # which the free fit does not do


def test_constrained_least_squares_meets_the_curves_null_space_solver():
    surf = _surface(seed=12)
    curves = _curves(surf, [0.0, 0.5, 1.0], [0.0, 1.0])
    C, d = isocurve_constraints(curves, surf.knots, surf.degree, independent=False)
    A, Y = _noisy_samples(surf, seed=1)
    solution = solve_lstsq(MatrixSystem(A, Y), C=C, d=d)        # dependent rows are accepted there
    assert _curve_error(solution.coefficients, surf, curves) < 1e-10


def test_a_curve_on_fewer_knots_or_of_lower_degree_is_moved_into_the_space():
    surf = _surface(M=7, N=6, p=3, q=2, seed=13)                 # V: uniform, interior 0.25, 0.5, 0.75
    rng = np.random.default_rng(13)
    coarse = BSpline(uniform_knots(4, 2), rng.standard_normal((4, 3)), 2)     # interior 0.5 only
    line = BSpline([0, 0, 1, 1], rng.standard_normal((2, 3)), 1)             # degree 1, no knots
    curves = {"s": [(0.0, coarse), (1.0, line)]}
    C, d = isocurve_constraints(curves, surf.knots, surf.degree)
    A, Y = _noisy_samples(surf, seed=2)
    k = len(C)
    K = np.block([[A.T @ A, C.T], [C, np.zeros((k, k))]])
    P = np.linalg.solve(K, np.vstack([A.T @ Y, d]))[: A.shape[1]]
    assert _curve_error(P, surf, curves) < 1e-10


def test_curves_outside_the_space_are_refused_with_the_reason():
    surf = _surface(M=7, N=6, p=3, q=2)
    knots, degree = surf.knots, surf.degree
    cubic = BSpline(uniform_knots(4, 3), np.zeros((4, 3)), 3)
    with pytest.raises(DataError, match=r"curves\['s'\]\[0\] is not in the surface's spline space along t"
                                        r".*degree 3 is higher than the surface's degree 2"):
        isocurve_constraints({"s": [(0.5, cubic)]}, knots, degree)
    off = BSpline(np.r_[[0] * 3, 0.3, [1] * 3], np.zeros((4, 3)), 2)
    with pytest.raises(DataError, match=r"not a subset of the surface's knots: missing 0.3.*knot insertion"):
        isocurve_constraints({"s": [(0.5, off)]}, knots, degree)
    line = BSpline(np.r_[[0] * 2, 0.5, [1] * 2], np.zeros((3, 3)), 1)        # 0.5 needs multiplicity 2
    with pytest.raises(DataError, match=r"once raised to degree 2.*0.5 \(needs multiplicity 2, has 1\)"):
        isocurve_constraints({"s": [(0.5, line)]}, knots, degree)
    with pytest.raises(DataError, match=r"must be a B-spline.*fit_curve\(points, size=6, degree=2"):
        isocurve_constraints({"s": [(0.5, lambda t: np.zeros((len(t), 3)))]}, knots, degree)


def test_curves_that_do_not_meet_are_refused_naming_the_pair():
    surf = _surface(seed=14)
    curves = _curves(surf, [0.0, 1.0], [0.3])
    curves["t"][0] = (0.3, iso_t(surf, 0.31))
    with pytest.raises(DataError, match=r"curves\['s'\]\[0\] \(at s = 0\) and curves\['t'\]\[0\] "
                                        r"\(at t = 0.3\) do not meet"):
        isocurve_constraints(curves, surf.knots, surf.degree)


def test_too_many_inconsistent_curves_are_refused():
    rng = np.random.default_rng(15)
    knots = (uniform_knots(4, 3), uniform_knots(4, 3))           # Bezier: 4 rows carry 4 s-curves
    curves = {"s": [(s, BSpline(knots[1], rng.standard_normal((4, 3)), 3)) for s in (0, .2, .5, .7, 1)]}
    with pytest.raises(DataError, match="over-determine the control net inconsistently"):
        isocurve_constraints(curves, knots, 3)
    surf = BSplineSurface(rng.standard_normal((4, 4, 3)), knots, 3)   # five curves of one surface: fine
    C, d = isocurve_constraints(_curves(surf, [0, .2, .5, .7, 1], []), knots, 3)
    assert C.shape == (16, 16)


@pytest.mark.parametrize("curves, error, match", [
    ({}, DataError, "holds no curves"),
    ({"u": []}, ParameterError, "keys 's' and/or 't'"),
    ([], ParameterError, "must be a dict"),
    ({"s": [0.5]}, DataError, r"list of pairs \(parameter, curve\)"),
    ({"s": [(1.5, None)]}, DataError, r"outside the surface's parameters \[0, 1\]"),
    ({"s": [("a", None)]}, DataError, "must start with its parameter"),
])
def test_bad_constraint_inputs(curves, error, match):
    surf = _surface()
    with pytest.raises(error, match=match):
        isocurve_constraints(curves, surf.knots, surf.degree)


def test_repeated_parameters_and_mixed_dimensions_are_refused():
    surf = _surface()
    c = iso_s(surf, 0.5)
    with pytest.raises(DataError, match=r"curves\['s'\]\[1\] is at s = 0.5, where another curve"):
        isocurve_constraints({"s": [(0.5, c), (0.5, c)]}, surf.knots, surf.degree)
    flat = BSpline(c.t, c.c[:, :2], c.k)
    with pytest.raises(DataError, match="same dimension"):
        isocurve_constraints({"s": [(0.5, c), (0.7, flat)]}, surf.knots, surf.degree)
    with pytest.raises(ParameterError, match="pair \\(U, V\\)"):
        isocurve_constraints({"s": [(0.5, c)]}, surf.knots[0], surf.degree)


def test_the_constraints_go_through_fn_fit_on_the_tensor_path():
    from funcnets import bases
    from funcnets.learn.constraints import CoefficientConstraints
    from funcnets.surface.api import surface_network

    surf = _surface(M=7, N=6, p=3, q=3, seed=16)
    (U, V), (M, N) = surf.knots, surf.size
    curves = _curves(surf, [0.0, 1.0], [0.0])
    C, d = isocurve_constraints(curves, surf.knots, surf.degree)
    names = [f"P_{a}_{b}" for a in range(M) for b in range(N)]            # row-major = column a*N + b
    rng = np.random.default_rng(16)
    s, t = rng.random(2000), rng.random(2000)
    data = {"s": s, "t": t, "P": surf(s, t) + 0.01 * rng.standard_normal((2000, 3))}
    family = {"f": bases.BSpline(M, degree=3, knots=U, domain=(0.0, 1.0)),
              "f*": bases.BSpline(N, degree=3, knots=V, domain=(0.0, 1.0))}
    held = fn.fit(surface_network(M, N), data, bases=family,
                  constraints=CoefficientConstraints(C, d, constants=names))
    free = fn.fit(surface_network(M, N), data, bases=family)
    assert held.diagnostics["solver"].startswith("tensor")
    assert _curve_error(held.coefficients("P"), surf, curves) < 1e-10
    rms = [f.training_errors["P"]["rmse"] for f in (held, free)]
    assert rms[0] < 1.05 * rms[1]
