"""Knot removal on unweighted grids (surface/knot_removal.py remove_grid_knots, surface/tolerance.py
_grid_removals): each price against a brute-force refit on scipy's design matrices (the Kronecker
design solved by numpy's lstsq), and the fits to a tolerance that use it."""

import numpy as np
import pytest
from scipy.interpolate import BSpline

from funcnets.surface import fit_surface, knot_removal, tolerance
from funcnets.surface.knot_removal import MARGIN, remove_grid_knots
from funcnets.surface.knots import uniform_knots
from funcnets.surface.tolerance_plots import plot_refinement
from test_tolerance_uniform import naive_energy, naive_smallest_uniform, terrain


def refit(s, t, z, U, V, p=3, q=3):
    """``(C, fp, Gs, Gt)``: the least-squares fit with knots U, V on the Kronecker design of scipy's B-splines."""
    Bs, Bt = BSpline.design_matrix(s, U, p).toarray(), BSpline.design_matrix(t, V, q).toarray()
    A = np.kron(Bs, Bt)  # rows (i, j), columns (a, b): C order
    C, *_ = np.linalg.lstsq(A, z.reshape(A.shape[0], -1), rcond=None)
    fp = float(np.sum((z.reshape(A.shape[0], -1) - A @ C) ** 2))
    return C.reshape(Bs.shape[1], Bt.shape[1], -1), fp, Bs.T @ Bs, Bt.T @ Bt


def wavy(n_s=34, n_t=29, seed=0):
    rng = np.random.default_rng(seed)
    s, t = np.sort(rng.random(n_s)), np.linspace(0, 1, n_t)
    s[0], s[-1] = 0.0, 1.0
    S, T = np.meshgrid(s, t, indexing="ij")
    z = np.stack([np.sin(5 * S) * np.cos(3 * T), np.tanh(8 * (S - T))], axis=-1) + 0.05 * rng.standard_normal(
        (n_s, n_t, 2))
    return s, t, z


def without(knots, x):
    return np.delete(knots, np.searchsorted(knots, x))


@pytest.mark.parametrize("degree", [(3, 3), (3, 2)])
def test_each_grid_removal_is_priced_at_the_energy_of_its_least_squares_refit(degree):
    s, t, z = wavy()
    p, q = degree
    U = np.r_[[0.0] * 4, 0.2, 0.4, 0.4, 0.55, 0.75, [1.0] * 4]  # a double knot: its null vector by an SVD
    V = np.r_[[0.0] * (q + 1), 0.3, 0.35, 0.7, [1.0] * (q + 1)]
    C, fp, Gs, Gt = refit(s, t, z, U, V, p, q)
    costs = knot_removal._grid_costs(C, *knot_removal._directions([Gs, Gt], degree), (U, V), degree, True, {})
    assert sorted((axis, x) for axis, x, _, _ in costs) == [(0, 0.2), (0, 0.4), (0, 0.55), (0, 0.75),
                                                           (1, 0.3), (1, 0.35), (1, 0.7)]
    for axis, x, cost, _ in costs:  # each against the refit without that knot (one copy of it)
        W = [U, V]
        W[axis] = without(W[axis], x)
        assert fp + cost == pytest.approx(refit(s, t, z, *W, p, q)[1], rel=1e-8)


def test_the_greedy_removal_ends_at_its_refits_energy_and_no_knot_more_can_go():
    s, t, z = wavy(seed=1)
    U = np.r_[[0.0] * 4, np.linspace(0.1, 0.9, 9), [1.0] * 4]
    V = np.r_[[0.0] * 4, np.linspace(0.15, 0.85, 6), [1.0] * 4]
    C, fp, Gs, Gt = refit(s, t, z, U, V)
    target = 1.15 * fp
    U2, V2, fp2, removed = remove_grid_knots((Gs, Gt), C, (U, V), (3, 3), fp, target)
    assert removed == (len(U) - len(U2)) + (len(V) - len(V2)) > 0
    assert set(U2) <= set(U) and set(V2) <= set(V)
    assert fp2 == pytest.approx(refit(s, t, z, U2, V2)[1], rel=1e-8)  # the carried fits are the refits
    assert fp2 <= target
    for axis, knots in enumerate((U2, V2)):  # the greedy stopped: every single removal more misses
        for x in np.unique(knots[4:-4]):
            W = [U2, V2]
            W[axis] = without(knots, x)
            assert refit(s, t, z, *W)[1] > (1 - MARGIN) * target


def test_a_removal_that_cannot_meet_keeps_the_knots():
    s, t, z = wavy(seed=2)
    U, V = np.r_[[0.0] * 4, 0.3, 0.6, [1.0] * 4], np.r_[[0.0] * 4, 0.5, [1.0] * 4]
    C, fp, Gs, Gt = refit(s, t, z, U, V)
    cheapest = min(refit(s, t, z, *W)[1] for W in ((without(U, 0.3), V), (without(U, 0.6), V), (U, without(V, 0.5))))
    out = remove_grid_knots((Gs, Gt), C, (U, V), (3, 3), fp, 0.5 * (fp + cheapest))
    assert out[3] == 0 and out[0] is U and out[1] is V and out[2] == fp


def ridge(n=200):
    s = t = np.linspace(0, 1, n)
    S, T = np.meshgrid(s, t, indexing="ij")
    return s, t, 0.2 * S + 0.1 * T + np.exp(-((S - 0.5 - 0.1 * T) / 0.02) ** 2)


