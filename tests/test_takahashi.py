"""The compiled Takahashi recurrence against the numpy one and the dense inverse, and its switch."""

import numpy as np
import pytest
import scipy.linalg as sla

from funcnets.bases import bspline_kernels as bk
from funcnets.errors import ParameterError
from funcnets.learn.smoothing import _search, _takahashi
from funcnets.learn.smoothing._selected_inverse import inverse_band, upper_band
from test_selected_inverse import _problem, banded_spd


def _dense_band(K, b, seed):
    """``(A, U)``: a banded SPD matrix of bandwidth ``b`` and its upper band Cholesky factor."""
    A = banded_spd(K, b, seed)
    return A, sla.cholesky_banded(upper_band(A, b))


def _assert_band_of(Z, inverse, b, rtol):
    for k in range(b + 1):
        np.testing.assert_allclose(Z[b - k, k:], np.diagonal(inverse, k), rtol=rtol, atol=1e-14)


@pytest.mark.parametrize("K, b, block", [(1, 0, None), (2, 1, None), (30, 0, None), (40, 5, 1), (60, 59, None),
                                         (200, 17, 7), (300, 40, None), (333, 64, 100), (1200, 60, None)])
def test_the_compiled_recurrence_equals_the_numpy_one_and_the_dense_inverse(monkeypatch, K, b, block):
    pytest.importorskip("numba")
    A, U = _dense_band(K, b, seed=K + b)
    monkeypatch.setenv(bk.ENV_VAR, "numba")
    compiled = inverse_band(U, block)
    monkeypatch.setenv(bk.ENV_VAR, "numpy")
    numpy_path = inverse_band(U, block)
    inverse = np.linalg.inv(A)
    _assert_band_of(compiled, inverse, b, rtol=1e-10)
    for k in range(b + 1):  # the two paths to rounding
        np.testing.assert_allclose(compiled[b - k, k:], numpy_path[b - k, k:], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("K, b, block", [(1, 0, 4), (6, 2, 2), (12, 11, 5), (20, 3, 32), (25, 4, 1)])
def test_the_recurrence_as_plain_python_equals_the_dense_inverse(K, b, block):
    """The loop nest that numba compiles, run by Python itself (as where numba is missing)."""
    A, U = _dense_band(K, b, seed=3 * K + b)
    Z = _takahashi.band_recurrence(np.asfortranarray(U).T, block).T
    _assert_band_of(Z, np.linalg.inv(A), b, rtol=1e-10)


def test_auto_compiles_from_min_unknowns_and_numpy_never(monkeypatch):
    pytest.importorskip("numba")
    monkeypatch.setenv(bk.ENV_VAR, "auto")
    assert _takahashi.compiled(_takahashi.MIN_UNKNOWNS - 1) is None
    assert _takahashi.compiled(_takahashi.MIN_UNKNOWNS) is not None
    monkeypatch.setenv(bk.ENV_VAR, "numba")
    assert _takahashi.compiled(1) is not None
    monkeypatch.setenv(bk.ENV_VAR, "numpy")
    assert _takahashi.compiled(10**6) is None


def test_numba_asked_for_but_missing_says_what_to_install(monkeypatch):
    monkeypatch.setattr(_takahashi, "_jit", lambda: None)  # as where numba cannot be imported
    monkeypatch.setattr(bk, "_load", lambda: None)
    monkeypatch.setenv(bk.ENV_VAR, "numba")
    with pytest.raises(ParameterError, match=r"numba cannot be imported.*funcnets\[fast\]"):
        inverse_band(_dense_band(5, 1, 0)[1])
    monkeypatch.setenv(bk.ENV_VAR, "auto")  # auto falls back to numpy
    A, U = _dense_band(1500, 2, 0)
    _assert_band_of(inverse_band(U), np.linalg.inv(A), 2, rtol=1e-10)


def test_the_banded_gcv_search_chooses_the_same_weight_on_both_paths(monkeypatch):
    pytest.importorskip("numba")
    normal, P = _problem(46, 6000)  # 2116 unknowns: the banded search
    assert normal.G.shape[0] > _search.BANDED_ABOVE
    found = {}
    for mode in ("numba", "numpy"):
        monkeypatch.setenv(bk.ENV_VAR, mode)
        found[mode] = _search.choose_weight(normal, P)
    (w1, info1), (w2, info2) = found["numba"], found["numpy"]
    assert w1 == pytest.approx(w2, rel=1e-9)
    assert info1["edf"] == pytest.approx(info2["edf"], rel=1e-10)
    assert info1["gcv"] == pytest.approx(info2["gcv"], rel=1e-12)
