"""NURBS: rational surfaces and curves, their evaluation (oracle: geomdl) and their fits (oracle: the shapes)."""

import numpy as np
import pytest

import funcnets as fn
from funcnets.surface import BSplineSurface, NURBSCurve, NURBSSurface, as_rational
from funcnets.surface.export import read_stl
from funcnets.surface.knots import uniform_knots


def _geomdl():
    """geomdl's NURBS module (the evaluation oracle); its tests skip without it, the others run."""
    return pytest.importorskip("geomdl.NURBS")

R = np.sqrt(0.5)


def _random_surface(rng, M=5, N=4, p=3, q=2):
    return NURBSSurface(rng.normal(size=(M, N, 3)), rng.uniform(0.3, 3.0, (M, N)),
                        (uniform_knots(M, p), uniform_knots(N, q)), (p, q))


def _geomdl_surface(surf):
    (M, N), (p, q) = surf.size, surf.degree
    g = _geomdl().Surface()
    g.degree_u, g.degree_v = p, q
    w = surf.weights
    Pw = np.concatenate([surf.control_points * w[..., None], w[..., None]], axis=-1)
    g.set_ctrlpts(Pw.reshape(-1, 4).tolist(), M, N)  # geomdl takes weighted points (w x, w y, w z, w)
    g.knotvector_u, g.knotvector_v = surf.knots[0].tolist(), surf.knots[1].tolist()
    return g


# ---------------------------------------------------------------------- evaluation
def test_surface_points_and_derivatives_match_geomdl():
    rng = np.random.default_rng(3)
    surf = _random_surface(rng)
    g = _geomdl_surface(surf)
    uv = rng.random((25, 2))
    ours = surf(uv[:, 0], uv[:, 1])
    theirs = np.array(g.evaluate_list(uv.tolist()))
    np.testing.assert_allclose(ours, theirs, atol=1e-12)
    partial = surf.partials(uv[:, 0], uv[:, 1], 2, 1)
    for k, (s, t) in enumerate(uv):
        d = g.derivatives(s, t, order=2)  # d[a][b] = d^(a+b) S / du^a dv^b
        for a in range(3):
            for b in range(2):
                np.testing.assert_allclose(partial[a][b][k], d[a][b], atol=1e-9 * (1 + np.abs(d[a][b]).max()))


def test_grid_evaluation_is_the_scattered_one_and_normals_are_unit_and_normal():
    rng = np.random.default_rng(4)
    surf = _random_surface(rng)
    s, t = np.linspace(0, 1, 7), np.linspace(0, 1, 5)
    S, T = np.meshgrid(s, t, indexing="ij")
    np.testing.assert_allclose(surf(s, t, grid=True).reshape(-1, 3), surf(S.ravel(), T.ravel()), atol=1e-13)
    n = surf.normals(S.ravel(), T.ravel())
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    for der in (surf.derivative(1, 0), surf.derivative(0, 1)):
        assert np.max(np.abs(np.sum(n * der(S.ravel(), T.ravel()), axis=1))) < 1e-10


def test_curve_matches_geomdl_with_derivatives():
    rng = np.random.default_rng(5)
    P, w = rng.normal(size=(6, 3)), rng.uniform(0.3, 3.0, 6)
    curve = NURBSCurve(P, w, uniform_knots(6, 3), 3)
    g = _geomdl().Curve()
    g.degree = 3
    g.ctrlptsw = np.c_[P * w[:, None], w].tolist()  # weighted points (w x, w y, w z, w)
    g.knotvector = uniform_knots(6, 3).tolist()
    s = rng.random(20)
    C, d1, d2 = curve.derivatives(s, 2)
    for k, sk in enumerate(s):
        ref = g.derivatives(sk, order=2)
        np.testing.assert_allclose(C[k], ref[0], atol=1e-12)
        np.testing.assert_allclose(d1[k], ref[1], atol=1e-9 * (1 + np.abs(ref[1]).max()))
        np.testing.assert_allclose(d2[k], ref[2], atol=1e-8 * (1 + np.abs(ref[2]).max()))


def test_as_rational_is_the_same_surface_and_equal_to_it():
    rng = np.random.default_rng(6)
    plain = BSplineSurface(rng.normal(size=(5, 5, 3)), (uniform_knots(5, 3), uniform_knots(5, 3)), 3)
    rational = as_rational(plain)
    uv = rng.random((30, 2))
    np.testing.assert_allclose(rational(uv[:, 0], uv[:, 1]), plain(uv[:, 0], uv[:, 1]), atol=1e-13)
    np.testing.assert_allclose(rational.derivative(1, 1)(uv[:, 0], uv[:, 1]),
                               plain.derivative(1, 1)(uv[:, 0], uv[:, 1]), atol=1e-10)
    assert rational == plain and plain == rational
    other = NURBSSurface(plain.control_points, np.where(np.eye(5) > 0, 2.0, 1.0), plain.knots, 3)
    assert other != plain


