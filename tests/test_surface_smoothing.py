"""fit_surface for real data: smoothing (thin-plate + GCV), prescribed curves, x-y height fields, parameters back."""

import json

import numpy as np
import pytest
from scipy.interpolate import BSpline

from funcnets.errors import DataError, ParameterError, SingularSystemError
from funcnets.surface import BSplineSurface, fit_surface


def rng(seed=0):
    return np.random.default_rng(seed)


def truth(x, y):
    return np.sin(3 * x) * np.cos(2 * y) + 0.5 * x * y


def test_nine_points_on_a_plane_with_4x4_control_points():
    # scipy's under-determined case: 9 points, 16 control points
    x, y = rng(3).random((2, 9))
    surf = fit_surface(np.c_[x, y, 1 + 2 * x - 3 * y], params="xy", size=4, smoothing="gcv")
    g = np.linspace(0, 1, 9)
    (x0, y0), (sx, sy) = surf.metadata["xy_frame"]["origin"], surf.metadata["xy_frame"]["span"]
    X, Y = (a.ravel() for a in np.meshgrid(x0 + sx * g, y0 + sy * g, indexing="ij"))
    np.testing.assert_allclose(surf.at_xy(X, Y)[:, 2], 1 + 2 * X - 3 * Y, atol=1e-8)
    with pytest.raises(DataError, match="cannot determine"):
        fit_surface(np.c_[x, y, 1 + 2 * x - 3 * y], params="xy", size=4)


def test_a_hole_is_filled_smoothly_and_noise_is_reduced():
    r = rng(1)
    x, y = r.random((2, 3000))
    keep = (x - 0.5) ** 2 + (y - 0.5) ** 2 > 0.2**2
    x, y = np.r_[x[keep], 0, 1, 0, 1], np.r_[y[keep], 0, 0, 1, 1]
    z = truth(x, y) + 0.05 * r.standard_normal(len(x))
    with pytest.raises(SingularSystemError):
        fit_surface(np.c_[x, y, z], params="xy", size=25)
    surf = fit_surface(np.c_[x, y, z], params="xy", size=25, smoothing="gcv")
    g = np.linspace(0, 1, 41)
    X, Y = (a.ravel() for a in np.meshgrid(g, g, indexing="ij"))
    err = surf.at_xy(X, Y)[:, 2] - truth(X, Y)
    assert np.sqrt(np.mean(err**2)) < 0.02  # the noise is 0.05
    meta = surf.metadata
    assert meta["smoothing"] > 0 and 3 < meta["edf"] < 625 and meta["gcv"] > 0
    assert len(meta["gcv_curve"]["weights"]) == len(meta["gcv_curve"]["scores"])
    again = BSplineSurface.from_json(json.dumps(surf.to_dict()))
    assert again.metadata["smoothing"] == meta["smoothing"] and again == surf


def test_a_fixed_weight_and_3d_points_and_weights():
    r = rng(2)
    s, t = r.random((2, 800))
    pts = np.c_[s, t, truth(s, t)] + 0.01 * r.standard_normal((800, 3))
    w = r.random(800) + 0.5
    light = fit_surface(pts, params=(s, t), size=10, smoothing=1e-6, weights=w)
    heavy = fit_surface(pts, params=(s, t), size=10, smoothing=10.0, weights=w)
    assert light.metadata["smoothing"] == 1e-6
    assert heavy.metadata["rms_error"] > light.metadata["rms_error"]
    # a heavy thin-plate penalty leaves (nearly) the best-fitting plane in each coordinate
    A = np.c_[np.ones(800), s, t] * np.sqrt(w)[:, None]
    plane = np.linalg.lstsq(A, pts * np.sqrt(w)[:, None], rcond=None)[0]
    flat = fit_surface(pts, params=(s, t), size=10, smoothing=1e9, weights=w)
    np.testing.assert_allclose(flat(s, t), np.c_[np.ones(800), s, t] @ plane, atol=1e-4)


