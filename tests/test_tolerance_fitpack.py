"""The surface rules of fit_surface(tolerance=) against FITPACK's own (surface/tolerance_grid.py,
surface/tolerance_scattered.py): RectBivariateSpline and SmoothBivariateSpline as the oracles."""

import warnings

import numpy as np
import pytest
from scipy.interpolate import BSpline, RectBivariateSpline, SmoothBivariateSpline

from funcnets.surface import fit_surface, tolerance
from funcnets.surface.problem import prepare_data
from funcnets.surface.tolerance_grid import GridRounds, _factor
from funcnets.surface.tolerance_scattered import PanelKnots


def franke(x, y):
    return (0.75 * np.exp(-((9 * x - 2) ** 2 + (9 * y - 2) ** 2) / 4)
            + 0.75 * np.exp(-(9 * x + 1) ** 2 / 49 - (9 * y + 1) / 10)
            + 0.5 * np.exp(-((9 * x - 7) ** 2 + (9 * y - 3) ** 2) / 4)
            - 0.2 * np.exp(-(9 * x - 4) ** 2 - (9 * y - 7) ** 2))


@pytest.mark.parametrize("tol", [0.02, 0.005, 0.001])
def test_grid_knots_are_those_of_regrid_and_no_more(tol, monkeypatch):
    s, t = np.linspace(0, 1, 80), np.linspace(0, 1, 90)
    S, T = np.meshgrid(s, t, indexing="ij")
    z = np.sin(6 * S) * np.cos(4 * T) + np.tanh(15 * (S + T - 1))
    rbs = RectBivariateSpline(s, t, z, s=tol**2 * z.size)  # FITPACK's fp <= s: the same RMS
    tx, ty = rbs.get_knots()
    surf = fit_surface(z[..., None], params=(s, t), tolerance=tol)  # the rule's knots or a uniform net: fewer
    assert surf.metadata["rms_error"] <= tol and np.prod(surf.size) <= (len(tx) - 4) * (len(ty) - 4)
    monkeypatch.setattr(tolerance, "_uniform", lambda *args: None)  # the rule alone: FITPACK's knots
    surf = fit_surface(z[..., None], params=(s, t), tolerance=tol)
    assert surf.metadata["rms_error"] <= tol
    for ours, theirs in zip(surf.knots, (tx, ty)):
        assert len(ours) <= len(theirs)
        assert np.all(np.isin(np.unique(ours), np.unique(theirs)))  # a prefix of FITPACK's knots: trimmed


def test_a_grid_round_is_the_least_squares_spline_with_its_knots():
    rng = np.random.default_rng(3)
    s, t = np.sort(rng.random(25)), np.linspace(0, 1, 20)
    s[0], s[-1] = 0.0, 1.0
    z = rng.standard_normal((25, 20, 2))
    U, V = np.r_[0, 0, 0, 0, 0.3, 0.31, 0.7, 1, 1, 1, 1], np.r_[0, 0, 0, 0.5, 1, 1, 1]
    C, R = GridRounds(prepare_data(z, params=(s, t)), (3, 2)).fit(U, V)
    Bs, Bt = BSpline.design_matrix(s, U, 3).toarray(), BSpline.design_matrix(t, V, 2).toarray()
    oracle = np.linalg.lstsq(np.kron(Bs, Bt), z.reshape(-1, 2), rcond=None)[0]
    assert np.allclose(C.reshape(-1, 2), oracle, atol=1e-9)
    assert np.allclose(R, z - np.einsum("ia,abd,jb->ijd", Bs, C, Bt), atol=1e-12)


def test_the_first_scattered_knot_is_surfits():
    rng = np.random.default_rng(0)
    x, y = rng.random((2, 4000))
    z = franke(x, y)
    cubic = np.r_[0, 0, 0, 0, 1, 1, 1, 1.0]
    A = np.einsum("na,nb->nab", BSpline.design_matrix(x, cubic, 3).toarray(),
                  BSpline.design_matrix(y, cubic, 3).toarray()).reshape(len(x), -1)
    r = z - A @ np.linalg.lstsq(A, z, rcond=None)[0]  # the bicubic polynomial's residual
    (axis, knot), = PanelKnots((x, y))((cubic, cubic), r**2, 1, (5, 5))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # surfit's warnings about its own s
        sbs = SmoothBivariateSpline(x, y, z, s=0.999 * np.sum(r**2), kx=3, ky=3)  # stops at one knot
    inner = [k[4:-4] for k in sbs.get_knots()]
    assert [len(k) for k in inner] == [1 if a == axis else 0 for a in (0, 1)]
    assert inner[axis][0] == pytest.approx(knot, abs=1e-12)


@pytest.mark.parametrize("n, seed, noise, tol", [(2000, 0, 0.0, 2e-3), (3000, 1, 0.01, 0.0105)])
def test_scattered_points_need_fewer_coefficients_than_smoothbivariatespline(n, seed, noise, tol):
    rng = np.random.default_rng(seed)
    x, y = rng.random((2, n))
    z = franke(x, y) + noise * rng.standard_normal(n)
    surf = fit_surface(z, params=(x, y), tolerance=tol)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sbs = SmoothBivariateSpline(x, y, z, s=tol**2 * n, kx=3, ky=3)
    tx, ty = sbs.get_knots()
    assert surf.metadata["rms_error"] <= tol
    assert np.prod(surf.size) < (len(tx) - 4) * (len(ty) - 4)


@pytest.mark.parametrize("interior", [0, 5, 30])
def test_a_grid_direction_condition_is_the_tensor_paths_estimate(interior):
    """The grid rounds' cond(B) is sqrt of the 1-norm condition of B^T B (the tensor path's estimate),
    within the estimate's factor 3 of numpy's exact value and never above it."""
    p = np.sort(np.random.default_rng(interior).uniform(0, 1, 200))
    knots = np.r_[[0.0] * 4, np.linspace(0, 1, interior + 2)[1:-1], [1.0] * 4]
    direction = _factor(p, knots, 3)
    B = direction.B.toarray()
    exact = np.sqrt(np.linalg.cond(B.T @ B, 1))
    assert exact / np.sqrt(3) <= direction.condition <= exact * (1 + 1e-9)