# ---------------------------------------------------------------------- files
def test_json_round_trip_is_exact():
    rng = np.random.default_rng(7)
    surf = _random_surface(rng)
    back = NURBSSurface.from_json(surf.to_json())
    assert back == surf and np.array_equal(back.weights, surf.weights)
    curve = fn.surface.fit_curve(_arc(20), size=3, degree=2, rational=True)
    again = NURBSCurve.from_json(curve.to_json())
    assert again == curve and again.metadata == curve.metadata


def test_3dm_keeps_knots_weights_and_control_points(tmp_path):
    rhino3dm = pytest.importorskip("rhino3dm")
    rng = np.random.default_rng(8)
    surf = _random_surface(rng)
    surf.to_3dm(tmp_path / "s.3dm")
    nurbs = rhino3dm.File3dm.Read(str(tmp_path / "s.3dm")).Objects[0].Geometry
    if not isinstance(nurbs, rhino3dm.NurbsSurface):
        nurbs = nurbs.Faces[0].UnderlyingSurface().ToNurbsSurface()
    assert nurbs.IsRational
    (M, N), (p, q) = surf.size, surf.degree
    assert (nurbs.Points.CountU, nurbs.Points.CountV, nurbs.OrderU, nurbs.OrderV) == (M, N, p + 1, q + 1)
    assert [nurbs.KnotsU[k] for k in range(len(nurbs.KnotsU))] == surf.knots[0][1:-1].tolist()
    assert [nurbs.KnotsV[k] for k in range(len(nurbs.KnotsV))] == surf.knots[1][1:-1].tolist()
    W = np.array([[nurbs.Points[i, j].W for j in range(N)] for i in range(M)])
    P = np.array([[[c.X, c.Y, c.Z] for c in (nurbs.Points.GetPoint(i, j) for j in range(N))] for i in range(M)])
    np.testing.assert_array_equal(W, surf.weights)
    homogeneous = np.array([[[nurbs.Points[i, j].X, nurbs.Points[i, j].Y, nurbs.Points[i, j].Z]
                             for j in range(N)] for i in range(M)])
    np.testing.assert_array_equal(homogeneous, surf.control_points * surf.weights[..., None])  # as written
    np.testing.assert_allclose(P, surf.control_points, rtol=1e-15, atol=1e-15)  # x = (w x) / w: one rounding
    point = nurbs.PointAt(0.3, 0.6)
    np.testing.assert_allclose([point.X, point.Y, point.Z], surf([0.3], [0.6])[0], atol=1e-12)


def test_meshes_of_a_fitted_sphere_lie_on_the_sphere(tmp_path):
    surf = fn.surface.fit_surface(_sphere_grid(9), size=3, degree=2, rational=True)
    surf.to_stl(tmp_path / "s.stl", resolution=9)
    surf.to_obj(tmp_path / "s.obj", resolution=5)
    triangles = read_stl(tmp_path / "s.stl").reshape(-1, 3)
    assert np.max(np.abs(np.linalg.norm(triangles, axis=1) - 1)) < 1e-6  # float32 vertices
    lines = (tmp_path / "s.obj").read_text().splitlines()
    vertices = np.array([line.split()[1:] for line in lines if line.startswith("v ")], dtype=float)
    assert len(vertices) == 25 and np.max(np.abs(np.linalg.norm(vertices, axis=1) - 1)) < 1e-10


# ---------------------------------------------------------------------- exact shapes
def _arc(n, start=0.0, stop=np.pi / 2):
    theta = np.linspace(start, stop, n)
    return np.c_[np.cos(theta), np.sin(theta)]


def _sphere_grid(n):
    a = np.linspace(0, np.pi / 2, n)
    th, ph = np.meshgrid(a, a, indexing="ij")
    return np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1)


def _torus(th, ph, a=2.0, b=0.7):
    return np.stack([(a + b * np.cos(th)) * np.cos(ph), (a + b * np.cos(th)) * np.sin(ph), b * np.sin(th)], -1)


def _dense(surf, n=4000):
    uv = np.random.default_rng(0).random((n, 2))
    return surf(uv[:, 0], uv[:, 1])