def gcv_and_loo(lam, B, z, P):
    n = len(z)
    G = B.T @ B
    H = B @ np.linalg.solve(G + lam * P, B.T)
    r = z - H @ z
    gcv = n * np.sum(r**2) / (n - np.trace(H)) ** 2
    loo = 0.0
    for i in range(n):  # brute force: refit without point i
        keep = np.arange(n) != i
        c = np.linalg.solve(B[keep].T @ B[keep] + lam * P, B[keep].T @ z[keep])
        loo += (z[i] - B[i] @ c) ** 2
    return gcv, loo / n


def test_gcv_weight_is_close_to_the_brute_force_leave_one_out_weight():
    from funcnets.bases import BSpline as Basis
    from funcnets.learn.roughness import ROUGHNESS, thin_plate_penalty

    r = rng(4)
    s, t = r.random((2, 150))
    z = truth(s, t) + 0.1 * r.standard_normal(150)
    surf = fit_surface(z, params=(s, t), size=6, smoothing="gcv")  # roughness "auto"
    chosen = surf.metadata["smoothing"]
    fs, ft = Basis(6, domain=(0, 1)), Basis(6, domain=(0, 1))
    Bs, Bt = fs.design_matrix(s).toarray(), ft.design_matrix(t).toarray()
    B = (Bs[:, :, None] * Bt[:, None, :]).reshape(150, -1)
    P = thin_plate_penalty(fs, ft, order=ROUGHNESS[surf.metadata["roughness"]]).toarray()
    lams = chosen * np.logspace(-2, 2, 17)
    scores = np.array([gcv_and_loo(lam, B, z, P) for lam in lams])
    assert surf.metadata["gcv"] == pytest.approx(gcv_and_loo(chosen, B, z, P)[0], rel=1e-6)
    assert scores[8, 0] <= scores[:, 0].min() * (1 + 1e-6)  # chosen = the GCV minimum (centre)
    best_loo = lams[np.argmin(scores[:, 1])]
    assert 0.1 < best_loo / chosen < 10  # GCV approximates leave-one-out
    assert scores[8, 1] <= 1.05 * scores[:, 1].min()


def test_prescribed_boundary_curves_are_met_exactly():
    r = rng(5)
    U = np.r_[0, 0, 0, np.linspace(0, 1, 6), 1, 1, 1]  # cubic, 8 functions
    P = r.standard_normal((8, 8, 3))
    true = BSplineSurface(P, (U, U), 3)
    s, t = r.random((2, 2500))
    pts = true(s, t) + 0.02 * r.standard_normal((2500, 3))
    g0, g1 = BSpline(U, P[0], 3), BSpline(U, P[-1], 3)
    f0 = BSpline(U, P[:, 0], 3)
    held = fit_surface(pts, params=(s, t), size=8, curves={"s": [(0.0, g0), (1.0, g1)], "t": [(0.0, f0)]})
    free = fit_surface(pts, params=(s, t), size=8)
    u = np.linspace(0, 1, 60)
    np.testing.assert_allclose(held(np.zeros(60), u), g0(u), atol=1e-10)
    np.testing.assert_allclose(held(np.ones(60), u), g1(u), atol=1e-10)
    np.testing.assert_allclose(held(u, np.zeros(60)), f0(u), atol=1e-10)
    assert held.metadata["rms_error"] == pytest.approx(free.metadata["rms_error"], rel=0.05)
    assert held.metadata["n_curve_constraints"] > 0
    smooth = fit_surface(pts, params=(s, t), size=8, smoothing="gcv", curves={"s": [(0.0, g0)]})
    np.testing.assert_allclose(smooth(np.zeros(60), u), g0(u), atol=1e-10)


def test_curves_outside_the_spline_space_are_refused():
    U = np.r_[0, 0, 0, np.linspace(0, 1, 6), 1, 1, 1]
    odd = BSpline(np.r_[0, 0, 0, 0, 0.33, 1, 1, 1, 1], np.ones((5, 1)), 3)
    s, t = rng(6).random((2, 400))
    with pytest.raises(DataError, match="knot"):
        fit_surface(s * t, params=(s, t), size=8, knots=(U, U), curves={"s": [(0.0, odd)]})


