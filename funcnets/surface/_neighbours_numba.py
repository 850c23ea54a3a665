"""The compiled neighbours and local fits of :mod:`funcnets.surface.noise` (numba, ``cache=True``).

Imported only by :mod:`funcnets.surface.noise` where the compiled kernels are
on (:func:`funcnets.bases.bspline_kernels.kernels`), never at ``import
funcnets``.  :func:`k_nearest` sorts the points once into a grid of cells over
their bounding box (a counting sort, about :data:`PER_CELL` points a cell);
each query visits the rings of cells around its own, nearest first, and stops
once no point outside the rings visited can be nearer than its ``k``-th
nearest so far.  The answer is that of a k-d tree (scipy's ``cKDTree.query``),
equal distances in either order: the ``k`` nearest points by the Euclidean
distance, nearest first.  :func:`local_residuals` fits each sampled point's
local cubic to those neighbours, as the numpy path of
:func:`~funcnets.surface.noise.scattered_noise` does for all of them at once
(the same pseudo-residuals to rounding).
"""

import numpy as np

from ..bases._bspline_numba import _jit

__all__ = ["k_nearest", "local_residuals", "PER_CELL"]

#: Points per grid cell, about (24 neighbours then lie within two rings of cells round a query's own;
#: 4 took 0.42 ms for 300 queries among 1e4 points, 12 took 0.58 ms).
PER_CELL = 4


@_jit
def k_nearest(points, at, k, idx):
    """The indices of the ``k`` points (rows of ``points``, (n, 2)) nearest to each row of ``at``
    (m, 2) into ``idx`` (m, k), nearest first (``k <= n``)."""
    n = points.shape[0]
    lo0, hi0, lo1, hi1 = points[0, 0], points[0, 0], points[0, 1], points[0, 1]
    for r in range(n):
        lo0, hi0 = min(lo0, points[r, 0]), max(hi0, points[r, 0])
        lo1, hi1 = min(lo1, points[r, 1]), max(hi1, points[r, 1])
    g = max(1, int(np.sqrt(n / PER_CELL)))
    w0 = (hi0 - lo0) / g if hi0 > lo0 else 1.0
    w1 = (hi1 - lo1) / g if hi1 > lo1 else 1.0
    cell = np.empty(n, dtype=np.int64)
    begin = np.zeros(g * g + 1, dtype=np.int64)
    for r in range(n):
        c = _bin(points[r, 0], lo0, w0, g) * g + _bin(points[r, 1], lo1, w1, g)
        cell[r] = c
        begin[c + 1] += 1
    for c in range(g * g):
        begin[c + 1] += begin[c]
    order, fill = np.empty(n, dtype=np.int64), begin[:-1].copy()
    for r in range(n):
        order[fill[cell[r]]] = r
        fill[cell[r]] += 1
    best_d, best_i = np.empty(k), np.empty(k, dtype=np.int64)
    for q in range(at.shape[0]):
        x, y = at[q, 0], at[q, 1]
        c0, c1 = _bin(x, lo0, w0, g), _bin(y, lo1, w1, g)
        best_d[:] = np.inf
        best_i[:] = -1
        ring = 0
        while True:
            for i in range(max(c0 - ring, 0), min(c0 + ring, g - 1) + 1):
                edge = i == c0 - ring or i == c0 + ring
                for j in range(max(c1 - ring, 0), min(c1 + ring, g - 1) + 1):
                    if edge or j == c1 - ring or j == c1 + ring:  # the ring's cells only
                        _visit(points, order, begin[i * g + j], begin[i * g + j + 1], x, y, best_d, best_i)
            # the nearest a point outside the visited square of cells can be (a side at the box's edge: none)
            gap = np.inf
            if c0 - ring > 0:
                gap = min(gap, x - (lo0 + (c0 - ring) * w0))
            if c0 + ring < g - 1:
                gap = min(gap, lo0 + (c0 + ring + 1) * w0 - x)
            if c1 - ring > 0:
                gap = min(gap, y - (lo1 + (c1 - ring) * w1))
            if c1 + ring < g - 1:
                gap = min(gap, lo1 + (c1 + ring + 1) * w1 - y)
            gap *= 1.0 - 1e-9  # (a point on a cell's edge may be binned to either side by rounding)
            if gap == np.inf or best_d[k - 1] <= gap * gap:
                break
            ring += 1
        for u in range(k):
            idx[q, u] = best_i[u]


