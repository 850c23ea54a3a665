"""Uniform nets beside FITPACK's grid rule (surface/tolerance_grid.py smallest_uniform, GridRounds.energy;
surface/tolerance.py _uniform): a grid fit to a tolerance never has more coefficients than the smallest
uniform net meeting it, against a naive search with scipy's B-spline design matrices and numpy's lstsq."""

import itertools

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.interpolate import BSpline

from funcnets.learn.tensor._grid import BandCholesky
from funcnets.surface import fit_surface
from funcnets.surface.knots import uniform_knots
from funcnets.surface.problem import prepare_data
from funcnets.surface.tolerance_grid import GridRounds, smallest_uniform


def terrain(n_s=40, n_t=46, seed=0):
    """Detail everywhere: a sum of random waves (no feature a rule's knots could go after)."""
    rng = np.random.default_rng(seed)
    s, t = np.linspace(0, 1, n_s), np.linspace(0, 1, n_t)
    S, T = np.meshgrid(s, t, indexing="ij")
    z = sum(rng.standard_normal() * np.sin(rng.uniform(2, 14) * S + rng.uniform(2, 14) * T + rng.uniform(0, 6))
            for _ in range(12))
    return s, t, z


def naive_energy(s, t, z, U, V, p=3, q=3):
    """The least-squares residual energy with knots U, V: separable lstsq on scipy's dense designs."""
    Bs, Bt = BSpline.design_matrix(s, U, p).toarray(), BSpline.design_matrix(t, V, q).toarray()
    C = np.linalg.lstsq(Bt, np.linalg.lstsq(Bs, z, rcond=None)[0].T, rcond=None)[0].T
    return float(np.sum((z - Bs @ C @ Bt.T) ** 2))


def naive_smallest_uniform(s, t, z, tol):
    """The fewest coefficients of any uniform M x N net (every pair) whose RMS error is at most tol."""
    best = None
    for M, N in itertools.product(range(4, len(s) + 1), range(4, len(t) + 1)):
        if best is not None and M * N >= best[0]:
            continue
        rms = np.sqrt(naive_energy(s, t, z, uniform_knots(M, 3), uniform_knots(N, 3)) / z.size)
        if rms <= tol:
            best = (M * N, M, N)
    return best


@pytest.mark.parametrize("seed, tol", [(0, 0.3), (0, 0.1), (1, 0.2), (2, 0.05)])
def test_never_more_coefficients_than_the_smallest_uniform_net(seed, tol):
    s, t, z = terrain(seed=seed)
    surf = fit_surface(z[..., None], params=(s, t), tolerance=tol)
    count, M, N = naive_smallest_uniform(s, t, z, tol)
    assert surf.metadata["rms_error"] <= tol
    assert np.prod(surf.size) <= count, (surf.size, (M, N))


def test_the_energy_without_the_residual_is_the_least_squares_energy():
    rng = np.random.default_rng(4)
    s, t = np.sort(rng.random(30)), np.linspace(0, 1, 24)
    s[0], s[-1] = 0.0, 1.0
    z = 100 + rng.standard_normal((30, 24, 2))  # a large mean: taken out before the energy's difference
    rounds = GridRounds(prepare_data(z, params=(s, t)), (3, 2))
    for U, V in [(np.r_[0, 0, 0, 0, 0.3, 0.31, 0.7, 1, 1, 1, 1], np.r_[0, 0, 0, 0.5, 1, 1, 1]),
                 (uniform_knots(9, 3), uniform_knots(7, 2)), (uniform_knots(9, 3), np.r_[0, 0, 0, 0.5, 1, 1, 1])]:
        oracle = sum(naive_energy(s, t, z[..., k], U, V, 3, 2) for k in range(2))
        assert rounds.energy(U, V) == pytest.approx(oracle, rel=1e-9)
        assert rounds.energy(U, V) == pytest.approx(np.sum(rounds.fit(U, V)[1] ** 2), rel=1e-9)
    gap = np.r_[0, 0, 0, 0, 0.5, 0.5001, 1, 1, 1, 1]  # a knot span without data: not trusted
    assert GridRounds(prepare_data(z, params=(np.linspace(0, 0.4, 30), t)), (3, 2)).energy(gap, V) is None