def test_parameters_and_residuals_come_back():
    r = rng(7)
    xy = r.random((500, 2))
    pts = np.c_[xy, truth(xy[:, 0], xy[:, 1]) + 0.01 * r.standard_normal(500)]
    surf = fit_surface(pts, size=6)  # plane projection + foot-point correction
    s, t = surf.parameters
    assert s.shape == t.shape == (500,)
    np.testing.assert_allclose(surf.residuals, pts - surf(s, t), atol=1e-14)
    assert np.sqrt(np.mean(np.sum(surf.residuals**2, axis=1))) == pytest.approx(surf.metadata["rms_error"], rel=1e-9)
    assert BSplineSurface.from_json(json.dumps(surf.to_dict())).parameters is None


def test_xy_height_fields_in_data_units():
    r = rng(8)
    x, y = 500 + 200 * r.random(600), 40 + 5 * r.random(600)
    z = 0.01 * (x - 500) ** 2 / 100 + np.sin(y)
    surf = fit_surface(np.c_[x, y, z], params="xy", size=12)
    P = surf.at_xy(x[:20], y[:20])
    np.testing.assert_allclose(P[:, :2], np.c_[x[:20], y[:20]], atol=1e-9)
    np.testing.assert_allclose(P[:, 2], z[:20], atol=2e-3)
    with pytest.raises(DataError, match="outside"):
        surf.at_xy([0.0], [0.0])
    plain = fit_surface(np.c_[x, y, z], size=6)
    with pytest.raises(ParameterError, match="params='xy'"):
        plain.at_xy(x[:2], y[:2])


@pytest.mark.parametrize("bad", [-1.0, "aic", float("nan"), True])
def test_bad_smoothing_is_refused(bad):
    s, t = rng(9).random((2, 100))
    with pytest.raises(ParameterError, match="smoothing"):
        fit_surface(s + t, params=(s, t), size=5, smoothing=bad)


def test_xy_needs_scattered_heights():
    with pytest.raises(DataError, match="xy"):
        fit_surface(rng(0).random((50, 2)), params="xy", size=4)


def test_select_surface_with_smoothing_fits_every_size_smoothed():
    from funcnets.surface import select_surface

    r = rng(11)
    x, y = r.random((2, 600))
    z = truth(x, y) + 0.05 * r.standard_normal(600)
    sel = select_surface(np.c_[x, y, z], params="xy", sizes=[6, 10], cv=3, smoothing="gcv")
    assert np.all(np.isfinite(sel.tables["cv_rms"]))
    assert sel.surface.metadata["smoothing"] > 0
    # a cell's training error is the smoothed engine fit's
    best = fit_surface(np.c_[x, y, z], params="xy", size=sel.best[:2], smoothing="gcv")
    k, i, j = 0, [6, 10].index(sel.best[0]), [6, 10].index(sel.best[1])
    assert sel.tables["train_rms"][k, i, j] == pytest.approx(best.metadata["rms_error"], rel=1e-9)
    # fewer points than control points: plain selection fails there, smoothed selection does not
    few = np.c_[x[:40], y[:40], z[:40]]
    assert np.isfinite(select_surface(few, params="xy", sizes=[8], smoothing=1e-3).tables["train_rms"]).all()


@pytest.mark.parametrize("size", [10, 40])
def test_a_noisy_plane_is_smoothed_to_the_plane_at_any_size(size):
    """GCV falls by 1e-10 per decade of weight on a noisy plane: the smallest of the equal scores
    is taken (the top of the search made the system too ill-conditioned to solve at 40 x 40)."""
    rng = np.random.default_rng(0)
    x, y = rng.random((2, 3000))
    z = 1 + 2 * x - y + 0.05 * rng.standard_normal(3000)
    surf = fit_surface(z, params=(x, y), size=size, smoothing="gcv")
    assert surf.metadata["edf"] == pytest.approx(3.0, abs=1e-2)
    s = np.linspace(0, 1, 11)
    S, T = (a.ravel() for a in np.meshgrid(s, s))
    A = np.c_[np.ones(3000), x, y]
    plane = np.linalg.lstsq(A, z, rcond=None)[0]  # the least-squares plane: the limit of heavy smoothing
    assert np.max(np.abs(surf(S, T).ravel() - np.c_[np.ones(S.size), S, T] @ plane)) < 1e-3


