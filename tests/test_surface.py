"""Tests of funcnets.surface: the value class, knots, parameters, fit_surface, exports."""

import json

import numpy as np
import pytest
from scipy.interpolate import BSpline, LSQBivariateSpline, NdBSpline

import funcnets as fn
from funcnets.errors import (BasisError, DataError, FileFormatError, ParameterError,
                             SingularSystemError)
from funcnets.surface import BSplineSurface, fit_surface
from funcnets.surface.api import learn_control_points, prepare_data, surface_network
from funcnets.surface.export import mesh, read_stl
from funcnets.surface.knots import averaging_knots, uniform_knots
from funcnets.surface.parameterize import foot_points, grid_parameters, plane_parameters


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def random_surface(rng, M=6, N=5, degree=(3, 2), d=3):
    p, q = degree
    return BSplineSurface(rng.standard_normal((M, N, d)), (uniform_knots(M, p), uniform_knots(N, q)), degree)


def cox_de_boor(i, p, knots, x):
    """Naive recursion (paper eqs. 1-2), right end closed."""
    if p == 0:
        last = knots[i + 1] == knots[-1] and knots[i] < knots[i + 1]
        return np.where((knots[i] <= x) & ((x < knots[i + 1]) | (last & (x == knots[-1]))), 1.0, 0.0)
    out = np.zeros_like(x)
    if knots[i + p] > knots[i]:
        out += (x - knots[i]) / (knots[i + p] - knots[i]) * cox_de_boor(i, p - 1, knots, x)
    if knots[i + p + 1] > knots[i + 1]:
        out += (knots[i + p + 1] - x) / (knots[i + p + 1] - knots[i + 1]) * cox_de_boor(i + 1, p - 1, knots, x)
    return out