def test_quarter_circle_is_recovered_exactly():
    curve = fn.surface.fit_curve(_arc(30), size=3, degree=2, rational=True)
    r = np.hypot(*curve(np.linspace(0, 1, 1000)).T)
    assert np.max(np.abs(r - 1)) <= 1e-10
    np.testing.assert_allclose(curve.weights / curve.weights[0], [1, R, 1], atol=1e-9)
    assert curve.metadata["max_error"] <= 1e-10
    assert curve.metadata["parameterization"].startswith("chord+orthogonal(")
    polynomial = fn.surface.fit_curve(_arc(30), size=3, degree=2)
    assert polynomial.metadata["max_error"] > 1e-3  # what the weights buy


def test_quarter_cylinder_grid_is_recovered_exactly():
    th, z = np.meshgrid(np.linspace(0, np.pi / 2, 10), np.linspace(0, 3, 6), indexing="ij")
    grid = np.stack([2 * np.cos(th), 2 * np.sin(th), z], axis=-1)
    surf = fn.surface.fit_surface(grid, size=3, degree=2, rational=True)
    X = _dense(surf)
    assert np.max(np.abs(np.hypot(X[:, 0], X[:, 1]) - 2)) <= 1e-10
    assert X[:, 2].min() < 0.01 and X[:, 2].max() > 2.99  # the patch spans the data's heights
    assert surf.metadata["max_error"] <= 1e-10 and surf.metadata["rational"] is True


def test_sphere_octant_grid_is_recovered_exactly():
    surf = fn.surface.fit_surface(_sphere_grid(12), size=3, degree=2, rational=True)
    assert isinstance(surf, NURBSSurface)
    assert np.max(np.abs(np.linalg.norm(_dense(surf), axis=1) - 1)) <= 1e-10
    assert surf.metadata["max_error"] <= 1e-10


def test_torus_patch_grid_is_recovered_exactly():
    a = np.linspace(0, np.pi / 2, 10)
    surf = fn.surface.fit_surface(_torus(*np.meshgrid(a, a, indexing="ij")), size=3, degree=2, rational=True)
    X = _dense(surf)
    tube = np.hypot(np.hypot(X[:, 0], X[:, 1]) - 2.0, X[:, 2])
    assert np.max(np.abs(tube - 0.7)) <= 1e-10
    np.testing.assert_allclose(surf.weights / surf.weights[0, 0], np.outer([1, R, 1], [1, R, 1]), atol=1e-8)


def _scattered_exact(make, size, degree, seed=1, n=150):
    """A fit of ``n`` exact points at random angles inside the patch (none on its rim), the angles as parameters."""
    u = np.random.default_rng(seed).random((n, 2))
    X = make(u[:, 0] * np.pi / 2, u[:, 1] * np.pi / 2)
    return X, fn.surface.fit_surface(X, params=(u[:, 0], u[:, 1]), size=size, degree=degree, rational=True)


def test_scattered_quarter_cylinder_is_recovered_exactly():
    """No point holds the rim: the parameters move beyond [0, 1] and the patch is stretched over them.

    Oracle: the distance from the true cylinder (radius 2) of the surface at the data's final
    parameters, and of the whole patch (it must still be the cylinder beyond the data).
    """
    def cylinder(a, b):
        return np.c_[2 * np.cos(a), 2 * np.sin(a), 3 * b / (np.pi / 2)]

    X, surf = _scattered_exact(cylinder, (3, 2), (2, 1))
    s, t = surf.parameters
    assert np.all((s >= 0) & (s <= 1) & (t >= 0) & (t <= 1))
    on = surf(s, t)
    assert np.max(np.abs(np.hypot(on[:, 0], on[:, 1]) - 2.0)) <= 1e-10
    assert np.max(np.linalg.norm(on - X, axis=1)) <= 1e-10
    whole = _dense(surf)
    assert np.max(np.abs(np.hypot(whole[:, 0], whole[:, 1]) - 2.0)) <= 1e-10


def test_scattered_torus_patch_is_recovered_exactly():
    """The family of torus patches that fit is curved: without the geodesic acceleration this sample
    crept to 2.6e-10 in 300 steps (docs/nurbs.md).

    Oracle: the distance from the true torus (radii 2 and 0.7) at the data's final parameters.
    """
    X, surf = _scattered_exact(_torus, 3, 2, seed=3)
    on = surf(*surf.parameters)
    assert np.max(np.abs(np.hypot(np.hypot(on[:, 0], on[:, 1]) - 2.0, on[:, 2]) - 0.7)) <= 1e-10
    assert np.max(np.linalg.norm(on - X, axis=1)) <= 1e-10
    u = np.random.default_rng(3).random((150, 2))
    polynomial = fn.surface.fit_surface(X, params=(u[:, 0], u[:, 1]), size=3, degree=2)
    assert polynomial.metadata["max_error"] > 1e-3


