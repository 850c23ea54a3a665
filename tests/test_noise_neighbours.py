"""The neighbours and local fits of the scattered noise estimate (surface/noise.py: nearest, the compiled
loops in surface/_neighbours_numba.py) against scipy's k-d tree and a brute-force sort of all distances: the same
k nearest points, nearest first, on uniform, anisotropic, clustered and gridded parameters; the compiled
local fits against a naive solve of each cubic; and the estimate itself the same on both paths
(FUNCNETS_KERNELS=numpy: the tree and the batched numpy fits)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from funcnets.bases import bspline_kernels as bk
from funcnets.surface.noise import nearest, scattered_noise

pytest.importorskip("numba")


def _points(kind, n, rng):
    if kind == "uniform":
        return rng.random((n, 2))
    if kind == "anisotropic":  # cells of very different sides: the bound on the unvisited points per axis
        return rng.random((n, 2)) * [1.0, 1e-3] + [5.0, -2.0]
    if kind == "clustered":  # half the points in one cell of a grid over all of them
        return np.r_[1e-3 * rng.random((n // 2, 2)), rng.random((n - n // 2, 2))]
    m = int(np.sqrt(n))  # a grid: many equal distances (their order is free; the distances are not)
    g = np.linspace(0, 1, m)
    return np.c_[np.repeat(g, m), np.tile(g, m)]


def _brute(points, at, k):
    d = np.sum((points[None, :, :] - at[:, None, :]) ** 2, axis=2)
    return np.sort(d, axis=1)[:, :k]


@pytest.mark.parametrize("kind", ["uniform", "anisotropic", "clustered", "grid"])
@pytest.mark.parametrize("n, k", [(3000, 25), (40, 25), (25, 25), (500, 1)])
def test_the_grid_search_finds_the_k_nearest_points_nearest_first(kind, n, k, monkeypatch):
    rng = np.random.default_rng(n + k)
    points = _points(kind, n, rng)
    at = np.r_[points[::7], rng.random((5, 2)) * 3 - 1]  # data points and points off the data's box
    monkeypatch.setenv(bk.ENV_VAR, "numba")
    idx = nearest(points, at, k)
    assert idx.shape == (len(at), k)
    found = np.sum((points[idx] - at[:, None, :]) ** 2, axis=2)
    np.testing.assert_allclose(found, _brute(points, at, k), rtol=1e-12, atol=1e-300)
    assert all(len(set(row)) == k for row in idx.tolist())  # k distinct points
    if kind != "grid":  # (no equal distances: the very indices of the tree)
        np.testing.assert_array_equal(idx, cKDTree(points).query(at, k)[1].reshape(len(at), k))


@pytest.mark.parametrize("d", [1, 3])
def test_the_estimate_is_the_same_on_the_numpy_and_the_compiled_path(d, monkeypatch):
    rng = np.random.default_rng(3)
    a, b = rng.random((2, 8000))
    z = (np.cos(2 * a) * b)[:, None] + 0.02 * rng.standard_normal((a.size, d))
    monkeypatch.setenv(bk.ENV_VAR, "numpy")
    tree = scattered_noise(z.copy(), a, b)
    monkeypatch.setenv(bk.ENV_VAR, "numba")
    assert scattered_noise(z.copy(), a, b) == pytest.approx(tree, rel=1e-12)


@pytest.mark.parametrize("d", [1, 3])
def test_the_compiled_local_fits_are_the_least_squares_cubics_of_the_neighbours(d, monkeypatch):
    """Each pseudo-residual against a naive reference: the cubic in (s, t) fitted to the point's
    neighbours (numpy's LU solve of its normal equations, with the estimate's ridge), the point's value
    less the fit at it over sqrt(1 + h)."""
    from funcnets.surface import _neighbours_numba as compiled

    rng = np.random.default_rng(d)
    st = rng.random((600, 2))
    values = np.sin(3 * st[:, :1]) * st[:, 1:] + 0.05 * rng.standard_normal((600, d))
    step, k = 7, 24
    at = st[::step]
    idx = cKDTree(st).query(at, k + 1)[1][:, 1:]
    e = np.empty((len(at), d))
    compiled.local_residuals(st, values, step, idx, e)
    for q in range(len(at)):
        delta = st[idx[q]] - at[q]
        delta /= np.abs(delta).max()
        A = np.stack([delta[:, 0] ** a * delta[:, 1] ** b for a in range(4) for b in range(4 - a)], axis=1)
        G = A.T @ A
        G += 1e-10 * np.trace(G) * np.eye(10)  # (the estimate's ridge, module noise)
        fit, h = np.linalg.solve(G, A.T @ values[idx[q]])[0], np.linalg.inv(G)[0, 0]
        np.testing.assert_allclose(e[q], (values[q * step] - fit) / np.sqrt(1 + h), rtol=1e-8, atol=1e-12)
