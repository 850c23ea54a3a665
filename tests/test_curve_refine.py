"""fit_curve(tolerance=): FITPACK's knots on one banded least-squares solve a round (surface/curve_refine.py)."""

import numpy as np
import pytest
from scipy.interpolate import make_lsq_spline, make_splprep, make_splrep

import funcnets as fn
from funcnets.surface import fit_curve, tolerance
from funcnets.surface.curve_refine import BandedCurveFit, fitpack_knots, span_energies


def splrep_data():
    x = np.linspace(0, 2 * np.pi + 0.1, 71)  # scipy's test_splrep data
    return x, np.sin(x), x / x[-1]


def kink():
    u = np.linspace(0, 1, 400)
    return u, np.abs(u - 0.4) + 0.3 * np.sin(6 * u) + 0.01 * np.random.default_rng(1).standard_normal(u.size)


@pytest.mark.parametrize("s", [1e-2, 1e-4, 1e-6])
def test_scipys_splrep_data_need_no_more_knots_than_make_splrep(s):
    x, y, u = splrep_data()
    curve = fit_curve(y, params=u, tolerance=s, norm="sse")
    spline = make_splrep(x, y, s=s)
    assert np.sum((curve(u)[:, 0] - y) ** 2) <= s
    assert curve.size - 4 <= len(spline.t) - 8
    lsq = make_lsq_spline(u, y, curve.knots, 3)  # the oracle: least squares with those knots
    assert np.allclose(curve.control_points[:, 0], lsq.c, rtol=0, atol=1e-9)
    assert curve.metadata["tolerance"]["error"] == pytest.approx(np.sum((lsq(u) - y) ** 2), rel=1e-9)


@pytest.mark.parametrize("s", [0.1, 0.05, 0.04])
def test_the_knots_of_a_noisy_kink_are_fitpacks(s):
    u, y = kink()
    curve = fit_curve(y, params=u, tolerance=s, norm="sse")
    spline = make_splrep(u, y, s=s)
    assert np.sum((curve(u)[:, 0] - y) ** 2) <= s
    assert np.allclose(curve.knots, spline.t, atol=1e-12)  # fpknot's knots, in the same number