def naive_rms(s, t, z, U, V):
    """The RMS error of the separable least-squares fit (numpy's lstsq on scipy's dense designs)."""
    Bs, Bt = BSpline.design_matrix(s, U, 3).toarray(), BSpline.design_matrix(t, V, 3).toarray()
    C = np.linalg.lstsq(Bt, np.linalg.lstsq(Bs, z, rcond=None)[0].T, rcond=None)[0].T
    return float(np.sqrt(np.mean((z - Bs @ C @ Bt.T) ** 2)))


def test_a_narrow_ridge_needs_three_times_fewer_coefficients_than_any_uniform_net():
    s, t, z = ridge()
    tol = 5e-3
    surf = fit_surface(z[..., None], params=(s, t), tolerance=tol)
    meta = surf.metadata["tolerance"]
    count = int(np.prod(surf.size))
    assert count <= 144 and meta["met"] and surf.metadata["rms_error"] <= tol
    assert meta["rounds"][-1].get("removed") and meta["rounds"][-1]["size"] == list(surf.size)
    assert naive_rms(s, t, z, *surf.knots) == pytest.approx(meta["error"], rel=1e-8)  # the priced error
    for M in range(4, 3 * count // 4 + 1):  # every uniform net of fewer than 3 times the coefficients misses
        N = (3 * count - 1) // M  # (its largest N for that M)
        if N >= 4:
            assert naive_rms(s, t, z, uniform_knots(M, 3), uniform_knots(min(N, len(t)), 3)) > tol, (M, N)


def test_the_grid_fit_keeps_the_rules_knots_where_none_can_go_and_weights_keep_the_trim():
    s = t = np.linspace(0, 1, 60)
    S, T = np.meshgrid(s, t, indexing="ij")
    z = np.tanh(20 * (S - 0.3)) + T
    surf = fit_surface(z[..., None], params=(s, t), tolerance=1e-3)  # docs/tolerance.md's front
    assert not any(r.get("removed") for r in surf.metadata["tolerance"]["rounds"])
    weighted = fit_surface(z[..., None], params=(s, t), tolerance=1e-3, weights=np.ones(z.shape))
    assert not any(r.get("removed") for r in weighted.metadata["tolerance"]["rounds"])


@pytest.mark.parametrize("seed, tol, start", [(1, 0.3, "uniform"), (5, 0.05, "rule")])
def test_removal_runs_from_the_uniform_net_and_from_the_rules_knots_and_the_fewer_win(seed, tol, start, monkeypatch):
    s, t, z = terrain(seed=seed)
    starts = []
    real = tolerance._grid_removals

    def spy(grid, best, ruled, *args):
        starts.append((best, ruled))
        return real(grid, best, ruled, *args)

    monkeypatch.setattr(tolerance, "_grid_removals", spy)
    surf = fit_surface(z[..., None], params=(s, t), tolerance=tol)
    (best, ruled), = starts
    uniform = best if ruled is None or best is not ruled else None
    assert uniform is not None  # a uniform net met with fewer coefficients than the rule's
    U, V = uniform[3]
    M, N = len(U) - 4, len(V) - 4
    assert np.allclose(U, uniform_knots(M, 3)) and np.allclose(V, uniform_knots(N, 3))
    assert np.prod(surf.size) < M * N and surf.metadata["rms_error"] <= tol  # the removal beats it
    assert np.prod(surf.size) <= naive_smallest_uniform(s, t, z, tol)[0]  # (every uniform net, the oracle's)
    came_from = uniform if start == "uniform" else ruled
    for knots, origin in zip(surf.knots, came_from[3]):  # the knots kept are a subset of where it started
        assert set(np.unique(knots)) <= set(np.unique(origin))
    assert np.sqrt(naive_energy(s, t, z, *surf.knots) / z.size) == pytest.approx(
        surf.metadata["tolerance"]["error"], rel=1e-8)


def test_the_picture_marks_uniform_tries_and_the_removal_apart_from_the_rounds():
    s, t, z = ridge(120)
    surf = fit_surface(z[..., None], params=(s, t), tolerance=5e-3)
    rounds = surf.metadata["tolerance"]["rounds"]
    fig = plot_refinement(surf)
    (panel,) = [ax for ax in fig.axes if ax.get_title() == "error per round"]
    labels = {line.get_label(): line for line in panel.get_lines()}
    kinds = {"uniform nets tried": [r for r in rounds if r.get("uniform")],
             "knots removed": [r for r in rounds if r.get("removed")]}
    for label, chosen in kinds.items():
        assert chosen and label in labels
        assert sorted(labels[label].get_ydata()) == sorted(r["error"] for r in chosen)
    rule = labels["rounds"].get_ydata()
    assert len(rule) == len(rounds) - sum(len(c) for c in kinds.values())


def test_a_band_factor_without_its_condition_estimate_solves_alike_and_says_when_not_definite():
    import scipy.sparse as sp

    from funcnets.learn.tensor._grid import BandCholesky

    G = sp.csr_array(np.diag(np.full(6, 4.0)) + np.diag(np.ones(5), 1) + np.diag(np.ones(5), -1))
    rhs = np.arange(12.0).reshape(6, 2)
    quick, full = BandCholesky(G, estimate=False), BandCholesky(G)
    assert quick.definite and np.isnan(quick.condition) and np.isfinite(full.condition)
    assert np.allclose(quick.solve(rhs), np.linalg.solve(G.toarray(), rhs), rtol=0, atol=1e-13)
    assert not BandCholesky(sp.csr_array(G.toarray() - 5 * np.eye(6)), estimate=False).definite
