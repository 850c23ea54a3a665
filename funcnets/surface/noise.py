"""The noise the data show: a model-free estimate of the standard deviation of the errors.

A fit to a tolerance (:mod:`funcnets.surface.tolerance`) refuses a tolerance
far below this level: meeting it would fit the noise.  The estimate is made
before any fit, from differences of neighbouring points, in the spirit of
Rice (1984) and Gasser, Sroka and Jennen-Steinmetz (1986):

* along a line of parameters (a grid's rows and columns, a curve), the
  divided difference of :data:`ORDER` + 1 neighbours ``sum_j w_j x_j``
  annihilates every polynomial of degree below :data:`ORDER` (a quartic
  spline away from its knots), so for smooth data it is noise alone, of variance
  ``sigma^2 sum_j w_j^2``; the pseudo-residual is ``sum_j w_j x_j / |w|``;
* for scattered points (every k-th, at most :data:`SAMPLE`), the residual of a point from the local
  cubic fitted to its :data:`NEIGHBOURS` nearest neighbours in ``(s, t)`` (the
  point left out), divided by ``sqrt(1 + h)`` (``h`` the leverage of the
  point in that local fit); the neighbours come from all the points up to
  :data:`NEIGHBOURHOOD` of them, beyond that from every k-th point (the local
  fits then span about the same area as at :data:`NEIGHBOURHOOD` points), found by :func:`nearest`
  (with the compiled kernels on, the neighbours and the local fits are compiled loops,
  :mod:`funcnets.surface._neighbours_numba`: a quarter of the time of the k-d tree and the
  batched numpy fits, the same estimate to rounding).

The variance is the median of the squared pseudo-residuals over
``0.4549`` (the median of a chi-square with one degree of freedom), per
coordinate, summed over the coordinates (a distance's noise); the median
keeps a step or a kink in the data from reading as noise.  A grid takes the
smaller of its two directions.  The estimate errs high where the data have
detail at the scale of the point spacing, so the refusal uses it with a
margin (:data:`funcnets.surface.tolerance.NOISE_FACTOR`).

Examples
--------
>>> import numpy as np
>>> x = np.linspace(0, 1, 2001)
>>> rng = np.random.default_rng(1)
>>> y = np.sin(4 * x) + 0.05 * rng.standard_normal(x.size)
>>> round(line_noise(x, y[:, None]), 2)
0.05
>>> line_noise(x, np.sin(4 * x)[:, None]) < 1e-6
True
"""

import numpy as np
from scipy.spatial import cKDTree

from ..bases.bspline_kernels import kernels

__all__ = ["line_noise", "grid_noise", "scattered_noise", "noise_level", "nearest"]

#: The median of a chi-square variable with one degree of freedom.
CHI2_MEDIAN = 0.45493642311957283
#: The order of the differences along a line (they annihilate polynomials of lower degree).
ORDER = 5
#: Neighbours of each scattered point in its local cubic fit.
NEIGHBOURS = 24
#: Scattered points whose pseudo-residuals are taken at most (every k-th point).  The median of
#: ``m`` squared pseudo-residuals (each ``sigma^2`` times a chi-square with one degree of freedom
#: where the noise is Gaussian) has the asymptotic standard deviation ``1 / (2 sqrt(m) f)``, ``f =
#: 0.4711`` the chi-square density at its median :data:`CHI2_MEDIAN`: relative to the median that
#: is ``2.33 / sqrt(m)``, so the estimated standard deviation ``sigma`` is within ``1.17 / sqrt(m)``,
#: 6.7 % at 300 (one standard deviation; three are 20 %, well inside the factor 2 of the refusal,
#: :data:`funcnets.surface.tolerance.NOISE_FACTOR`).  1000 took a third of a fit of 1e4 points.
SAMPLE = 300
#: Scattered points the neighbours are looked up among at most (every k-th beyond: the k-d tree of
#: 1e5 points took longer than the rest of the estimate).
NEIGHBOURHOOD = 20000


def line_noise(u, X):
    """The noise of values ``X`` (``(n, d)``, or ``(n, m, d)``: ``m`` lines) at sorted parameters ``u``.

    Returns the estimated standard deviation of a distance (0.0 with at most :data:`ORDER` distinct parameters).
    """
    u = np.asarray(u, dtype=float)
    X = np.asarray(X, dtype=float)
    X = X[:, None, :] if X.ndim == 2 else X
    keep = np.ones(len(u), dtype=bool)
    np.greater(u[1:], u[:-1], out=keep[1:])  # repeated parameters: the first of each
    if not keep.all():  # (no copy of the values where every parameter is distinct)
        u, X = u[keep], X[keep]
    k = ORDER + 1
    if len(u) < k:
        return 0.0
    L = len(u) - k + 1
    nodes = np.stack([u[j: L + j] for j in range(k)])  # (k, n - k + 1): the windows, one a column
    nodes = (nodes - nodes[0]) / (nodes[-1] - nodes[0])  # each window on [0, 1]: no overflow
    gaps = nodes[:, None, :] - nodes[None, :, :]  # (k, k, n - k + 1): node j minus node i
    gaps[np.arange(k), np.arange(k)] = 1.0
    w = 1.0 / gaps.prod(axis=1)  # the divided difference's weights, 1 / prod_{i != j} (u_j - u_i)
    w /= np.sqrt(np.einsum("jr,jr->r", w, w))
    e, term = w[0, :, None, None] * X[:L], np.empty((L, *X.shape[1:]))  # e: (n - k + 1, m, d)
    for j in range(1, k):  # in place: the data's size is allocated twice, not 2 k times
        e += np.multiply(w[j, :, None, None], X[j: L + j], out=term)
    return _from_pseudo_residuals(e.reshape(-1, X.shape[-1]))