def test_the_rounds_run_no_public_fit(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a round ran the public fit")

    monkeypatch.setattr(tolerance, "fit_data", refuse)
    u, y = kink()
    curve = fit_curve(y, params=u, tolerance=0.05, norm="sse")
    assert curve.metadata["tolerance"]["met"]


def test_weights_and_points_in_the_plane_match_the_weighted_least_squares_oracle():
    u = np.linspace(0, 1, 300)
    X = np.c_[np.cos(3 * u), np.sin(5 * u) + np.abs(u - 0.6)]
    w = 1.0 + 3.0 * (u > 0.5)
    curve = fit_curve(X, params=u, weights=w, tolerance=2e-3)
    dist2 = np.sum((curve(u) - X) ** 2, axis=1)
    assert np.sqrt(np.sum(w * dist2) / w.sum()) <= 2e-3
    lsq = make_lsq_spline(u, X, curve.knots, 3, w=np.sqrt(w))  # scipy's w multiplies the residual
    assert np.allclose(curve.control_points, lsq.c, rtol=0, atol=1e-9)
    spline, _ = make_splprep(list(X.T), u=u, w=np.sqrt(w), s=2e-3**2 * w.sum())  # parcur: the same condition
    assert np.allclose(curve.knots, spline.t, atol=1e-12)


def test_norm_max_bounds_the_largest_distance():
    u = np.linspace(0, 1, 500)
    y = np.tanh(40 * (u - 0.3))
    curve = fit_curve(y, params=u, tolerance=1e-3, norm="max")
    assert np.max(np.abs(curve(u)[:, 0] - y)) <= 1e-3
    assert curve.metadata["max_error"] <= 1e-3


def test_the_size_cap_and_the_round_limit_stop_with_the_best_curve_and_a_warning():
    u, y = kink()
    with pytest.warns(fn.ToleranceWarning, match=r"size limit 6 \(size=\) with an error of [0-9.e-]+ at 6 control points"):
        capped = fit_curve(y, params=u, tolerance=0.011, size=6)
    assert capped.size == 6 and not capped.metadata["tolerance"]["met"]
    with pytest.warns(fn.ToleranceWarning, match="limit of 2 rounds"):
        short = fit_curve(y, params=u, tolerance=0.011, max_rounds=2)
    assert [r["size"] for r in short.metadata["tolerance"]["rounds"]] == [4, 5]


def test_the_banded_solve_is_the_dense_least_squares_solution():
    rng = np.random.default_rng(3)
    s = np.sort(rng.random(120))
    s[0], s[-1] = 0.0, 1.0
    X, w = rng.standard_normal((120, 2)), rng.random(120) + 0.1
    U = np.r_[0, 0, 0, 0.2, 0.21, 0.7, 1, 1, 1]
    P, fitted = BandedCurveFit(s, X, w, 2)(U)
    from scipy.interpolate import BSpline

    B = BSpline.design_matrix(s, U, 2).toarray()
    dense = np.linalg.lstsq(B * np.sqrt(w)[:, None], X * np.sqrt(w)[:, None], rcond=None)[0]
    assert np.allclose(P, dense, rtol=0, atol=1e-10) and np.allclose(fitted, B @ dense, rtol=0, atol=1e-10)


def fpcurf_fpint(x, energy, edges):
    """fpint as FITPACK's fpcurf (and fpgrre, per grid line) sums it, point by point: the first point at or
    past each interior knot gives half its energy to the span below (transcribed loop, the oracle)."""
    inner, l, fpart, fpint = list(edges[1:-1]), 0, 0.0, []
    for xi, term in zip(x, energy):
        new = l < len(inner) and xi >= inner[l]
        l += new
        fpart += term
        if new:
            fpint.append(fpart - term / 2)
            fpart = term / 2
    return fpint + [fpart]


def fpsurf_fpint(x, energy, edges):
    """fpint as FITPACK's fpsurf sums it: each point in the span fporde puts it in (a point on a knot above)."""
    fpint = [0.0] * (len(edges) - 1)
    for xi, term in zip(x, energy):
        fpint[sum(xi >= knot for knot in edges[1:-1])] += term
    return fpint


@pytest.mark.parametrize("mode", ["numpy", "auto"])
def test_span_energies_with_coord_are_fpsurfs_sums_on_either_path(monkeypatch, mode):
    monkeypatch.setenv("FUNCNETS_KERNELS", mode)  # auto: the compiled sums at these 3000 points, where numba is
    rng = np.random.default_rng(8)
    u, e = rng.random(3000), rng.random(3000)
    u[:40] = 0.25  # on a knot: the span above
    edges = np.array([0.0, 0.25, 0.6, 0.61, 1.0])
    fpint, coord = span_energies(u, e, edges, split=False, coord=True)
    assert np.allclose(fpint, fpsurf_fpint(u, e, edges), rtol=1e-12, atol=0)
    assert np.allclose(coord, fpsurf_fpint(u, e * u, edges), rtol=1e-12, atol=0)
    span = np.searchsorted(edges[1:-1], u, "right")  # the compiled sums are bincount's, in its order
    assert np.array_equal(fpint, np.bincount(span, e, minlength=4))
    assert np.array_equal(coord, np.bincount(span, e * u, minlength=4))
    assert np.array_equal(span_energies(u, e, edges, split=False), fpint)
    with pytest.raises(ValueError, match="without split"):
        span_energies(u, e, edges, coord=True)


def test_span_energies_are_fitpacks_fpint_against_its_loops():
    rng = np.random.default_rng(4)
    s = np.sort(np.r_[0.0, rng.random(50), 0.25, 0.25, 1.0])  # two points on the knot 0.25; 0.6 between points
    e = rng.random(s.size)
    edges = np.array([0.0, 0.25, 0.6, 1.0])
    assert np.allclose(span_energies(s, e, edges), fpcurf_fpint(s, e, edges), rtol=0, atol=1e-12)
    assert np.allclose(span_energies(s, e, edges, split=False), fpsurf_fpint(s, e, edges), rtol=0, atol=1e-12)
    shuffled = rng.permutation(s.size)  # the scattered rule's points come in any order
    assert np.allclose(span_energies(s[shuffled], e[shuffled], edges, split=False), fpsurf_fpint(s, e, edges),
                       rtol=0, atol=1e-12)
    assert np.isclose(sum(span_energies(s, e, edges)), e.sum())  # every point's energy counted once
    distinct = np.unique(s)
    new = fitpack_knots(edges, distinct, np.array([0.0, 5.0, 1.0]), 1, 10)
    inside = distinct[(distinct > 0.25) & (distinct < 0.6)]
    assert new == [inside[len(inside) // 2]]  # the upper middle parameter of the span of most energy