def test_stretch_keeps_the_surface_and_covers_the_parameters():
    """Oracle: the NURBS before the stretch, evaluated beyond [0, 1] (its end pieces continued)."""
    from funcnets.surface import rational_refine

    rng = np.random.default_rng(4)
    knots = [np.r_[0, 0, 0, 0.4, 1, 1, 1.0], np.r_[0, 0, 1, 1.0]]
    P, w = rng.normal(size=(8, 3)), rng.uniform(0.8, 1.2, 8)
    u = np.c_[rng.uniform(-0.05, 1.03, 50), rng.uniform(0.1, 0.9, 50)]
    rows = rational_refine.tensor_basis(knots, (2, 1))
    before = (rows(u)[0] * w) @ P / (rows(u)[0] @ w)[:, None]
    u2, P2, w2, knots2, clipped = rational_refine.stretch(u, P, w, knots, (2, 1))
    assert not clipped and u2[:, 0].min() == 0.0 and u2[:, 0].max() == 1.0 and np.array_equal(u2[:, 1], u[:, 1])
    np.testing.assert_array_equal(knots2[1], knots[1])  # the direction inside [0, 1] is left alone
    B = rational_refine.tensor_basis(knots2, (2, 1))(u2)[0]
    np.testing.assert_allclose((B * w2) @ P2 / (B @ w2)[:, None], before, atol=1e-12)
    surf = NURBSSurface(P2.reshape(4, 2, 3), w2.reshape(4, 2), tuple(knots2), (2, 1))
    np.testing.assert_allclose(surf(u2[:, 0], u2[:, 1]), before, atol=1e-12)


def test_stretch_clips_where_the_continued_denominator_would_vanish():
    """A line with weights 1 and 0.1: its denominator (1 - u) + 0.1 u is negative at u = 1.5."""
    from funcnets.surface import rational_refine

    knots, P, w = [np.r_[0, 0, 1, 1.0]], np.array([[0.0], [1.0]]), np.array([1.0, 0.1])
    u, P2, w2, knots2, clipped = rational_refine.stretch(np.array([[0.2], [1.5]]), P, w, knots, (1,))
    assert clipped and u.ravel().tolist() == [0.2, 1.0]
    np.testing.assert_array_equal(knots2[0], knots[0])
    np.testing.assert_array_equal(P2, P)
    np.testing.assert_allclose(w2, w)


def test_point_weights_set_outliers_aside():
    X = _arc(25)
    X[7] += [0.3, -0.2]
    w = np.ones(25)
    w[7] = 0.0
    curve = fn.surface.fit_curve(X, size=3, degree=2, rational=True, weights=w)
    assert np.max(np.abs(np.hypot(*curve(np.linspace(0, 1, 300)).T) - 1)) <= 1e-9
    unweighted = fn.surface.fit_curve(X, size=3, degree=2, rational=True)
    assert np.max(np.abs(np.hypot(*unweighted(np.linspace(0, 1, 300)).T) - 1)) > 1e-3


def test_iterations_zero_keeps_the_parameters_and_the_weights_still_help():
    grid = _sphere_grid(10)
    fixed = fn.surface.fit_surface(grid, size=3, degree=2, rational=True, iterations=0)
    assert fixed.metadata["parameterization"] == "chord"
    s, t = fixed.parameters
    a = np.linspace(0, 1, 10)
    np.testing.assert_allclose(np.unique(s), fn.surface.parameterize.grid_parameters(grid, "chord")[0])
    polynomial = fn.surface.fit_surface(grid, size=3, degree=2)
    assert fixed.metadata["rms_error"] < polynomial.metadata["rms_error"]
    assert a.shape == (10,)


def test_the_linear_stage_is_the_engine_fit_of_the_rational_model():
    """Stage 1 alone: fn.fit on the simplified rational network, solved exactly where the data allow."""
    from funcnets.surface.rational import linear_rational, rational_curve_network

    # points of the arc at the parameters of its standard NURBS: the homogeneous system is exact
    arc = NURBSCurve([[1, 0], [1, 1], [0, 1]], [1, R, 1], [0, 0, 0, 1, 1, 1], 2)
    s = np.linspace(0, 1, 15)
    X = arc(s)
    family = fn.bases.BSpline(3, degree=2, knots=np.r_[0, 0, 0, 1, 1, 1.0], domain=(0.0, 1.0))
    w, N = linear_rational(rational_curve_network(3, 2), {"s": s, "x_1": X[:, 0], "x_2": X[:, 1]},
                           {"f": family}, 3)
    np.testing.assert_allclose(w / w[0], [1, R, 1], atol=1e-12)
    np.testing.assert_allclose(N / w[:, None], arc.control_points, atol=1e-12)
    assert abs(w.sum() - 3) < 1e-12  # the gauge


