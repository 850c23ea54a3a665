"""Where the banded GCV search of gridded data looks: a Kronecker surrogate of its curve.

Every trial weight of the banded search (:class:`~funcnets.learn.smoothing._search._BandedCurve`)
is one banded Cholesky factorization and the band of its inverse -- on the
Jacksboro DEM at 80 x 80 (6400 unknowns, bandwidth 243) about 0.1 s, and the
full search took 32 of them per penalty.  On a grid the normal matrix is a
Kronecker product, ``G = Gs (x) Gt``, and the classical fast path of
Kronecker-structured smoothing applies: per direction one generalized
eigenproblem, ``Vs^T Gs Vs = I`` and ``Vt^T Gt Vt = I``, and in the basis
``V = Vs (x) Vt`` the penalized system is ``I + lam V^T P V``.  For a
Kronecker-sum penalty (``Ps (x) Gt + Gs (x) Pt``) this is diagonal and GCV
has a closed form over the per-direction eigenvalues; the thin-plate
energies (``S2 (x) T0 + 2 S1 (x) T1 + S0 (x) T2``, with L2 Grams and a cross
term) and the difference penalties (``Ds (x) I + I (x) Dt``) are not of that
form, so here the closed form is a *surrogate*:

- ``Vs`` diagonalizes ``Gs`` together with the penalty's partial trace over t
  in ``Gt``'s metric, ``Ps[a, a'] = sum_bb' P[(a, b), (a', b')] Gt^-1[b', b]``
  (and ``Vt`` alike), the nearest Kronecker-sum penalty in that sense;
- the surrogate keeps the exact data part (``V^T G V = I``, the exact
  right-hand side ``V^T h``) and replaces ``V^T P V`` by its diagonal
  ``D``, computed from ``P``'s nonzeros in ``O(nnz N + M^2 N)``.

Its GCV curve costs nothing per weight (``edf = sum 1 / (1 + L D)``); its
minimum locates the exact one (on the DEM within 5 % of the weight), and
:func:`refine_near` finds the exact curve's minimum from there by successive
parabolic interpolation in ``log L``, a handful of factorizations instead of a
grid.  The chosen weight is the exact curve's local minimum, not the
surrogate's; where the surrogate cannot be trusted (no Kronecker structure,
a minimum at the end of its range, data in the penalty's null space, a walk
that does not find a bracket) :func:`locate` returns None and the search
runs on its grid as before.

Examples
--------
>>> import numpy as np, scipy.sparse as sp
>>> Gs, Gt = np.diag([2.0, 3.0]), np.array([[2.0, 1.0], [1.0, 2.0]])
>>> Gs2, Gt2 = kronecker_factors(sp.csr_array(np.kron(Gs, Gt)), (2, 2))
>>> bool(np.allclose(np.kron(Gs2, Gt2), np.kron(Gs, Gt)))
True
>>> kronecker_factors(sp.csr_array(np.eye(4) + 0.1 * np.ones((4, 4))), (2, 2)) is None
True
"""

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ._solve import gcv_score

__all__ = ["kronecker_factors", "KroneckerSurrogate", "locate", "refine_near"]

#: Relative distance of ``G`` from ``Gs (x) Gt`` below which it is taken as a Kronecker product.
KRONECKER_TOL = 1e-12

#: Smallest eigenvalue of Gs and Gt, relative to their largest, for the surrogate to be built.
DEFINITE = 1e-10

#: Decades of the surrogate's scan beyond the search grid's top (the grid's upward extension).
SCAN_ABOVE = 24

#: First step of the exact walk, in decades of the weight.
STEP_DECADES = 0.02

#: The golden-section step into the wider side of a bracket that parabolas do not shrink.
GOLDEN = 0.381966

#: Relative rise of the exact score across a bracket below which it is flat (rounding of GCV scores).
FLAT = 1e-9

#: The exact refinement stops when its parabolic step is below this in ``log L`` (the weight to 2e-4).
XTOL = 2e-4


def kronecker_factors(G, shape):
    """``(Gs, Gt)`` with ``G = Gs (x) Gt`` (dense ``(M, M)``, ``(N, N)``), or None if ``G`` is not one.

    ``G`` is sparse ``(M N, M N)`` in natural order (``q = i N + j``).  The
    factors are read off one block row and one column of blocks through
    ``G``'s largest diagonal entry and checked against the whole of ``G``.
    """
    M, N = (int(k) for k in shape)
    G = sp.csr_array(G)
    if G.shape != (M * N, M * N) or M < 2 or N < 2:
        return None
    diag = G.diagonal()
    q = int(np.argmax(diag))
    if not diag[q] > 0:
        return None
    a, b = divmod(q, N)
    Gt = G[a * N:(a + 1) * N][:, a * N:(a + 1) * N].toarray()
    rows = np.arange(M) * N + b
    Gs = G[rows][:, rows].toarray() / Gt[b, b]
    miss = abs(sp.csr_array(sp.kron(sp.csr_array(Gs), sp.csr_array(Gt))) - G).max()
    return (Gs, Gt) if miss <= KRONECKER_TOL * diag[q] else None


