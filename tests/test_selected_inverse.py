"""The band of the inverse of a banded SPD matrix, and the banded GCV search that uses it."""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from funcnets.bases import BSpline
from funcnets.errors import FitError
from funcnets.learn.smoothing import _search as tensor_gcv
from funcnets.learn.tensor import _solve as tensor_normal
from funcnets.learn.roughness import thin_plate_penalty
from funcnets.learn.selected_inverse import bandwidth, inverse_band, trace_of_product, upper_band
from funcnets.learn.tensor_normal import solve_tensor_normal, tensor_normal_equations


def banded_spd(K, b, seed):
    rng = np.random.default_rng(seed)
    A = np.zeros((K, K))
    for k in range(min(b, K - 1) + 1):
        v = rng.standard_normal(K - k)
        A += np.diag(v, k) + (np.diag(v, -k) if k else 0)
    return A + np.eye(K) * (np.abs(A).sum(axis=1).max() + 0.1)


@settings(max_examples=40, deadline=None)
@given(K=st.integers(1, 40), b=st.integers(0, 45), seed=st.integers(0, 2**16),
       block=st.none() | st.integers(1, 50))
def test_the_band_of_the_inverse_equals_the_dense_inverse(K, b, seed, block):
    A = banded_spd(K, b, seed)
    w = bandwidth(A)
    assert w == min(b, K - 1) and bandwidth(sp.csr_array(A)) == w
    band = upper_band(A, w)
    np.testing.assert_array_equal(band, upper_band(sp.csr_array(A), w))
    Z, inverse = inverse_band(sla.cholesky_banded(band), block), np.linalg.inv(A)
    for k in range(w + 1):
        np.testing.assert_allclose(Z[w - k, k:], np.diagonal(inverse, k), rtol=1e-9, atol=1e-12)
    B = banded_spd(K, w, seed + 1)
    assert trace_of_product(Z, upper_band(B, w)) == pytest.approx(np.trace(inverse @ B), rel=1e-9)


def _problem(M, n, seed=0, order=2):
    rng = np.random.default_rng(seed)
    u, v = rng.random(n), rng.random(n)
    basis = BSpline(M, domain=(0, 1))
    z = np.sin(3 * u) * np.cos(2 * v) + 0.05 * rng.standard_normal(n)
    return tensor_normal_equations(basis.design_matrix(u), basis.design_matrix(v), z), \
        thin_plate_penalty(basis, basis, order=order)


def test_banded_gcv_equals_the_dense_search(monkeypatch):
    normal, P = _problem(16, 3000)
    dense_weight, dense = tensor_gcv.choose_weight(normal, P)
    monkeypatch.setattr(tensor_gcv, "BANDED_ABOVE", 0)
    weight, banded = tensor_gcv.choose_weight(normal, P)
    assert weight == pytest.approx(dense_weight, rel=2e-2)  # each searches to its own tolerance
    assert banded["gcv"] == pytest.approx(dense["gcv"], rel=1e-6)  # the curve is flat there
    assert banded["edf"] == pytest.approx(dense["edf"], rel=1e-2)
    # the banded curve at the dense weight is the dense curve's point
    curve = tensor_gcv._banded(normal, P, "gcv")
    score, edf = curve.gcv(dense_weight / curve.s)
    assert score[0] == pytest.approx(dense["gcv"], rel=1e-7) and edf[0] == pytest.approx(dense["edf"], rel=1e-7)


def test_reml_and_constrained_gcv_beyond_the_dense_limit_are_refused_early():
    normal, P = _problem(64, 12000)  # 4096 coefficients
    with pytest.raises(FitError, match="REML is limited to 4000"):
        tensor_gcv.choose_weight(normal, P, criterion="reml")
    with pytest.raises(FitError, match="with equality constraints is limited to 4000"):
        tensor_gcv.choose_weight(normal, P, constraints=(np.eye(1, 4096), np.zeros(1)))


def test_a_fixed_weight_reports_its_edf_above_the_dense_size():
    normal, P = _problem(24, 3000)  # 576 coefficients: the banded inverse
    assert 576 > tensor_normal._DENSE_LIMIT
    sol = solve_tensor_normal(normal, penalty=(P, 1e-3))
    A = normal.G.toarray() + 1e-3 * P.toarray()
    assert sol.smoothing["edf"] == pytest.approx(np.trace(np.linalg.solve(A, normal.G.toarray())), rel=1e-9)


def test_fit_surface_chooses_a_weight_by_gcv_above_the_dense_size():
    """46 x 46 = 2116 coefficients: GCV on banded factorizations, through the surface API."""
    from funcnets.surface import fit_surface

    rng = np.random.default_rng(3)
    x, y = rng.random((2, 6000))
    x, y = np.r_[x, 0, 1, 0, 1], np.r_[y, 0, 0, 1, 1]
    truth = np.sin(3 * x) * np.cos(2 * y)
    surf = fit_surface(np.c_[x, y, truth + 0.05 * rng.standard_normal(len(x))], params="xy", size=46,
                       smoothing="gcv")
    meta = surf.metadata
    assert 46 * 46 > tensor_gcv.BANDED_ABOVE and 3 < meta["edf"] < 200 and meta["smoothing"] > 0
    X, Y = (a.ravel() for a in np.meshgrid(np.linspace(0, 1, 41), np.linspace(0, 1, 41)))
    error = surf.at_xy(X, Y)[:, 2] - np.sin(3 * X) * np.cos(2 * Y)
    assert np.sqrt(np.mean(error**2)) < 0.02  # the noise is 0.05; an unsmoothed 46 x 46 net follows it