def grid_noise(values, s, t):
    """The noise of a grid ``values`` (``(n_s, n_t, d)``): the smaller of the two directions' estimates."""
    along_s = line_noise(s, values) if len(s) > ORDER else np.inf
    along_t = line_noise(t, np.swapaxes(values, 0, 1)) if len(t) > ORDER else np.inf
    level = min(along_s, along_t)
    return 0.0 if not np.isfinite(level) else float(level)


def scattered_noise(values, s, t):
    """The noise of scattered ``values`` (``(n, d)``) at ``(s, t)``: local quadratic residuals."""
    st = np.c_[s, t]
    among = -(-len(st) // NEIGHBOURHOOD)
    st, values = st[::among], values[::among]
    n = len(st)
    k = min(NEIGHBOURS, n - 1)
    if k < 12:
        return 0.0
    step = -(-n // SAMPLE)
    at = st[::step]
    idx = nearest(st, at, k + 1)[:, 1:]  # the point itself left out
    compiled = _compiled()
    if compiled is not None:  # (the same fits point by point: no (n, m, k) arrays)
        e = np.empty((len(at), values.shape[1]))
        compiled.local_residuals(st, np.ascontiguousarray(values, dtype=float), step, idx, e)
        return _from_pseudo_residuals(e)
    n = len(at)
    ds, dt = (st[idx, axis] - at[:, axis, None] for axis in (0, 1))  # (n, k) each, centred at the point
    scale = np.maximum(np.maximum(np.abs(ds).max(axis=1), np.abs(dt).max(axis=1)), 1e-300)[:, None]
    ds, dt = ds / scale, dt / scale
    ps, pt = [np.ones_like(ds), ds, ds * ds], [np.ones_like(dt), dt, dt * dt]
    ps.append(ps[2] * ds)
    pt.append(pt[2] * dt)
    AT = np.stack([ps[a] * pt[b] for a in range(4) for b in range(4 - a)], axis=1)  # (n, m, k)
    m, d = AT.shape[1], values.shape[1]  # the 10 monomials of a cubic
    G = AT @ AT.transpose(0, 2, 1)
    G += 1e-10 * np.trace(G, axis1=1, axis2=2)[:, None, None] * np.eye(m)
    rhs = np.concatenate([AT @ values[idx], np.broadcast_to(np.eye(m)[:, :1], (n, m, 1))], axis=2)
    sol = np.linalg.solve(G, rhs)  # the local fit (n, m, d) and, last, G^-1 e_1 (leverage of (1, 0, ...))
    e = (values[::step] - sol[:, 0, :d]) / np.sqrt(1.0 + sol[:, 0, d])[:, None]
    return _from_pseudo_residuals(e)


def nearest(points, at, k):
    """The indices ``(m, k)`` of the ``k`` rows of ``points`` (n, 2) nearest to each row of ``at`` (m, 2),
    nearest first (equal distances in either order).

    By the compiled grid search (:mod:`funcnets.surface._neighbours_numba`)
    where the kernels are on (:func:`~funcnets.bases.bspline_kernels.kernels`):
    for a few hundred queries it takes a tenth of the time of building a k-d
    tree; else by scipy's ``cKDTree``.

    >>> import numpy as np
    >>> pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0], [3.0, 3.0]])
    >>> nearest(pts, np.array([[0.9, 0.1]]), 3).tolist()
    [[1, 0, 2]]
    """
    compiled = _compiled()
    if compiled is None:
        return cKDTree(points, balanced_tree=False, compact_nodes=False).query(at, k)[1]  # quicker to build
    idx = np.empty((len(at), k), dtype=np.int64)
    compiled.k_nearest(np.ascontiguousarray(points, dtype=float), np.ascontiguousarray(at, dtype=float), k, idx)
    return idx


def _compiled():
    """The compiled neighbour search and local fits (:mod:`funcnets.surface._neighbours_numba`) where the
    kernels are on (:func:`~funcnets.bases.bspline_kernels.kernels`: numba installed, ``FUNCNETS_KERNELS``
    not ``numpy``), else None."""
    if kernels() is None:
        return None
    from . import _neighbours_numba  # (numba is optional, and the kernels load on first use, not at import)
    return _neighbours_numba


def noise_level(data):
    """The noise of a :class:`~funcnets.surface.problem.SurfaceData` (a distance's standard deviation)."""
    if data.layout == "grid":
        return grid_noise(data.values, data.s, data.t)
    return scattered_noise(data.values, data.s, data.t)


def _from_pseudo_residuals(e):
    """``sqrt(sum over coordinates of median(e^2) / CHI2_MEDIAN)`` of ``(n, d)`` pseudo-residuals
    (squared and partitioned in place: ``e`` is overwritten)."""
    median = np.median(np.square(e, out=e), axis=0, overwrite_input=True)  # (e is the caller's scratch)
    return float(np.sqrt(np.sum(median) / CHI2_MEDIAN))
