"""fit_surface / fit_curve with tolerance=: knots inserted where the residual is (surface/tolerance.py)."""

import warnings

import numpy as np
import pytest
from scipy.interpolate import make_lsq_spline, make_splrep

import funcnets as fn
from funcnets.surface import fit_curve, fit_surface
from funcnets.surface.noise import grid_noise, line_noise, scattered_noise


def front():
    s = t = np.linspace(0, 1, 60)
    S, T = np.meshgrid(s, t, indexing="ij")
    return s, t, np.tanh(20 * (S - 0.3)) + T


def test_a_front_across_s_gets_knots_in_s_only_and_beats_a_uniform_net_of_its_size():
    s, t, z = front()
    surf = fit_surface(z[..., None], params=(s, t), tolerance=1e-3)
    meta = surf.metadata["tolerance"]
    assert surf.metadata["rms_error"] <= 1e-3 and meta["met"]
    assert surf.size[1] == 4  # linear in t: no t knot gains anything
    assert np.allclose(meta["knots"][0], surf.knots[0]) and np.allclose(meta["knots"][1], surf.knots[1])
    chosen = [r for r in meta["rounds"] if r["size"] == list(surf.size)]
    assert chosen[-1]["error"] <= 1e-3 < meta["rounds"][0]["error"]
    uniform = fit_surface(z[..., None], params=(s, t), size=surf.size)  # the same count, uniform knots
    assert uniform.metadata["rms_error"] > 1e-3  # uniform knots of that count miss the tolerance


def test_the_result_is_the_least_squares_fit_with_its_knots():
    s, t, z = front()
    surf = fit_surface(z[..., None], params=(s, t), tolerance=1e-2)
    again = fit_surface(z[..., None], params=(s, t), size=surf.size, knots=tuple(surf.knots))
    assert np.allclose(surf.control_points, again.control_points, atol=1e-9)


def test_norm_max_bounds_the_largest_error_and_weights_count():
    s, t, z = front()
    surf = fit_surface(z[..., None], params=(s, t), tolerance=5e-3, norm="max")
    assert surf.metadata["max_error"] <= 5e-3
    w = np.ones(z.shape)
    w[:, :30] = 4.0
    weighted = fit_surface(z[..., None], params=(s, t), weights=w, tolerance=2e-3)
    r = (weighted(s, t, grid=True)[..., 0] - z) ** 2
    assert np.sqrt(np.sum(w * r) / w.sum()) <= 2e-3


def test_scattered_heights_meet_the_tolerance():
    rng = np.random.default_rng(0)
    x, y = rng.random((2, 3000))
    z = np.exp(-((x - 0.5) ** 2 + (y - 0.5) ** 2) / 0.05)
    surf = fit_surface(z, params=(x, y), tolerance=3e-3)
    assert surf.metadata["rms_error"] <= 3e-3
    assert np.sqrt(np.mean((surf(x, y)[:, 0] - z) ** 2)) <= 3e-3  # the true residual, evaluated anew


def test_a_curve_to_fitpacks_smoothing_condition_no_more_knots_than_make_splrep():
    rng = np.random.default_rng(1)
    u = np.linspace(0, 1, 400)
    y = np.abs(u - 0.4) + 0.3 * np.sin(6 * u) + 0.01 * rng.standard_normal(u.size)
    curve = fit_curve(y, params=u, tolerance=0.1, norm="sse")
    assert np.sum((curve(u)[:, 0] - y) ** 2) <= 0.1
    scipy_spline = make_splrep(u, y, s=0.1)
    assert curve.size - 4 <= len(scipy_spline.t) - 8
    lsq = make_lsq_spline(u, y, curve.knots, 3)  # the oracle: least squares with those knots
    assert np.allclose(curve.control_points[:, 0], lsq.c, atol=1e-8)
    assert curve.metadata["tolerance"]["norm"] == "sse" and len(curve.metadata["tolerance"]["knots"]) == 1