def test_noisy_samples_rational_beats_polynomial_of_the_same_size():
    rng = np.random.default_rng(2)
    X = _arc(60) + rng.normal(scale=1e-3, size=(60, 2))
    rational = fn.surface.fit_curve(X, size=4, degree=2, rational=True)
    polynomial = fn.surface.fit_curve(X, size=4, degree=2)
    assert rational.metadata["rms_error"] < polynomial.metadata["rms_error"]
    assert rational.metadata["rms_error"] < 2e-3  # about the noise


def test_rational_model_equation_is_stated_by_the_network():
    net = fn.models.rational_surface(2, 1, 3)
    assert net.output_names == ("r_1", "r_2", "r_3")
    simplified = fn.simplify(net)
    assert simplified.network.constants[:6] == ("w_0_0", "w_0_1", "w_1_0", "w_1_1", "w_2_0", "w_2_1")


def test_rich_display_names_the_class_and_the_weights():
    surf = fn.surface.fit_surface(_sphere_grid(8), size=3, degree=2, rational=True)
    bundle = surf._repr_mimebundle_()
    assert len(bundle["image/png"]) > 1000  # a picture
    html = bundle["text/html"]
    assert "<caption>NURBSSurface</caption>" in html and "<th>weights</th>" in html


def test_noisy_cylinder_comes_down_to_the_noise_below_the_polynomial_fit():
    """A start off the Moebius gauge (a Bezier direction) must not stall stage 3."""
    rng = np.random.default_rng(0)
    th, z = np.meshgrid(np.linspace(0, np.pi / 2, 20), np.linspace(0, 3, 6), indexing="ij")
    grid = np.stack([2 * np.cos(th), 2 * np.sin(th), z], axis=-1) + rng.normal(scale=1e-3, size=(20, 6, 3))
    rational = fn.surface.fit_surface(grid, size=(4, 3), degree=2, rational=True)
    polynomial = fn.surface.fit_surface(grid, size=(4, 3), degree=2)
    X = grid.reshape(-1, 3)
    s, t = (a.ravel() for a in np.meshgrid(*polynomial.parameters, indexing="ij"))
    s, t = fn.surface.parameterize.foot_points(polynomial, X, s, t, iterations=20)
    poly_rms = np.sqrt(np.mean(np.sum((polynomial(s, t) - X) ** 2, axis=1)))
    assert rational.metadata["rms_error"] < 1.5e-3 < poly_rms


# ---------------------------------------------------------------------- the fast path
def _torus_problem(constraints=None):
    """Noisy weighted torus points, the simplified rational network's checked problem and its family."""
    from funcnets.learn.solvers.problem import check_problem
    from funcnets.surface.rational import rational_network

    rng = np.random.default_rng(3)
    uv = rng.random((300, 2))
    X = _torus(uv[:, 0] * np.pi / 2, uv[:, 1] * np.pi / 2) + rng.normal(scale=1e-3, size=(300, 3))
    pw = rng.uniform(0.5, 2.0, 300)
    U, V = np.r_[0, 0, 0, 0.5, 1, 1, 1.0], np.r_[0, 0, 0, 1, 1, 1.0]
    family = {"f": fn.bases.BSpline(4, degree=2, knots=U, domain=(0.0, 1.0)),
              "f*": fn.bases.BSpline(3, degree=2, knots=V, domain=(0.0, 1.0))}
    net = rational_network(4, 3, 3)
    gauge = " + ".join(c for c in net.network.constants if c.startswith("w_")) + " - 12"
    data = {"s": uv[:, 0], "t": uv[:, 1], **{f"x_{k + 1}": X[:, k] for k in range(3)},
            **{f"r_{k}": np.zeros(300) for k in (1, 2, 3)}}
    problem = check_problem(net, data, family, constraints=constraints or [gauge], weights=pw)
    return net, problem, (uv, X, pw, U, V)


