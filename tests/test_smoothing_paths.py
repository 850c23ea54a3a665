"""One search, one edf: the general path and the tensor path choose the same GCV weight on random problems.

Twenty random problems -- sizes from 3 x 3 to 24 x 24 control points (dense
and banded edf), degrees 1 to 5 in each direction, scattered and gridded
data, with and without weights (per point; per grid row and column) and
difference or thin-plate penalties.  The general path is the learner of
every model that is not one tensor block (``solve_lstsq`` on the row-wise
Kronecker design, as ``fn.fit(..., penalty="gcv")`` calls it); the tensor
path is ``solve_tensor_lstsq`` (the grid-normal and scattered paths of a
``TensorBlock``).  Oracles: both choose the same weight to 1e-6 relative and
the same edf to 1e-8, and that edf is the naive ``trace(H)`` of the dense hat
matrix at the chosen weight.
"""

import numpy as np
import pytest
from scipy.interpolate import BSpline as ScipyBSpline

from funcnets.bases import BSpline
from funcnets.learn.lstsq import MatrixSystem, solve_lstsq
from funcnets.learn.smoothing import thin_plate_penalty
from funcnets.learn.tensor import solve_tensor_lstsq
from funcnets.surface import fit_surface


def _problem(seed):
    rng = np.random.default_rng(100 + seed)
    ks, kt = rng.integers(1, 6, size=2)  # degrees
    big = seed % 5 == 4  # banded edf beyond 400 unknowns
    M, N = (rng.integers(21, 25, size=2) if big else rng.integers(3, 13, size=2)) + np.array([ks, kt])
    grid = seed % 2 == 0
    bs, bt = BSpline(int(M), degree=int(ks), domain=(0, 1)), BSpline(int(N), degree=int(kt), domain=(0, 1))
    if grid:
        u = np.sort(rng.random(int(rng.integers(M + 6, 2 * M + 10))))
        v = np.sort(rng.random(int(rng.integers(N + 6, 2 * N + 10))))
        u[[0, -1]], v[[0, -1]] = 0.0, 1.0
        Bs, Bt = _design(bs, u), _design(bt, v)
        z = np.sin(1 + 3 * u)[:, None] * np.cos(2 * v)[None, :] + 0.05 * rng.standard_normal((len(u), len(v)))
        weights = (rng.uniform(0.5, 2, len(u)), rng.uniform(0.5, 2, len(v))) if seed % 4 == 2 else None
        A = np.einsum("ai,bj->abij", Bs, Bt).reshape(len(u) * len(v), M * N)
        w = None if weights is None else np.outer(*weights).ravel()
        b = z.ravel()
    else:
        n = int(rng.integers(3 * M * N // 2 + 30, 3 * M * N + 60))
        u, v = rng.random((2, n))
        Bs, Bt = _design(bs, u), _design(bt, v)
        z = np.sin(1 + 3 * u) * np.cos(2 * v) + 0.05 * rng.standard_normal(n)
        weights = rng.uniform(0.5, 2.0, n) if seed % 3 else None
        A = np.einsum("ri,rj->rij", Bs, Bt).reshape(n, M * N)
        w, b = weights, z
    thin_plate = bool(min(ks, kt) >= 2 and seed % 3 != 1)
    if thin_plate:
        P = thin_plate_penalty(bs, bt, 2).toarray()
    else:
        Ds, Dt = np.diff(np.eye(M), 2, axis=0), np.diff(np.eye(N), 2, axis=0)
        P = np.kron(Ds.T @ Ds, np.eye(N)) + np.kron(np.eye(M), Dt.T @ Dt)
    return Bs, Bt, z, weights, grid, A, b, w, P, (u, v, ks, kt, thin_plate)


def _design(basis, x):
    knots = np.asarray(basis.knots, dtype=float)
    return ScipyBSpline.design_matrix(x, knots, basis.degree).toarray()


def _naive_edf(A, w, P, lam):
    sw = np.ones(A.shape[0]) if w is None else np.sqrt(w)
    As = A * sw[:, None]
    return float(np.trace(np.linalg.solve(As.T @ As + lam * P, As.T @ As)))


@pytest.mark.parametrize("seed", range(20))
def test_the_general_and_tensor_paths_choose_the_same_weight_and_edf(seed):
    Bs, Bt, z, weights, grid, A, b, w, P, _ = _problem(seed)
    tensor = solve_tensor_lstsq(Bs, Bt, z, grid=grid, weights=weights, penalty=(P, "gcv"))
    general = solve_lstsq(MatrixSystem(A, b), weights=w, penalty="gcv", penalty_matrix=P)
    assert tensor.method.startswith("grid-normal" if grid else "scattered")
    weight, edf = tensor.smoothing["weight"], tensor.smoothing["edf"]
    assert general.penalty == pytest.approx(weight, rel=1e-6)
    assert general.edf == pytest.approx(edf, rel=1e-8)
    assert edf == pytest.approx(_naive_edf(A, w, P, weight), rel=1e-8)
    coef = np.asarray(tensor.coefficients).reshape(-1)
    np.testing.assert_allclose(general.coefficients[:, 0], coef, rtol=1e-5, atol=1e-7 * np.abs(coef).max())


@pytest.mark.parametrize("seed", [s for s in range(20) if _problem(s)[-1][-1]])
def test_fit_surface_chooses_the_weight_and_edf_of_the_general_path(seed):
    """``fit_surface(..., smoothing="gcv", roughness="thin-plate")``, the whole engine path, on the
    same knots, degrees, data and weights (on a grid: the outer product, a full array of weights)."""
    Bs, Bt, z, weights, grid, A, b, w, P, (u, v, ks, kt, _) = _problem(seed)
    points, full = (z[..., None], None if weights is None else np.outer(*weights)) if grid else (z, weights)
    surf = fit_surface(points, params=(u, v), size=Bs.shape[1:] + Bt.shape[1:], degree=(int(ks), int(kt)),
                       weights=full, smoothing="gcv", roughness="thin-plate")
    for knots, B, k in zip(surf.knots, (Bs, Bt), (ks, kt)):  # the same design as the general path's
        np.testing.assert_allclose(knots, BSpline(B.shape[1], degree=int(k), domain=(0, 1)).knots, atol=1e-12)
    general = solve_lstsq(MatrixSystem(A, b), weights=w, penalty="gcv", penalty_matrix=P)
    assert surf.metadata["smoothing"] == pytest.approx(general.penalty, rel=1e-6)
    assert surf.metadata["edf"] == pytest.approx(general.edf, rel=1e-8)


@pytest.mark.parametrize("size", [12, 48])  # the dense eigenproblem, and the banded search (K > 2000)
def test_the_energies_searched_side_by_side_choose_as_one_after_the_other(monkeypatch, size):
    """roughness='auto' searches its energies in threads above PARALLEL_UNKNOWNS: the same choice."""
    from funcnets.learn.smoothing import _search

    rng = np.random.default_rng(size)
    u, v = rng.random((2, 4000))
    X = np.c_[u, v, np.sin(3 * u) * np.cos(2 * v) + 0.05 * rng.standard_normal(4000)]
    results = {}
    for mode, unknowns in (("serial", 10**9), ("threads", 1)):
        monkeypatch.setattr(_search, "PARALLEL_UNKNOWNS", unknowns)
        monkeypatch.setattr(_search, "cores", lambda: 2)
        surf = fit_surface(X, params="xy", size=size, smoothing="gcv")
        results[mode] = surf.metadata, surf.control_points
    (serial, P1), (threads, P2) = results["serial"], results["threads"]
    assert threads["roughness"] == serial["roughness"]
    for key in ("smoothing", "edf", "gcv"):  # to rounding: BLAS may run on other threads serially
        assert threads[key] == pytest.approx(serial[key], rel=1e-9), key
    for name, score in serial["roughness_gcv"].items():
        assert threads["roughness_gcv"][name] == pytest.approx(score, rel=1e-9), name
    np.testing.assert_allclose(P2, P1, rtol=0, atol=1e-9 * np.max(np.abs(P1)))