def test_noise_estimates_recover_a_known_noise_level():
    rng = np.random.default_rng(2)
    x = np.linspace(0, 1, 3000)
    assert line_noise(x, (np.sin(5 * x) + 0.02 * rng.standard_normal(x.size))[:, None]) == pytest.approx(0.02, rel=0.1)
    s = t = np.linspace(0, 1, 80)
    z = np.add.outer(np.sin(3 * s), t**2) + 0.05 * rng.standard_normal((80, 80))
    assert grid_noise(z[..., None], s, t) == pytest.approx(0.05, rel=0.1)
    a, b = rng.random((2, 20000))
    assert scattered_noise((np.cos(2 * a) * b + 0.03 * rng.standard_normal(a.size))[:, None], a, b) == \
        pytest.approx(0.03, rel=0.15)


def test_the_scattered_noise_estimate_spreads_as_its_sample_size_says():
    """Over 40 data sets of known noise: unbiased to a few percent, and spread as the median of SAMPLE
    chi-square variables says (1.17 / sqrt(SAMPLE) relative, funcnets.surface.noise); beyond
    NEIGHBOURHOOD points the neighbours come from every k-th point and the level is still found."""
    from funcnets.surface import noise

    found = []
    for seed in range(40):
        rng = np.random.default_rng(seed)
        a, b = rng.random((2, 5000))
        found.append(scattered_noise((np.cos(2 * a) * b + 0.02 * rng.standard_normal(a.size))[:, None], a, b) / 0.02)
    spread = 1.17 / np.sqrt(noise.SAMPLE)
    assert abs(np.mean(found) - 1) < 3 * spread / np.sqrt(40) + 0.01
    assert 0.5 * spread < np.std(found, ddof=1) < 1.5 * spread
    rng = np.random.default_rng(0)
    a, b = rng.random((2, 3 * noise.NEIGHBOURHOOD))
    z = np.cos(2 * a) * b + 0.01 * rng.standard_normal(a.size)
    assert scattered_noise(z[:, None], a, b) == pytest.approx(0.01, rel=4 * spread)


def test_the_size_cap_stops_with_the_best_fit_and_a_warning():
    s, t, z = front()
    with pytest.warns(fn.ToleranceWarning, match="size limit 8 x 4"):
        surf = fit_surface(z[..., None], params=(s, t), tolerance=1e-4, size=(8, 4))
    assert surf.size == (8, 4) and not surf.metadata["tolerance"]["met"]


def test_exact_data_from_a_spline_with_non_uniform_knots_are_recovered_with_its_knot_count():
    from scipy.interpolate import BSpline

    s = np.linspace(0, 1, 40)
    U = np.r_[0, 0, 0, 0, 0.1, 0.13, 0.6, 1, 1, 1, 1]  # knots between the data parameters
    V = np.r_[0, 0, 0, 0, 0.35, 1, 1, 1, 1]
    C = np.random.default_rng(2).standard_normal((len(U) - 4, len(V) - 4))
    z = BSpline.design_matrix(s, U, 3).toarray() @ C @ BSpline.design_matrix(s, V, 3).toarray().T
    with warnings.catch_warnings():  # knots at data parameters only: stopped at its round limit
        warnings.simplefilter("ignore", fn.ToleranceWarning)
        plain = fit_surface(z[..., None], params=(s, s), tolerance=1e-10, max_rounds=8)
    assert plain.metadata["rms_error"] > 1e-8 or np.prod(plain.size) > C.size
    surf = fit_surface(z[..., None], params=(s, s), tolerance=1e-10, refine_positions=True)
    assert surf.size == C.shape and surf.metadata["rms_error"] <= 1e-10
    assert np.allclose(surf.knots[0], U, atol=1e-6) and np.allclose(surf.knots[1], V, atol=1e-6)


def test_a_3d_cloud_with_the_parameterization_loop_meets_the_tolerance():
    rng = np.random.default_rng(4)
    u, v = rng.random((2, 3000))
    turn = np.array([[0.8, 0.6, 0], [-0.6, 0.8, 0], [0, 0, 1]])
    X = np.c_[u, v, 0.3 * np.sin(3 * u) * np.cos(2 * v)] @ turn + 0.002 * rng.standard_normal((3000, 3))
    surf = fit_surface(X, params="plane", tolerance=0.004)
    s, t = surf.parameters
    assert np.sqrt(np.mean(np.sum((surf(s, t) - X) ** 2, axis=1))) <= 0.004  # evaluated anew
    assert surf.metadata["parameterization"].startswith("plane+foot-point")