@_jit
def _bin(x, lo, width, g):
    """The grid column (or row) of the coordinate ``x``: ``g`` bins of ``width`` from ``lo``."""
    return min(max(int((x - lo) / width), 0), g - 1)


@_jit
def _visit(points, order, lo, hi, x, y, best_d, best_i):
    """Offer the points ``order[lo:hi]`` to the sorted ``k`` nearest so far (``best_d`` squared distances)."""
    k = best_d.shape[0]
    for u in range(lo, hi):
        r = order[u]
        dx, dy = points[r, 0] - x, points[r, 1] - y
        d = dx * dx + dy * dy
        if d < best_d[k - 1]:
            v = k - 1
            while v > 0 and best_d[v - 1] > d:
                best_d[v], best_i[v] = best_d[v - 1], best_i[v - 1]
                v -= 1
            best_d[v], best_i[v] = d, r


@_jit
def local_residuals(points, values, step, idx, e):
    """The pseudo-residual of each point ``q * step`` (``e`` (m, d)) from the local cubic fitted to its
    neighbours ``idx[q]`` (m, k): the point's value less the fit at it, over ``sqrt(1 + h)``, ``h`` its
    leverage -- :func:`funcnets.surface.noise.scattered_noise`'s numpy fits, point by point (the 10 x 10
    normal equations by Cholesky, where numpy takes LU: the same to rounding)."""
    m, k = idx.shape
    d = values.shape[1]
    A, G, b = np.empty((10, k)), np.empty((10, 10)), np.empty((10, d + 1))
    for q in range(m):
        x0, y0 = points[q * step, 0], points[q * step, 1]
        scale = 1e-300
        for u in range(k):
            scale = max(scale, abs(points[idx[q, u], 0] - x0), abs(points[idx[q, u], 1] - y0))
        for u in range(k):  # the monomials s^a t^b, a + b <= 3, in numpy's order (a, then b)
            ds, dt = (points[idx[q, u], 0] - x0) / scale, (points[idx[q, u], 1] - y0) / scale
            ps, pt = (1.0, ds, ds * ds, ds * ds * ds), (1.0, dt, dt * dt, dt * dt * dt)
            row = 0
            for a in range(4):
                for c in range(4 - a):
                    A[row, u] = ps[a] * pt[c]
                    row += 1
        trace = 0.0
        for i in range(10):
            for j in range(i + 1):
                acc = 0.0
                for u in range(k):
                    acc += A[i, u] * A[j, u]
                G[i, j] = acc
            trace += G[i, i]
            for c in range(d):
                acc = 0.0
                for u in range(k):
                    acc += A[i, u] * values[idx[q, u], c]
                b[i, c] = acc
            b[i, d] = 1.0 if i == 0 else 0.0
        for i in range(10):
            G[i, i] += 1e-10 * trace
        _cholesky_solve(G, b)
        for c in range(d):
            e[q, c] = (values[q * step, c] - b[0, c]) / np.sqrt(1.0 + b[0, d])


@_jit
def _cholesky_solve(G, b):
    """``b := G^-1 b`` for the symmetric positive definite ``G`` (its lower triangle; overwritten by its
    Cholesky factor)."""
    n = G.shape[0]
    for j in range(n):
        s = G[j, j]
        for l in range(j):
            s -= G[j, l] * G[j, l]
        G[j, j] = np.sqrt(max(s, 1e-300))
        for i in range(j + 1, n):
            s = G[i, j]
            for l in range(j):
                s -= G[i, l] * G[j, l]
            G[i, j] = s / G[j, j]
    for c in range(b.shape[1]):
        for i in range(n):  # L y = b
            s = b[i, c]
            for l in range(i):
                s -= G[i, l] * b[l, c]
            b[i, c] = s / G[i, i]
        for i in range(n - 1, -1, -1):  # L^T x = y
            s = b[i, c]
            for l in range(i + 1, n):
                s -= G[l, i] * b[l, c]
            b[i, c] = s / G[i, i]