class KroneckerSurrogate:
    """The surrogate GCV curve of ``(G, P)`` (module docstring), at relative weights ``L`` (``lam = L s``)."""

    def __init__(self, Gs, Gt, P, h, bb, n, s):
        M, N = Gs.shape[0], Gt.shape[0]
        P = sp.coo_array(P)
        ra, rb = np.divmod(P.row, N)
        ca, cb = np.divmod(P.col, N)
        Gs_inv, Gt_inv = np.linalg.inv(Gs), np.linalg.inv(Gt)
        Ps = sp.coo_array((P.data * Gt_inv[cb, rb], (ra, ca)), shape=(M, M)).toarray()
        Pt = sp.coo_array((P.data * Gs_inv[ca, ra], (rb, cb)), shape=(N, N)).toarray()
        Vs = sla.eigh(0.5 * (Ps + Ps.T), Gs, check_finite=False)[1]
        Vt = sla.eigh(0.5 * (Pt + Pt.T), Gt, check_finite=False)[1]
        self.D = s * _diagonal(ra, rb, ca, cb, P.data, Vs, Vt).ravel()  # diag(V^T (s P) V)
        h = np.asarray(h, dtype=float).reshape(M, N, -1)
        self.h2 = sum((Vs.T @ h[:, :, k] @ Vt) ** 2 for k in range(h.shape[2])).ravel()  # (V^T h)^2
        self.bb, self.n, self.s = float(np.sum(bb)), float(n), s

    def gcv(self, L, chunk=64):
        """``(GCV score, rss, edf)`` at the relative weights ``L`` (NaN where ``n - edf <= 0.5``)."""
        L = np.atleast_1d(np.asarray(L, dtype=float))
        rss, edf = np.empty(len(L)), np.empty(len(L))
        for k in range(0, len(L), chunk):
            inv = 1.0 / (1.0 + L[k:k + chunk, None] * np.maximum(self.D, 0.0)[None, :])
            edf[k:k + chunk] = inv.sum(1)
            rss[k:k + chunk] = self.bb - 2 * (self.h2 * inv).sum(1) + (self.h2 * inv**2).sum(1)
        rss = np.maximum(rss, 0.0)
        return gcv_score(self.n, rss, edf), rss, edf


def _diagonal(ra, rb, ca, cb, values, Vs, Vt):
    """``diag((Vs (x) Vt)^T P (Vs (x) Vt))`` as ``(M, N)``, from ``P``'s nonzeros, a t-offset at a time."""
    M, N = Vs.shape[0], Vt.shape[0]
    pairs, index = np.unique(ra * M + ca, return_inverse=True)  # the (a, a') blocks holding nonzeros
    Y = np.zeros((len(pairs), N))
    for d in np.unique(cb - rb):
        on = cb - rb == d
        Q = sp.csr_array((values[on], (index[on], rb[on])), shape=(len(pairs), N))
        W = np.zeros((N, N))
        lo, hi = max(0, -d), min(N, N - d)
        W[lo:hi] = Vt[lo:hi] * Vt[lo + d:hi + d]  # W[b, j] = Vt[b, j] Vt[b + d, j]
        Y += Q @ W
    a, a2 = np.divmod(pairs, M)
    return (Vs[a] * Vs[a2]).T @ Y


def locate(curve, grid, P):
    """``(ln L, model)``: the surrogate's minimum and score (of ``ln L``), or None where it is not to be trusted."""
    factors = kronecker_factors(curve.G, getattr(curve, "shape", (0, 0)))
    if factors is None:
        return None
    for F in factors:  # Gs, Gt nearly singular (knot spans without grid lines): no basis to work in
        values = np.linalg.eigvalsh(F)
        if not values[0] > DEFINITE * values[-1]:
            return None
    try:
        surrogate = KroneckerSurrogate(*factors, P, curve.h, curve.bb, curve.n, curve.s)
    except (np.linalg.LinAlgError, ValueError):
        return None
    per_decade = 10
    top = np.log10(grid[-1]) + SCAN_ABOVE
    L = np.logspace(np.log10(grid[0]), top, int((top - np.log10(grid[0])) * per_decade) + 1)
    scores, rss, _ = surrogate.gcv(L)
    if not np.any(np.isfinite(scores)):
        return None
    best = int(np.nanargmin(scores))
    if best in (0, len(L) - 1) or not rss[best] > 1e-12 * max(surrogate.bb, 1e-300):
        return None  # the minimum at an end, or data in the penalty's null space: the grid decides
    side = scores[[max(best - per_decade, 0), min(best + per_decade, len(L) - 1)]]
    if not np.all(side > scores[best] * (1 + 1e-7)):
        return None  # a flat tail: the grid's rules for ties decide
    model = lambda x: surrogate.gcv(np.exp(x))[0]  # noqa: E731
    x = np.linspace(np.log(L[best - 1]), np.log(L[best + 1]), 201)
    return float(x[int(np.nanargmin(model(x)))]), model


