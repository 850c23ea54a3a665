"""The compiled nearest-neighbour search of :mod:`funcnets.surface.noise` (numba, ``cache=True``).

Imported only by :func:`funcnets.surface.noise.nearest` where the compiled
kernels are on (:func:`funcnets.bases.bspline_kernels.kernels`), never at
``import funcnets``.  The points are sorted once into a grid of cells over
their bounding box (a counting sort, about :data:`PER_CELL` points a cell);
each query visits the rings of cells around its own, nearest first, and stops
once no point outside the rings visited can be nearer than its ``k``-th
nearest so far.  The answer is that of a k-d tree (scipy's ``cKDTree.query``),
equal distances in either order: the ``k`` nearest points by the Euclidean
distance, nearest first.
"""

import numpy as np

from ..bases._bspline_numba import _jit

__all__ = ["k_nearest", "PER_CELL"]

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
