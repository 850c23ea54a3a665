"""BLAS threads for the size of the problem (:mod:`funcnets._blas`): one thread for the small systems of
a surface fit and of a selection sweep, the caller's setting for large ones; and the learner that the
fits of one size share (:func:`funcnets.surface.learner.shared_learner`) changes no result.

Oracles: threadpoolctl's own report of the BLAS threads, and a learner made afresh for every fit.
"""

import numpy as np
import pytest
import threadpoolctl

import funcnets as fn
import funcnets.surface.select as select_module
from funcnets._blas import SMALL_SYSTEM, blas_threads
from funcnets.learn.tensor_block import TensorBlock
from funcnets.surface.learner import SurfaceLearner, shared_learner
from funcnets.surface.problem import prepare_data
from funcnets.surface.stream import fit_surface_streamed



def _blas_threads():
    return {info["num_threads"] for info in threadpoolctl.threadpool_info() if info["user_api"] == "blas"}


def test_small_systems_run_on_one_thread_and_large_ones_as_set():
    with threadpoolctl.threadpool_limits(2, user_api="blas"):
        before = _blas_threads()
        with blas_threads(SMALL_SYSTEM):
            assert _blas_threads() == {1}
        assert _blas_threads() == before
        with blas_threads(SMALL_SYSTEM + 1):
            assert _blas_threads() == before


def test_a_selection_a_fit_and_a_streamed_fit_solve_on_one_thread(monkeypatch):
    seen = []
    fit_cell = select_module.SizeSweep.fit
    monkeypatch.setattr(select_module.SizeSweep, "fit",
                        lambda self, *a: seen.append(("sweep", _blas_threads())) or fit_cell(self, *a))
    solve = TensorBlock.solve
    monkeypatch.setattr(TensorBlock, "solve",
                        lambda self, *a: seen.append(("fit", _blas_threads())) or solve(self, *a))
    streamed = TensorBlock.solve_normal
    monkeypatch.setattr(TensorBlock, "solve_normal",
                        lambda *a, **k: seen.append(("streamed", _blas_threads())) or streamed(*a, **k))
    rng = np.random.default_rng(1)
    s, t = rng.random(300), rng.random(300)
    z = np.sin(3 * s) * t
    with threadpoolctl.threadpool_limits(2, user_api="blas"):
        before = _blas_threads()
        fn.surface.select_surface(z, params=(s, t), sizes=range(4, 6), cv=3)
        fn.surface.fit_surface(z, params=(s, t), size=5, smoothing="gcv")
        fit_surface_streamed(np.column_stack([s, t, z]), params="xy", size=5, chunk_rows=100)
        assert _blas_threads() == before
    assert {where for where, _ in seen} == {"sweep", "fit", "streamed"}
    assert all(threads == {1} for _, threads in seen), seen


def test_the_fits_of_one_size_share_a_learner_and_its_answers():
    U = np.r_[0, 0, 0, 0, 0.25, 0.5, 0.75, 1, 1, 1, 1]
    V = np.r_[0, 0, 0, 0, 0.5, 1, 1, 1, 1]
    first = shared_learner(U, V, (3, 3), "scattered", "gcv", "auto")
    assert shared_learner(U.copy(), V.copy(), [3, 3], "scattered", "gcv", "auto") is first
    assert shared_learner(U, V, (3, 3), "scattered", None, "auto") is not first
    rng = np.random.default_rng(2)
    for seed in range(3):  # one learner, data of different sizes and values: each fit as a fresh learner's
        n = 200 + 50 * seed
        s, t = rng.random(n), rng.random(n)
        data = prepare_data(np.sin(3 * s) * np.cos(2 * t) + 0.05 * rng.standard_normal(n), params=(s, t))
        shared = first(data)
        fresh = SurfaceLearner(U, V, (3, 3), "scattered", "gcv", None, "auto")(data)
        np.testing.assert_allclose(shared.control_points, fresh.control_points, rtol=1e-10, atol=1e-12)
        assert shared.metadata["smoothing"] == pytest.approx(fresh.metadata["smoothing"], rel=1e-10)


def test_banded_systems_and_the_banded_gcv_search_run_on_one_thread(monkeypatch):
    """A tensor fit above SMALL_SYSTEM unknowns is banded (one thread); so is every factorization of the
    banded GCV search, whoever calls it (here the search itself, outside any fit)."""
    from funcnets.learn.smoothing import _search, choose_weight, thin_plate_penalty
    from funcnets.learn.tensor import grid_normal_equations
    from scipy.interpolate import BSpline as ScipyBSpline

    with threadpoolctl.threadpool_limits(2, user_api="blas"):
        before = _blas_threads()
        with blas_threads(10 * SMALL_SYSTEM, banded=True):
            assert _blas_threads() == {1}
        assert _blas_threads() == before
        seen = []
        at = _search._BandedCurve._at

        def factorized(self, L):  # the factorizations, not the points already cached
            if float(L) not in self._points:
                seen.append(_blas_threads())
            return at(self, L)

        monkeypatch.setattr(_search._BandedCurve, "_at", factorized)
        monkeypatch.setattr(_search, "BANDED_ABOVE", 50)
        basis = fn.bases.BSpline(9, domain=(0, 1))
        x = np.linspace(0, 1, 25)
        B = ScipyBSpline.design_matrix(x, np.asarray(basis.knots), 3).toarray()
        z = np.sin(3 * x)[:, None] * np.cos(2 * x)[None, :] + 0.05 * np.random.default_rng(0).random((25, 25))
        choose_weight(grid_normal_equations(B, B, z), thin_plate_penalty(basis, basis, 2))
        assert seen and all(threads == {1} for threads in seen)
        assert _blas_threads() == before
