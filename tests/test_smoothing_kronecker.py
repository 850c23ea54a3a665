"""The banded GCV search of gridded data: a Kronecker surrogate locates, the exact curve decides.

Oracles: for a Kronecker-sum penalty ``Ps (x) Gt + Gs (x) Pt`` the surrogate is
the exact Demmler-Reinsch curve (checked against the dense hat matrix); on a
gridded problem above the banded threshold the chosen weight is a minimum of
the exact GCV curve (the exact score, from dense solves, rises at weights 0.5 %
and 5 % either side) and the same, to 1e-3, as the grid-and-refine search that
runs where there is no Kronecker structure; the factorizations it takes are
counted (fewer than the grid's).
"""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.interpolate import BSpline as ScipyBSpline

from funcnets.bases import BSpline
from funcnets.learn.smoothing import LAMBDA_GRID, choose_weight, thin_plate_penalty
from funcnets.learn.smoothing import _kronecker, _search
from funcnets.learn.smoothing._kronecker import KroneckerSurrogate, kronecker_factors
from funcnets.learn.tensor import grid_normal_equations


def _grid_problem(M, N, seed=0, n_s=None, n_t=None):
    rng = np.random.default_rng(seed)
    bs, bt = BSpline(M, domain=(0, 1)), BSpline(N, domain=(0, 1))
    u = np.linspace(0, 1, n_s or 2 * M + 3)
    v = np.linspace(0, 1, n_t or 2 * N + 5)
    Bs = ScipyBSpline.design_matrix(u, np.asarray(bs.knots), 3).toarray()
    Bt = ScipyBSpline.design_matrix(v, np.asarray(bt.knots), 3).toarray()
    z = np.sin(1 + 3 * u)[:, None] * np.cos(4 * v)[None, :] + 0.1 * rng.standard_normal((len(u), len(v)))
    return bs, bt, Bs, Bt, z, grid_normal_equations(Bs, Bt, z)


def _dense_gcv(normal, P, lam):
    G, h = normal.G.toarray(), normal.h
    A = G + lam * (P.toarray() if sp.issparse(P) else P)
    c = np.linalg.solve(A, h)
    rss = float(np.sum(normal.bb) - 2 * np.sum(c * h) + np.sum(c * (G @ c)))
    edf = float(np.trace(np.linalg.solve(A, G)))
    return normal.n_data * rss / (normal.n_data - edf) ** 2, edf


def test_the_factors_of_a_grid_normal_matrix():
    *_, normal = _grid_problem(7, 9)
    Gs, Gt = kronecker_factors(normal.G, (7, 9))
    np.testing.assert_allclose(np.kron(Gs, Gt), normal.G.toarray(), rtol=0, atol=1e-13 * normal.G.max())
    scattered = normal.G.toarray() + 1e-3 * np.diag(np.arange(63.0))  # not a Kronecker product any more
    assert kronecker_factors(sp.csr_array(scattered), (7, 9)) is None


def test_the_surrogate_is_exact_for_a_kronecker_sum_penalty():
    _, _, Bs, Bt, z, normal = _grid_problem(8, 6, n_s=20, n_t=17)
    Gs, Gt = kronecker_factors(normal.G, (8, 6))
    Ds, Dt = np.diff(np.eye(8), 2, axis=0), np.diff(np.eye(6), 2, axis=0)
    P = np.kron(Ds.T @ Ds, Gt) + np.kron(Gs, Dt.T @ Dt)  # diagonal in the per-direction eigenbases
    s = np.trace(normal.G.toarray()) / np.trace(P)
    surrogate = KroneckerSurrogate(Gs, Gt, sp.csr_array(P), normal.h, normal.bb, normal.n_data, s)
    for L in (1e-6, 1e-3, 0.1, 10.0):
        score, _, edf = surrogate.gcv(L)
        expected, expected_edf = _dense_gcv(normal, P, L * s)
        assert score[0] == pytest.approx(expected, rel=1e-9)
        assert edf[0] == pytest.approx(expected_edf, rel=1e-10)


@pytest.fixture
def banded_grid(monkeypatch):
    """A 13 x 12 grid problem searched on banded factorizations (the threshold lowered to 100)."""
    monkeypatch.setattr(_search, "BANDED_ABOVE", 100)
    bs, bt, Bs, Bt, z, normal = _grid_problem(13, 12, seed=3)
    return normal, thin_plate_penalty(bs, bt, 2)


def test_the_banded_grid_search_finds_the_exact_minimum(banded_grid, monkeypatch):
    normal, P = banded_grid
    calls = []
    original = _search._BandedCurve._at

    def counted(self, L):
        if float(L) not in self._points:
            calls.append(L)
        return original(self, L)

    monkeypatch.setattr(_search._BandedCurve, "_at", counted)
    weight, info = choose_weight(normal, P)
    assert len(calls) < len(LAMBDA_GRID[::4])  # the grid alone took 21 factorizations
    score, edf = _dense_gcv(normal, P, weight)
    assert info["gcv"] == pytest.approx(score, rel=1e-9) and info["edf"] == pytest.approx(edf, rel=1e-9)
    for factor in (0.95, 0.995, 1.005, 1.05):
        assert _dense_gcv(normal, P, weight * factor)[0] >= score * (1 - 1e-12)
    monkeypatch.setattr(_search, "locate", lambda *args: None)  # no surrogate: the grid, then the refinement
    grid_weight, grid_info = choose_weight(normal, P)
    assert grid_weight == pytest.approx(weight, rel=1e-3)
    assert len(grid_info["weights"]) > len(info["weights"])


def test_a_grid_with_an_empty_knot_span_is_searched_on_the_grid(banded_grid, monkeypatch):
    """Gs singular (no grid line in some knot spans): no surrogate, and the penalty fixes what the data
    leave free, so the grid search still chooses a weight, the exact minimum of its refinement."""
    bs, bt = BSpline(13, domain=(0, 1)), BSpline(12, domain=(0, 1))
    u = np.r_[np.linspace(0, 0.3, 12), np.linspace(0.7, 1, 12)]
    v = np.linspace(0, 1, 31)
    Bs = ScipyBSpline.design_matrix(u, np.asarray(bs.knots), 3).toarray()
    Bt = ScipyBSpline.design_matrix(v, np.asarray(bt.knots), 3).toarray()
    z = np.sin(1 + 3 * u)[:, None] * np.cos(4 * v)[None, :] + 0.1 * np.random.default_rng(5).standard_normal((24, 31))
    normal = grid_normal_equations(Bs, Bt, z)
    assert np.linalg.matrix_rank(Bs.T @ Bs) < 13
    P = thin_plate_penalty(bs, bt, 2)
    assert _kronecker.locate(_search._banded(normal, P, "gcv"), LAMBDA_GRID, P) is None
    weight, info = choose_weight(normal, P)
    score, edf = _dense_gcv(normal, P, weight)
    assert info["gcv"] == pytest.approx(score, rel=1e-9) and info["edf"] == pytest.approx(edf, rel=1e-9)
    for factor in (0.99, 1.01):
        assert _dense_gcv(normal, P, weight * factor)[0] >= score * (1 - 1e-12)