def refine_near(score, x0, step=STEP_DECADES * np.log(10), xtol=XTOL, most=40, model=None):
    """``(x, xs, fs)``: the exact ``score`` (of ``ln L``) minimized near ``x0``; None without a bracket.

    Three points ``x0 - step, x0, x0 + step``; downhill steps (doubling) until
    the best point taken is between two others; then successive parabolic
    interpolation through the best point and its nearest neighbours on either
    side (a golden-section step into the wider side where the vertex falls
    outside them or onto a neighbour, or where the bracket has not halved in
    two steps, as in Brent's method) until the vertex is within ``xtol`` of the
    best point, or the score is flat to rounding towards a neighbour.  At most
    ``most`` evaluations; a NaN score (an indefinite system) ends the walk.
    ``model`` (a vectorized cheap score, the surrogate's): the next point
    minimizes ``model`` plus the parabola through the exact scores' differences
    from it, which keeps the curve's asymmetry that a parabola alone misses.
    """
    seen = {}

    def f(x):
        if x not in seen:
            seen[x] = float(score(x))
            if not np.isfinite(seen[x]):
                raise FloatingPointError
        return seen[x]

    widths = []
    try:
        for x in (x0 - step, x0, x0 + step):
            f(x)
        while len(seen) < most:
            xs = sorted(seen)
            i = int(np.argmin([seen[x] for x in xs]))
            if i in (0, len(xs) - 1):  # downhill, doubling
                far = xs[i] + (xs[i] - xs[1 if i == 0 else -2]) * 2
                f(far)
                continue
            a, b, c = xs[i - 1], xs[i], xs[i + 1]
            if min(seen[a], seen[c]) - seen[b] <= FLAT * abs(seen[b]):
                break  # flat to rounding towards a neighbour: the score cannot place the minimum closer
            u = _vertex(a, b, c, seen[a], seen[b], seen[c]) if model is None else _corrected(model, a, b, c, seen)
            if a < u < c and abs(u - b) < xtol:
                break  # the vertex is the best point, to xtol
            widths.append(c - a)
            slow = len(widths) > 2 and widths[-1] > 0.5 * widths[-3]  # Brent's rule: not halved in two steps
            if slow or not (a < u < c) or min(abs(u - a), abs(c - u)) < 0.1 * xtol:
                u = b - GOLDEN * (b - a) if b - a > c - b else b + GOLDEN * (c - b)  # into the wider side
                widths.clear()
            if f(u) > seen[b]:
                model = None  # the corrected model missed: plain parabolas from here
        else:
            return None
    except FloatingPointError:
        return None
    xs = np.array(sorted(seen))
    fs = np.array([seen[x] for x in xs])
    return float(xs[np.argmin(fs)]), xs, fs


def _corrected(model, a, b, c, seen, points=401):
    """The minimizer in ``[a, c]`` of ``model`` plus the parabola through ``score - model`` at ``a, b, c``."""
    x = np.linspace(a, c, points)
    knots = np.array([a, b, c])
    diff = np.array([seen[a], seen[b], seen[c]]) - model(knots)
    values = model(x) + np.polyval(np.polyfit(knots, diff, 2), x)
    k = int(np.nanargmin(values)) if np.any(np.isfinite(values)) else points // 2
    if 0 < k < points - 1:  # between its neighbours on the fine grid
        return _vertex(x[k - 1], x[k], x[k + 1], values[k - 1], values[k], values[k + 1])
    return float(x[k])


def _vertex(a, b, c, fa, fb, fc):
    """The abscissa of the parabola's vertex through ``(a, fa), (b, fb), (c, fc)`` (NaN if flat)."""
    p = (b - a) ** 2 * (fb - fc) - (b - c) ** 2 * (fb - fa)
    q = (b - a) * (fb - fc) - (b - c) * (fb - fa)
    return b - 0.5 * p / q if q != 0 else np.nan