def test_a_tolerance_with_a_penalty_fits_every_candidate_with_it():
    rng = np.random.default_rng(5)
    s = t = np.linspace(0, 1, 50)
    z = np.sin(4 * np.add.outer(s, t)) + 0.01 * rng.standard_normal((50, 50))
    surf = fit_surface(z[..., None], params=(s, t), tolerance=0.0105, smoothing=1e-4)
    assert surf.metadata["smoothing"] == 1e-4 and surf.metadata["rms_error"] <= 0.0105
    again = fit_surface(z[..., None], params=(s, t), size=surf.size, knots=tuple(surf.knots), smoothing=1e-4)
    assert np.allclose(surf.control_points, again.control_points, atol=1e-9)


def test_a_prescribed_curve_is_interpolated_by_every_candidate():
    from scipy.interpolate import BSpline

    s = t = np.linspace(0, 1, 40)
    S, T = np.meshgrid(s, t, indexing="ij")
    z = np.tanh(10 * (S - 0.5)) + T**2
    edge = BSpline(np.r_[0, 0, 0, 0, 1, 1, 1, 1], (np.tanh(-5.0) + np.array([0, 0, 1 / 3, 1.0]))[:, None], 3)
    surf = fit_surface(z[..., None], params=(s, t), tolerance=2e-3, curves={"s": [(0.0, edge)]})
    assert surf.metadata["rms_error"] <= 2e-3 and surf.metadata["n_curve_constraints"] == 4
    assert np.allclose(surf(np.zeros(40), t)[:, 0], edge(t)[:, 0], atol=1e-10)  # s = 0 is the curve t^2 + c


def test_the_rounds_of_a_plain_fit_build_one_learner_for_the_chosen_knots_only(monkeypatch):
    from funcnets.surface import learner

    built = []

    class Counting(learner.SurfaceLearner):
        def __init__(self, U, V, *args, **kwargs):
            built.append((len(U), len(V)))
            super().__init__(U, V, *args, **kwargs)

    monkeypatch.setattr(learner, "SurfaceLearner", Counting)
    learner._shared_learner.cache_clear()
    s, t, z = front()
    surf = fit_surface(z[..., None], params=(s, t), tolerance=1e-3)
    learner._shared_learner.cache_clear()
    assert len(surf.metadata["tolerance"]["rounds"]) > 3
    assert built == [(len(surf.knots[0]), len(surf.knots[1]))]  # the rounds ran the tensor solve alone


def test_a_scattered_round_takes_its_residual_from_the_solves_own_pass(monkeypatch):
    from scipy.interpolate import BSpline

    from funcnets.bases.bspline_kernels import SplineRows, kernels
    from funcnets.learn.tensor import solve_scattered
    from funcnets.surface import bspline_surface

    rng = np.random.default_rng(3)
    x, y = rng.random((2, 4000))
    z = np.c_[np.sin(3 * x) * y, x * y**2]
    U = np.r_[0, 0, 0, 0, 0.2, 0.7, 1, 1, 1, 1]
    V = np.r_[0, 0, 0, 0, 0.5, 1, 1, 1, 1]
    sol = solve_scattered(SplineRows(x, U, 3), SplineRows(y, V, 3), z, residual=True)
    if kernels() is None:  # FUNCNETS_KERNELS=numpy: the numpy passes keep nothing, the rounds evaluate
        assert sol.residual is None
        return
    Bs, Bt = (BSpline.design_matrix(u, k, 3).toarray() for u, k in ((x, U), (y, V)))  # scipy's rows: the oracle
    C = np.asarray(sol.coefficients).reshape(Bs.shape[1], Bt.shape[1], 2)
    assert np.allclose(sol.residual, z - np.einsum("ri,ijd,rj->rd", Bs, C, Bt), atol=1e-12)
    weighted = solve_scattered(SplineRows(x, U, 3), SplineRows(y, V, 3), z, np.full(4000, 2.0), residual=True)
    assert weighted.residual is None  # that pass holds sqrt(w) r: the caller evaluates

    calls = []  # the rounds of an unweighted scattered fit evaluate no surface at the points
    real = bspline_surface.BSplineSurface.__call__
    monkeypatch.setattr(bspline_surface.BSplineSurface, "__call__",
                        lambda self, *a, **k: calls.append(len(self.knots[0])) or real(self, *a, **k))
    f = np.exp(-((x - 0.5) ** 2 + (y - 0.5) ** 2) / 0.05)[:, None]
    surf = fit_surface(f, params=(x, y), tolerance=3e-3)
    assert len(surf.metadata["tolerance"]["rounds"]) > 3 and len(calls) <= 2  # the final fit's errors only
    assert np.sqrt(np.mean((real(surf, x, y) - f) ** 2)) <= 3e-3