def test_the_homogeneous_learner_is_the_general_least_squares():
    """fn.fit on the rational network goes to homogeneous_tensor; oracle: the general least squares on its rows."""
    from funcnets.learn.solvers.learners import GeneralLeastSquares
    from funcnets.learn.solvers.registry import learner_for

    net, problem, _ = _torus_problem()
    assert learner_for(problem).name == "homogeneous_tensor"
    fitted = fn.fit(net, dict(problem.data), bases=problem.bases, constraints=list(problem.constraints),
                    weights=problem.weights)
    assert fitted.diagnostics["solver"] == "homogeneous-tensor"
    _, oracle_problem, _ = _torus_problem()
    oracle = GeneralLeastSquares().fit(oracle_problem)  # the assembled n d x K (d + 1) rows, by QR
    names = net.network.constants
    got = np.array([float(fitted.coefficients(c)) for c in names])
    want = np.array([float(oracle.coefficients(c)) for c in names])
    np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-9)
    assert abs(got[:12].sum() - 12) < 1e-9  # the gauge
    for k in (1, 2, 3):  # the errors at the data, as the general learner reports them
        for key, value in oracle.training_errors[f"r_{k}"].items():
            assert abs(fitted.training_errors[f"r_{k}"][key] - value) < 1e-9


@pytest.mark.parametrize("shape", [(4, 3), (6, 5)])
def test_the_normal_matrices_of_the_homogeneous_fit_are_the_weighted_products(shape):
    """Both ways of forming them (one dense product for a small net, the scattered path for a larger one).

    Oracle: ``B^T diag(f) B`` from scipy's design matrices, written out.
    """
    from scipy.interpolate import BSpline

    from funcnets.bases.bspline_kernels import SplineRows
    from funcnets.learn.tensor._homogeneous import DENSE, _grams

    rng = np.random.default_rng(8)
    n, (M, N) = 400, shape
    s, t = rng.random(n), rng.random(n)
    U, V = uniform_knots(M, 2), uniform_knots(N, 2)
    F = rng.uniform(0.0, 2.0, (n, 3))
    Bs, Bt = (BSpline.design_matrix(x, k, 2).toarray() for x, k in ((s, U), (t, V)))
    B = (Bs[:, :, None] * Bt[:, None, :]).reshape(n, -1)
    assert (M * N <= DENSE) == (shape == (4, 3))
    for design in ((Bs, Bt), (SplineRows(s, U, 2), SplineRows(t, V, 2))):
        for G, f in zip(_grams(*design, F), F.T):
            np.testing.assert_allclose(G, B.T @ (f[:, None] * B), rtol=1e-12, atol=1e-12)


def test_what_the_homogeneous_learner_does_not_take_goes_to_the_general_learner():
    from funcnets.learn.solvers.problem import check_problem
    from funcnets.learn.solvers.registry import learner_for

    net, problem, _ = _torus_problem()
    names = [c for c in net.network.constants if c.startswith("w_")]
    two = [" + ".join(names) + " - 12", "w_0_0 - 1"]  # a second constraint: not the scale gauge alone
    assert learner_for(_torus_problem(two)[1]).name == "general_least_squares"
    on_numerators = ["N1_0_0 + " + " + ".join(names) + " - 12"]  # a constraint that is not on the weights
    assert learner_for(_torus_problem(on_numerators)[1]).name == "general_least_squares"
    no_scale = [" + ".join(names)]  # sum w = 0 fixes no scale
    assert learner_for(_torus_problem(no_scale)[1]).name == "general_least_squares"
    observed = dict(problem.data, r_1=np.ones(len(problem.data["s"])))  # not homogeneous
    nonzero = check_problem(net, observed, problem.bases, constraints=list(problem.constraints))
    assert learner_for(nonzero).name == "general_least_squares"
    penalized = check_problem(net, dict(problem.data), problem.bases, constraints=list(problem.constraints),
                              penalty=0.1)
    assert learner_for(penalized).name == "general_least_squares"
    assert learner_for(check_problem(fn.models.rational_surface(1, 1, 2), None, problem.bases,
                                     streamed=True)).name == "general_least_squares"  # no gauge


def test_the_indexed_structure_is_the_written_out_one():
    """The x_k W - N_k blocks read from the indexed sums, against those read from the linearized terms."""
    from funcnets.learn.form.linear_form import LinearForm
    from funcnets.learn.solvers.problem import check_problem
    from funcnets.learn.tensor._homogeneous import find_indexed, from_outputs
    from funcnets.surface.rational import rational_network

    spec = check_problem(rational_network(4, 3, 2), None, None, streamed=True).spec  # the simplified model
    indexed = find_indexed(spec)
    written = from_outputs(spec, LinearForm(spec).outputs)
    assert indexed is not None and written is not None
    assert (indexed.inputs, indexed.families, indexed.shape, indexed.coordinates) == (
        written.inputs, written.families, written.shape, written.coordinates) == (("s", "t"), ("f", "f*"), (4, 3),
                                                                                  ("x_1", "x_2"))
    np.testing.assert_array_equal(indexed.weights, written.weights)
    np.testing.assert_array_equal(indexed.numerators, written.numerators)
    names = np.array(spec.constants)
    assert names[indexed.weights[:2]].tolist() == ["w_0_0", "w_0_1"]
    assert names[indexed.numerators[1, 3]] == "N2_1_0"
    polynomial = check_problem(fn.models.tensor_product_surface(2, 2), None, None, streamed=True).spec
    assert find_indexed(polynomial) is None