def _held_boundary():
    """1500 noisy points, an 8 x 8 cubic net and its two s-boundary curves held (least squares of the truth)."""
    from scipy.interpolate import make_lsq_spline

    from funcnets.surface.knots import uniform_knots

    r = rng(1)
    s, t = r.random((2, 1500))
    z = truth(s, t) + 0.05 * r.standard_normal(1500)
    U = uniform_knots(8, 3)
    g = np.linspace(0, 1, 200)
    curves = {"s": [(x, make_lsq_spline(g, truth(x + 0 * g, g)[:, None], U, 3)) for x in (0.0, 1.0)]}
    return s, t, z, U, curves


def _constrained_oracle(s, t, z, U, curves, lam):
    """Dense constrained penalized fit in the constraints' null space: (GCV, edf)."""
    import scipy.linalg as sla

    from funcnets.bases import BSpline as Basis
    from funcnets.learn.roughness import thin_plate_penalty
    from funcnets.surface.curve_constraints import isocurve_constraints

    A = np.einsum("ri,rj->rij", BSpline.design_matrix(s, U, 3).toarray(),
                  BSpline.design_matrix(t, U, 3).toarray()).reshape(len(z), -1)
    f = Basis(8, knots=U, domain=(0, 1))
    P = thin_plate_penalty(f, f).toarray()
    C, d = isocurve_constraints(curves, (U, U), 3)
    C, d = np.asarray(C), np.asarray(d).reshape(len(C), -1)
    c0, Z = np.linalg.lstsq(C, d, rcond=None)[0], sla.null_space(C)
    H = Z.T @ (A.T @ A + lam * P) @ Z
    c = c0 + Z @ np.linalg.solve(H, Z.T @ (A.T @ z[:, None] - (A.T @ A + lam * P) @ c0))
    edf = np.trace(np.linalg.solve(H, Z.T @ A.T @ A @ Z))
    r = z - (A @ c).ravel()
    return len(z) * (r @ r) / (len(z) - edf) ** 2, edf


def test_gcv_with_prescribed_curves_scores_the_constrained_fit_it_returns():
    s, t, z, U, curves = _held_boundary()
    held = fit_surface(z, params=(s, t), size=8, smoothing="gcv", roughness="thin-plate", curves=curves)
    meta = held.metadata
    gcv, edf = _constrained_oracle(s, t, z, U, curves, meta["smoothing"])
    assert meta["gcv"] == pytest.approx(gcv, rel=1e-8) and meta["edf"] == pytest.approx(edf, rel=1e-8)
    for lam in meta["smoothing"] * np.array([0.3, 3.0]):  # the chosen weight is the constrained minimum
        assert _constrained_oracle(s, t, z, U, curves, lam)[0] >= gcv
    # a fixed weight reports the same (constrained) edf for the same fit
    fixed = fit_surface(z, params=(s, t), size=8, smoothing=meta["smoothing"], roughness="thin-plate",
                        curves=curves)
    assert fixed.metadata["edf"] == pytest.approx(edf, rel=1e-8)
    np.testing.assert_allclose(fixed.control_points, held.control_points, atol=1e-12)


def test_points_of_weight_zero_do_not_move_a_smoothed_fit():
    r = rng(0)
    x, y = r.random((2, 3000))
    z = truth(x, y) + 0.05 * r.standard_normal(3000)
    w = np.ones(3000)
    w[:30] = 0
    nodata = z.copy()
    nodata[:30] = 1e5  # no-data values kept in the file, left out by their weight
    a = fit_surface(np.c_[x, y, z], params="xy", size=12, smoothing="gcv", weights=w)
    b = fit_surface(np.c_[x, y, nodata], params="xy", size=12, smoothing="gcv", weights=w)
    assert (a.metadata["roughness"], a.metadata["smoothing"]) == (b.metadata["roughness"], b.metadata["smoothing"])
    np.testing.assert_allclose(a.control_points, b.control_points, atol=1e-8)