class TestBSplineSurface:
    def test_evaluation_equals_ndbspline(self, rng):
        surf = random_surface(rng)
        s, t = rng.random(300), rng.random(300)
        s[:2], t[:2] = [0.0, 1.0], [1.0, 0.0]
        ref = NdBSpline(surf.knots, surf.control_points, surf.degree)(np.c_[s, t])
        np.testing.assert_allclose(surf(s, t), ref, atol=1e-13)

    def test_evaluation_equals_cox_de_boor_recursion(self, rng):
        surf = random_surface(rng, d=1)
        s, t = rng.random(50), rng.random(50)
        (U, V), (p, q) = surf.knots, surf.degree
        Bs = np.stack([cox_de_boor(i, p, U, s) for i in range(6)], axis=1)
        Bt = np.stack([cox_de_boor(j, q, V, t) for j in range(5)], axis=1)
        ref = np.einsum("ri,ij,rj->r", Bs, surf.control_points[..., 0], Bt)
        np.testing.assert_allclose(surf(s, t)[:, 0], ref, atol=1e-13)

    def test_grid_evaluation_matches_scattered(self, rng):
        surf = random_surface(rng)
        s, t = np.linspace(0, 1, 7), np.linspace(0, 1, 4)
        S, T = np.meshgrid(s, t, indexing="ij")
        np.testing.assert_allclose(surf(s, t, grid=True).reshape(-1, 3), surf(S, T), atol=1e-13)

    @pytest.mark.parametrize("ds,dt", [(1, 0), (0, 1), (1, 1), (2, 1), (3, 0), (0, 3)])
    def test_derivatives_equal_ndbspline(self, rng, ds, dt):
        surf = random_surface(rng)
        x = rng.random((100, 2)) * 0.98 + 0.01
        ref = NdBSpline(surf.knots, surf.control_points, surf.degree)(x, nu=(ds, dt))
        np.testing.assert_allclose(surf.derivative(ds, dt)(x[:, 0], x[:, 1]), ref, atol=1e-9)

    def test_normals_of_a_sphere_patch_point_outward(self):
        # a graph patch z = sqrt(1 - x^2 - y^2), fitted closely: normal ~ the position
        u = np.linspace(0, 1, 30)
        X, Y = np.meshgrid(0.5 * u - 0.25, 0.5 * u - 0.25, indexing="ij")
        grid = np.stack([X, Y, np.sqrt(1 - X**2 - Y**2)], axis=-1)
        surf = fit_surface(grid, params="uniform", size=(8, 8))
        n = surf.normals(np.full(5, 0.5), np.linspace(0.2, 0.8, 5))
        pos = surf(np.full(5, 0.5), np.linspace(0.2, 0.8, 5))
        np.testing.assert_allclose(np.abs(np.sum(n * pos / np.linalg.norm(pos, axis=1)[:, None], axis=1)), 1, atol=1e-4)

    def test_json_round_trip_is_exact(self, rng):
        surf = random_surface(rng)
        back = BSplineSurface.from_json(surf.to_json())
        assert back == surf and back.degree == (3, 2)

    @pytest.mark.parametrize(
        "edit",
        [lambda t: t[: len(t) // 2],
         lambda t: t.replace('"degree": [3, 2]', '"degree": [1, 2]'),
         lambda t: t.replace("funcnets.BSplineSurface", "something.else"),
         lambda t: json.dumps({k: v for k, v in json.loads(t).items() if k != "knots"})],
        ids=["truncated", "degree edited", "wrong format", "knots removed"],
    )
    def test_damaged_json_is_a_file_format_error(self, rng, edit):
        with pytest.raises(FileFormatError):
            BSplineSurface.from_json(edit(random_surface(rng).to_json()))

    def test_parameters_outside_the_unit_square_are_refused(self, rng):
        with pytest.raises(DataError, match="outside"):
            random_surface(rng)(np.array([0.5, 1.2]), np.array([0.5, 0.5]))

    def test_heights_lift_to_their_graph(self, rng):
        surf = random_surface(rng, d=1)
        s, t = rng.random(20), rng.random(20)
        lifted = surf.as_3d()(s, t)
        np.testing.assert_allclose(lifted, np.c_[s, t, surf(s, t)[:, 0]], atol=1e-13)


class TestKnots:
    @pytest.mark.parametrize("M, p", [(9, 3), (4, 3), (6, 2), (5, 0)])
    def test_uniform_knots_match_the_bases_module(self, M, p):
        knots = uniform_knots(M, p)
        # clamped: p + 1 zeros, M - p - 1 equally spaced interior knots, p + 1 ones
        clamped = np.r_[[0.0] * (p + 1), np.linspace(0, 1, M - p + 1)[1:-1], [1.0] * (p + 1)]
        np.testing.assert_allclose(knots, clamped, atol=1e-15)
        basis = fn.bases.BSpline(M, degree=p, domain=(0.0, 1.0))
        np.testing.assert_allclose(knots, basis.knots, atol=1e-15)

    def test_averaging_rule_follows_nurbs_book_969(self):
        u = np.array([0, 0.1, 0.15, 0.3, 0.6, 0.62, 0.8, 1.0])
        k = averaging_knots(u, 5, 2)  # d = 8 / 3
        d = 8 / 3
        expected = [(1 - (j * d - int(j * d))) * u[int(j * d) - 1] + (j * d - int(j * d)) * u[int(j * d)]
                    for j in (1, 2)]
        np.testing.assert_allclose(k[3:5], expected)

    def test_explicit_knots_are_checked(self):
        u = np.linspace(0, 1, 10)
        grid = np.stack([*np.meshgrid(u, u, indexing="ij"), np.zeros((10, 10))], axis=-1)
        with pytest.raises(BasisError, match="entries"):
            fit_surface(grid, size=(5, 5), knots=([0, 0, 0, 0, 1, 1, 1, 1], "uniform"))
        surf = fit_surface(grid, size=(5, 5), knots=([0.3], "averaging"))
        assert surf.knots[0][4] == 0.3


class TestParameters:
    def test_chord_parameters_follow_spacing(self):
        x = np.array([0.0, 1.0, 3.0, 6.0])
        P = np.stack([*np.meshgrid(x, [0.0, 1.0, 2.0], indexing="ij"), np.zeros((4, 3))], axis=-1)
        s, t = grid_parameters(P, "chord")
        np.testing.assert_allclose(s, x / 6)
        np.testing.assert_allclose(t, [0, 0.5, 1])

    def test_plane_parameters_of_a_rotated_plane(self, rng):
        uv = rng.random((200, 2))
        Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        X = np.c_[2 * uv[:, 0], uv[:, 1], np.zeros(200)] @ Q.T + 5
        s, t, frame = plane_parameters(X)
        assert abs(abs(frame["normal"] @ Q[:, 2]) - 1) < 1e-12
        # (s, t) is an affine image of the plane coordinates, filling [0, 1]^2's bounding box
        A = np.c_[uv, np.ones(200)]
        for p in (s, t):
            coef = np.linalg.lstsq(A, p, rcond=None)[0]
            assert np.max(np.abs(A @ coef - p)) < 1e-10
            assert p.min() == 0 and p.max() == 1

    def test_plane_parameters_of_a_square_region_fill_the_corners(self, rng):
        # the principal axes of a square are arbitrary (equal variances); the enclosing
        # rectangle aligns (s, t) with the square's sides, so no corner of [0, 1]^2 is empty
        uv = rng.random((4000, 2))
        Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        X = np.c_[uv, np.zeros(4000)] @ Q.T
        s, t, _ = plane_parameters(X)
        for cs in (s < 0.1, s > 0.9):
            for ct in (t < 0.1, t > 0.9):
                assert np.sum(cs & ct) > 10

    def test_foot_points_recover_the_parameters(self, rng):
        surf = random_surface(rng, M=5, N=5, degree=(3, 3))
        s, t = rng.uniform(0.2, 0.8, 50), rng.uniform(0.2, 0.8, 50)
        X = surf(s, t)
        s1, t1 = foot_points(surf, X, s + 0.01, t - 0.01, iterations=8)
        assert np.max(np.linalg.norm(surf(s1, t1) - X, axis=1)) < 1e-8


class TestFitSurface:
    def test_heights_equal_scipy_lsqbivariatespline(self, rng):
        n, M, N = 2000, 8, 7
        s, t = rng.random(n), rng.random(n)
        z = np.sin(5 * s) * t**2 + 0.02 * rng.standard_normal(n)
        surf = fit_surface(z, params=(s, t), size=(M, N), degree=3)
        U, V = surf.knots
        ref = LSQBivariateSpline(s, t, z, U[4:-4], V[4:-4], bbox=[0, 1, 0, 1], kx=3, ky=3)
        np.testing.assert_allclose(surf.control_points[..., 0], ref.get_coeffs().reshape(M, N), atol=1e-10)
        np.testing.assert_allclose(surf(s[:50], t[:50])[:, 0], ref.ev(s[:50], t[:50]), atol=1e-10)

    @pytest.mark.parametrize("layout", ["grid", "scattered"])
    @pytest.mark.parametrize("degree", [(1, 1), (2, 3), (3, 3), (4, 2)])
    def test_degree_p_surfaces_are_reproduced_exactly(self, rng, layout, degree):
        true = random_surface(rng, M=7, N=6, degree=degree)
        if layout == "grid":
            s = np.clip(np.linspace(0, 1, 15) + rng.uniform(-0.02, 0.02, 15), 0, 1)
            t = np.clip(np.linspace(0, 1, 13) + rng.uniform(-0.02, 0.02, 13), 0, 1)
            pts = true(s, t, grid=True)
        else:
            s, t = rng.random(600), rng.random(600)
            pts = true(s, t)
        surf = fit_surface(pts, params=(s, t), size=(7, 6), degree=degree)
        np.testing.assert_allclose(surf.control_points, true.control_points, atol=1e-12)

    def test_engine_path_equals_fit_surface(self, rng):
        u = np.linspace(0, 1, 14)
        S, T = np.meshgrid(u, u, indexing="ij")
        grid = np.stack([S, T, np.cos(3 * S) * T + 0.01 * rng.standard_normal(S.shape)], axis=-1)
        surf = fit_surface(grid, params=(u, u), size=(6, 5))
        # the engine path by hand: Fig. 1 -> simplify -> fit with B-spline bases
        net = fn.models.tensor_product_surface(5, 4)
        from funcnets.learn import fit
        from funcnets.simplify import simplify

        fitted = fit(simplify(net), data={"s": u, "t": u, "P": grid},
                     bases={"f": fn.bases.BSpline(6, 3, domain=(0, 1)),
                            "f*": fn.bases.BSpline(5, 3, domain=(0, 1))}, grid=True)
        np.testing.assert_allclose(surf.control_points, fitted.coefficients("P"), atol=1e-13)
        assert surface_network(6, 5) is surface_network(6, 5)  # simplified once per size

    def test_grid_and_scattered_layouts_agree(self, rng):
        u = np.linspace(0, 1, 12)
        S, T = np.meshgrid(u, u, indexing="ij")
        grid = np.stack([S, T, np.exp(S * T) + 0.01 * rng.standard_normal(S.shape)], axis=-1)
        a = fit_surface(grid, params=(u, u), size=(5, 6))
        b = fit_surface(grid.reshape(-1, 3), params=(S.ravel(), T.ravel()), size=(5, 6))
        np.testing.assert_allclose(a.control_points, b.control_points, atol=1e-11)

    def test_weights_match_weighted_lstsq(self, rng):
        n = 400
        s, t = rng.random(n), rng.random(n)
        z, w = rng.standard_normal(n), rng.random(n) + 0.2
        surf = fit_surface(z, params=(s, t), size=(5, 4), weights=w)
        U, V = surf.knots
        A = (BSpline.design_matrix(s, U, 3).toarray()[:, :, None] * BSpline.design_matrix(t, V, 3).toarray()[:, None, :]).reshape(n, -1)
        ref = np.linalg.lstsq(A * np.sqrt(w)[:, None], z * np.sqrt(w), rcond=None)[0]
        np.testing.assert_allclose(surf.control_points.ravel(), ref, atol=1e-10)

    def test_unorganized_half_cylinder(self, rng):
        # a half turn of a unit cylinder (not a height field in its own frame), randomly
        # rotated; documented in docs/surface.md: distance to the data rms < 8e-3, max < 0.08
        # with 10 x 8 control points (the plane projection degenerates at the rims)
        theta, y = rng.uniform(0, np.pi, 2000), rng.uniform(0, 2, 2000)
        X = np.c_[np.cos(theta), y, np.sin(theta)]
        Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        plain = fit_surface(X @ Q.T, size=(10, 8), iterations=0)
        surf = fit_surface(X @ Q.T, size=(10, 8))
        assert surf.metadata["parameterization"] == "plane+foot-point(4)"
        assert surf.metadata["rms_error"] < 8e-3 and surf.metadata["max_error"] < 0.08
        assert surf.metadata["rms_error"] < 0.5 * plain.metadata["rms_error"]  # correction helps

    def test_rotated_saddle(self, rng):
        xy = rng.uniform(-1, 1, (2000, 2))
        X = np.c_[xy, 0.3 * (xy[:, 0] ** 2 - xy[:, 1] ** 2)]
        Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        surf = fit_surface(X @ Q.T, size=(6, 6))
        assert surf.metadata["rms_error"] < 1e-3

    @pytest.mark.parametrize(
        "kwargs, error, match",
        [
            (dict(size=(3, 5)), ParameterError, "at least degree"),
            (dict(size=(5, 5), degree=-1), ParameterError, "degree"),
            (dict(size=(20, 5)), DataError, "cannot determine"),
            (dict(size=None), ParameterError, "size"),
            (dict(size=(5, 5), params="plane"), ParameterError, "params"),
            (dict(size=(5, 5), knots="quantile"), ParameterError, "knots"),
            (dict(size=(5, 5), params=(np.linspace(0, 2, 10), np.linspace(0, 1, 10))), DataError, "outside"),
        ],
    )
    def test_grid_validation(self, kwargs, error, match):
        u = np.linspace(0, 1, 10)
        grid = np.stack([*np.meshgrid(u, u, indexing="ij"), np.zeros((10, 10))], axis=-1)
        with pytest.raises(error, match=match):
            fit_surface(grid, **kwargs)

    def test_scattered_validation(self, rng):
        with pytest.raises(DataError, match="heights needs its parameters"):
            fit_surface(rng.random(50), size=(4, 4))
        with pytest.raises(DataError, match="shape"):
            fit_surface(rng.random((50, 4)), size=(4, 4))
        with pytest.raises(DataError, match="cannot determine"):
            fit_surface(rng.random((10, 3)), size=(4, 4))
        s, t = 0.4 * rng.random(200), rng.random(200)  # nothing in s > 0.4
        with pytest.raises((BasisError, SingularSystemError), match="no data"):
            fit_surface(rng.random(200), params=(s, t), size=(8, 4))

    def test_prepare_data_picks_the_layout(self, rng):
        assert prepare_data(rng.random((4, 5, 3))).layout == "grid"
        xy = rng.random((40, 2))  # a tilted, gently curved patch: a graph over its best-fit plane
        assert prepare_data(np.c_[xy, 0.5 * xy[:, 0] + 0.1 * xy[:, 1] ** 2]).method == "plane"

    def test_learn_control_points_takes_many_outputs(self, rng):
        u = np.linspace(0, 1, 9)
        data = prepare_data(rng.random((9, 9, 3)), params=(u, u))
        data.values = rng.random((9, 9, 7))
        C = learn_control_points(data, uniform_knots(4, 3), uniform_knots(5, 3), (3, 3))
        assert C.shape == (4, 5, 7)


class TestExport:
    def test_to_3dm_reads_back_with_point_at(self, rng, tmp_path):
        rhino3dm = pytest.importorskip("rhino3dm")
        surf = random_surface(rng, M=7, N=5, degree=(3, 2))
        path = tmp_path / "s.3dm"
        surf.to_3dm(str(path))
        geometry = rhino3dm.File3dm.Read(str(path)).Objects[0].Geometry
        assert (geometry.OrderU, geometry.OrderV) == (4, 3)
        s, t = rng.random(25), rng.random(25)
        got = np.array([[p.X, p.Y, p.Z] for p in (geometry.PointAt(a, b) for a, b in zip(s, t))])
        np.testing.assert_allclose(got, surf(s, t), atol=1e-12)

    def test_obj_and_stl_meshes(self, rng, tmp_path):
        surf = random_surface(rng)
        surf.to_obj(str(tmp_path / "m.obj"), resolution=5)
        lines = (tmp_path / "m.obj").read_text().splitlines()
        vertices = np.array([[float(v) for v in line.split()[1:]] for line in lines if line.startswith("v ")])
        u = np.linspace(0, 1, 5)
        np.testing.assert_allclose(vertices, surf(u, u, grid=True).reshape(-1, 3), atol=1e-12)
        assert sum(line.startswith("f ") for line in lines) == 32
        surf.to_stl(str(tmp_path / "m.stl"), resolution=5)
        tri = read_stl(str(tmp_path / "m.stl"))
        v, f = mesh(surf, 5)
        np.testing.assert_allclose(tri, v[f], atol=1e-5)