def test_the_fits_run_stage_one_through_the_registry(monkeypatch):
    """fit_surface and fit_curve (rational) ask learner_for once per size and run the chosen learner's solve."""
    from funcnets.learn.solvers import homogeneous
    from funcnets.surface import rational

    calls, chosen = [], []
    solve = homogeneous.HomogeneousTensor.solve
    choose = rational.learner_for
    monkeypatch.setattr(homogeneous.HomogeneousTensor, "solve",
                        staticmethod(lambda *a, **k: calls.append(1) or solve(*a, **k)))
    monkeypatch.setattr(rational, "learner_for", lambda p: chosen.append(choose(p).name) or choose(p))
    rational.linear_stage.cache_clear()
    for _ in range(2):
        fn.surface.fit_surface(_sphere_grid(8), size=3, degree=2, rational=True)
        fn.surface.fit_curve(_arc(30), size=3, degree=2, rational=True)
    rational.linear_stage.cache_clear()  # the other tests' stages are made by the real learner_for
    assert chosen == ["homogeneous_tensor"] * 2 and len(calls) == 4


def test_the_tensor_homogeneous_fit_is_the_engine_fit():
    """homogeneous_fit on design matrices is fn.fit's answer (the general least squares' to rounding)."""
    from funcnets.surface.rational import homogeneous_fit
    from scipy.interpolate import BSpline

    net, problem, (uv, X, pw, U, V) = _torus_problem()
    fitted = fn.fit(net, dict(problem.data), bases=problem.bases, constraints=list(problem.constraints),
                    weights=pw)
    w_engine = np.array([float(fitted.coefficients(c)) for c in net.network.constants[:12]])
    w, N = homogeneous_fit(BSpline.design_matrix(uv[:, 0], U, 2), BSpline.design_matrix(uv[:, 1], V, 2), X, pw)
    np.testing.assert_allclose(w, w_engine, rtol=1e-7)
    assert N.shape == (12, 3) and abs(w.sum() - 12) < 1e-9  # the gauge


def test_the_tensor_homogeneous_fit_leaves_weights_one_where_a_polynomial_fits():
    from funcnets.surface.rational import homogeneous_fit
    from scipy.interpolate import BSpline

    s = np.linspace(0, 1, 40)
    X = np.c_[s, 1 - 2 * s]  # a line: W x is quadratic for every linear W, the weights are free
    w, N = homogeneous_fit(BSpline.design_matrix(s, np.r_[0, 0, 0, 1, 1, 1.0], 2), np.ones((40, 1)), X)
    assert N is None and np.array_equal(w, np.ones(3))


def test_basis_and_slope_are_scipys_values_and_derivatives():
    """The vectorized Cox-de Boor rows against scipy's BSpline (oracle), at knots and ends too."""
    from funcnets.surface.rational_refine import basis_and_slope
    from scipy.interpolate import BSpline

    rng = np.random.default_rng(4)
    for degree in (1, 2, 3):
        inner = np.sort(rng.random(4))
        inner[2] = inner[1]  # a double knot
        knots = np.r_[[0.0] * (degree + 1), inner, [1.0] * (degree + 1)]
        n = len(knots) - degree - 1
        x = np.r_[rng.random(200), 0.0, 1.0, inner]
        B, dB = basis_and_slope(knots, degree, x)
        spline = BSpline(knots, np.eye(n), degree)
        np.testing.assert_allclose(B, spline(x), atol=1e-13)
        np.testing.assert_allclose(dB, spline(x, 1), atol=1e-10)


def test_points_on_a_nurbs_at_its_parameters_need_no_refinement(monkeypatch):
    """The homogeneous fit is exact there: the Levenberg-Marquardt stage does not run."""
    from funcnets.surface import rational_refine as rational

    def refused(*args, **kwargs):
        raise AssertionError("the refinement ran on points the linear fit already fits exactly")

    monkeypatch.setattr(rational._Orthogonal, "solve", refused)
    arc = NURBSCurve([[1, 0], [1, 1], [0, 1]], [1, R, 1], [0, 0, 0, 1, 1, 1], 2)
    s = np.linspace(0, 1, 25)
    curve = fn.surface.fit_curve(arc(s), params=s, size=3, degree=2, rational=True)
    assert curve.metadata["parameterization"] == "given"
    assert np.max(np.abs(np.hypot(*curve(np.linspace(0, 1, 500)).T) - 1)) <= 1e-12