def test_the_uniform_tries_are_rounds_and_the_chosen_net_is_one_of_them():
    s, t, z = terrain()
    tol = 0.1
    surf = fit_surface(z[..., None], params=(s, t), tolerance=tol)
    meta = surf.metadata["tolerance"]
    uniform = [r for r in meta["rounds"] if r.get("uniform")]
    assert uniform and all(r["n_coefficients"] == r["size"][0] * r["size"][1] for r in uniform)
    for r in uniform[:3]:
        M, N = r["size"]
        oracle = np.sqrt(naive_energy(s, t, z, uniform_knots(M, 3), uniform_knots(N, 3)) / z.size)
        assert r["error"] == pytest.approx(oracle, rel=1e-9)
    chosen = [r for r in uniform if r["size"] == list(surf.size)]
    assert chosen and chosen[0]["error"] <= tol and meta["met"]
    assert meta["error"] == pytest.approx(surf.metadata["rms_error"], rel=1e-9)
    assert np.allclose(surf.knots[0], uniform_knots(surf.size[0], 3))
    assert np.allclose(surf.knots[1], uniform_knots(surf.size[1], 3))
    assert "uniform" in str(surf.summary())


def test_a_max_norm_tries_uniform_nets_by_their_residual():
    s, t, z = terrain()
    surf = fit_surface(z[..., None], params=(s, t), tolerance=0.3, norm="max")
    rounds = surf.metadata["tolerance"]["rounds"]
    assert surf.metadata["max_error"] <= 0.3 and any(r.get("uniform") for r in rounds)


def test_weights_or_starting_knots_keep_the_rule_alone():
    s, t, z = terrain()
    plain = fit_surface(z[..., None], params=(s, t), tolerance=0.1)
    assert any(r.get("uniform") for r in plain.metadata["tolerance"]["rounds"])
    w = np.ones(z.shape)
    w[:5] = 2.0
    weighted = fit_surface(z[..., None], params=(s, t), tolerance=0.1, weights=w)  # the non-separable solve
    assert weighted.metadata["tolerance"]["met"]
    assert not any(r.get("uniform") for r in weighted.metadata["tolerance"]["rounds"])
    started = fit_surface(z[..., None], params=(s, t), tolerance=0.1, knots=(np.r_[0.5], np.r_[0.5]))
    assert not any(r.get("uniform") for r in started.metadata["tolerance"]["rounds"])
    assert 0.5 in started.knots[0] and 0.5 in started.knots[1]


def test_the_search_finds_the_fewest_of_a_model_error_and_fits_each_net_once():
    calls = []

    def error(M, N):
        calls.append((M, N))
        return 30.0 / M**1.5 + 20.0 / N**1.5 + (np.inf if M == 7 and N == 7 else 0.0)

    tol = 0.8
    net = smallest_uniform(lambda M, N: (lambda e: None if np.isinf(e) else e)(error(M, N)), tol, 10**6,
                           (4, 4), (200, 200))
    exhaustive = min((M * N, M, N) for M in range(4, 201) for N in range(4, 201)
                     if 30.0 / M**1.5 + 20.0 / N**1.5 <= tol)
    assert net[0] * net[1] == exhaustive[0]
    assert len(calls) == len(set(calls)) and len(calls) < 30
    assert smallest_uniform(error, tol, exhaustive[0], (4, 4), (200, 200)) is None  # nothing below the bound


@pytest.mark.parametrize("M", [9, 40])  # a dense factor (few functions) and a banded one
def test_the_energy_by_one_substitution_a_direction_is_the_least_squares_energy(M):
    rng = np.random.default_rng(5)
    s, t = np.linspace(0, 1, 90), np.sort(rng.random(70))
    t[0], t[-1] = 0.0, 1.0
    z = rng.standard_normal((90, 70, 1)) + 3 * np.sin(7 * s)[:, None, None]
    U, V = uniform_knots(M, 3), uniform_knots(30, 3)
    oracle = naive_energy(s, t, z[..., 0], U, V)
    assert GridRounds(prepare_data(z, params=(s, t)), (3, 3)).energy(U, V) == pytest.approx(oracle, rel=1e-9)


def test_the_forward_substitution_gives_the_quadratic_form_of_the_gram_inverse():
    B = BSpline.design_matrix(np.linspace(0, 1, 300), uniform_knots(150, 3), 3)
    G = (B.T @ B).toarray()
    h = np.random.default_rng(6).standard_normal((150, 3))
    L = BandCholesky(sp.csr_array(G))
    assert np.allclose(np.sum(L.forward(h.copy()) ** 2, axis=0), np.einsum("ir,ir->r", h, np.linalg.solve(G, h)), rtol=1e-10)