def test_held_rows_give_the_least_squares_spline_of_scipys_rows():
    from scipy.interpolate import BSpline

    from funcnets.bases.bspline_kernels import kernels
    from funcnets.learn.tensor import solve_scattered
    from funcnets.surface.tolerance_scattered import HeldRows

    rng = np.random.default_rng(4)
    x, y = rng.random((2, 3000))
    z = np.exp(x - y)[:, None] + 0.1 * np.sin(9 * x * y)[:, None]
    U = np.r_[0, 0, 0, 0, 0.15, 0.4, 0.45, 1, 1, 1, 1]
    V = np.r_[0, 0, 0, 0, 0.6, 1, 1, 1, 1]
    held = HeldRows((x, y), (3, 3))
    rows = held.rows(0, U), held.rows(1, V)
    assert (rows[0].held_rows is not None) == (kernels() is not None)  # the kernel computes them (none without)
    assert held.rows(1, V) is rows[1]  # kept while the knots stay
    sol = solve_scattered(*rows, z, residual=True)
    Bs, Bt = (BSpline.design_matrix(u, k, 3).toarray() for u, k in ((x, U), (y, V)))
    A = (Bs[:, :, None] * Bt[:, None, :]).reshape(len(x), -1)  # scipy's tensor rows: the oracle
    c = np.linalg.lstsq(A, z, rcond=None)[0]
    assert np.allclose(np.asarray(sol.coefficients).reshape(-1, 1), c, atol=1e-10)
    assert kernels() is None or np.allclose(sol.residual, z - A @ c, atol=1e-10)
    assert held.rows(0, np.r_[U[:5], 0.3, U[5:]]) is not rows[0]  # a new knot: the rows anew


def test_the_span_energies_kept_between_rounds_are_the_naive_sums():
    from funcnets.surface.tolerance_scattered import PanelKnots

    rng = np.random.default_rng(5)
    x, y = rng.random((2, 2000))
    x[:50] = 0.5  # points on a knot belong to the span above it
    energy = rng.random(2000)
    kept = PanelKnots((x, y))
    U = np.r_[0, 0, 0, 0, 1, 1, 1, 1.0]
    for inner in ([0.5], [0.2, 0.5], [0.2, 0.5, 0.7, 0.9], [0.5, 0.9]):  # knots added, then some taken away
        U = np.r_[[0.0] * 4, inner, [1.0] * 4]
        edges, fpint, coord = kept._spans(0, U, energy)
        span = np.searchsorted(np.r_[inner], x, "right")  # the naive span of every point
        for j in range(len(edges) - 1):
            assert np.isclose(fpint[j], energy[span == j].sum(), rtol=1e-12)
            assert np.isclose(coord[j], (energy * x)[span == j].sum(), rtol=1e-12)


@pytest.mark.parametrize("mode", ["numpy", "numba"])
def test_the_span_indices_shifted_by_new_knots_are_the_naive_spans_on_either_path(monkeypatch, mode):
    from funcnets.bases.bspline_kernels import kernels
    from funcnets.surface.tolerance_scattered import PanelKnots

    if mode == "numba":
        pytest.importorskip("numba", reason="the compiled kernels need numba (funcnets[fast])")
        assert kernels().shift_spans  # the compiled shift, one pass for all of a round's new knots
    monkeypatch.setenv("FUNCNETS_KERNELS", mode)
    rng = np.random.default_rng(9)
    x = rng.random(500)
    x[:30] = 0.4  # on a new knot: the span above it
    panels, inner = PanelKnots((x, x)), np.empty(0)
    for added in ([0.4], [0.1, 0.7, 0.75], [], [0.05, 0.95]):  # a round adds 1, 3, none, 2 knots
        inner = np.sort(np.r_[inner, added])
        assert np.array_equal(panels._span_index(0, inner), np.searchsorted(inner, x, "right"))