def test_one_reader_names_the_kind_of_nurbs_file():
    surface = _random_surface(np.random.default_rng(9))
    curve = NURBSCurve([[1, 0], [1, 1], [0, 1]], [1, R, 1], [0, 0, 0, 1, 1, 1], 2)
    for spline, kind in ((surface, "surface"), (curve, "curve")):
        data = spline.to_dict()
        del data["weights"]
        with pytest.raises(fn.FileFormatError, match=f"The NURBS {kind} file has no 'weights' field"):
            type(spline).from_dict(data)
        data = spline.to_dict()
        data["weights"] = np.asarray(data["weights"])[..., :1].tolist()
        with pytest.raises(fn.FileFormatError, match=f"The NURBS {kind} file is inconsistent"):
            type(spline).from_dict(data)


def test_the_levenberg_marquardt_step_solves_the_finite_difference_normal_equations():
    """Oracle: the Jacobian by central differences of the geometric residual, formed densely."""
    from funcnets.surface import rational_refine as rational

    rng = np.random.default_rng(6)
    n, knots = 30, np.r_[0, 0, 0, 1, 1, 1.0]
    u = rng.random((n, 2)) * 0.8 + 0.1
    X = _torus(u[:, 0] * np.pi / 2, u[:, 1] * np.pi / 2)

    def rows(u):
        (Bs, dBs), (Bt, dBt) = (rational.basis_and_slope(knots, 2, u[:, k]) for k in (0, 1))
        return rational.tensor_rows(Bs, Bt), [rational.tensor_rows(dBs, Bt), rational.tensor_rows(Bs, dBt)]

    gauge = rational.gauges((3, 3), (2, 2))
    solver = rational._Orthogonal(rows, X, rng.uniform(0.5, 2.0, n), gauge)
    corners = np.meshgrid([0, 0.8, 1.6], [0, 0.8, 1.6], indexing="ij")
    z, P = 0.1 * rng.normal(size=9), _torus(*corners).reshape(9, 3) + 0.05 * rng.normal(size=(9, 3))
    start = np.r_[(u + 0.01).ravel(), z, P.ravel()]

    def residual(x):
        state = solver.state(x[:2 * n].reshape(n, 2), x[2 * n:2 * n + 9], x[2 * n + 9:].reshape(9, 3))
        return np.r_[state.e.ravel(), -(gauge @ x[2 * n:2 * n + 9])]

    J = np.column_stack([(residual(start - h) - residual(start + h)) / 2e-6
                         for h in np.eye(len(start)) * 1e-6])  # d(fit) / dx = -d(residual) / dx
    du, dz, dP, _ = solver._step(solver.state((u + 0.01), z, P), 1e-14)
    step, r = np.r_[du.ravel(), dz, dP.ravel()], residual(start)
    assert np.linalg.norm(J.T @ (J @ step - r)) <= 1e-7 * np.linalg.norm(J.T @ r)


@pytest.mark.parametrize("fmt", ["step", "iges"])
def test_cad_files_refuse_weights_and_read_back_as_weights_one(tmp_path, fmt):
    """STEP and IGES hold non-rational B-splines: a NURBS refuses to write them (its weights would be
    lost), and reading one gives the same spline as a NURBS with all weights 1, curve and surface."""
    pytest.importorskip("OCP", reason="STEP/IGES need the optional extra (cadquery-ocp)")
    rng = np.random.default_rng(3)
    plain = BSplineSurface(rng.normal(size=(5, 4, 3)), (uniform_knots(5, 3), uniform_knots(4, 2)), (3, 2))
    curve = fn.surface.BSplineCurve(rng.normal(size=(6, 3)), uniform_knots(6, 3), 3)
    for spline, nurbs_class in ((plain, NURBSSurface), (curve, NURBSCurve)):
        path = tmp_path / f"{nurbs_class.kind}.{fmt}"
        getattr(spline, f"to_{fmt}")(path)
        back = getattr(nurbs_class, f"from_{fmt}")(path)
        assert type(back) is nurbs_class and np.all(back.weights == 1.0)
        u = np.linspace(0, 1, 7)
        args = (u,) if nurbs_class is NURBSCurve else (u, u[::-1])
        np.testing.assert_allclose(back(*args), spline(*args), atol=1e-9)
        with pytest.raises(fn.errors.ParameterError, match=f"{fmt.upper()} writer writes non-rational"):
            getattr(back, f"to_{fmt}")(tmp_path / f"again.{fmt}")
