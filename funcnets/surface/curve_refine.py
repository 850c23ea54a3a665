"""A curve to a tolerance: FITPACK's knot placement on one banded least-squares solve a round.

:func:`funcnets.surface.fit_curve` with ``tolerance=`` (and without
``refine_positions``) runs here.  The points, parameters and weights are
checked once, by ``fit_curve``; every round then re-runs only the curve
learner's solve on the new knot vector (the learner of
:func:`funcnets.models.parametric_curve` with a B-spline family is linear least
squares in the control points), not the public fit:

1. the design is banded: each point meets ``degree + 1`` B-splines
   (:func:`funcnets.bases.bspline_kernels.basis_rows`), so the normal
   equations ``B^T W B P = B^T W X`` have ``degree`` bands above the diagonal;
   they are summed in band storage and solved by a banded Cholesky
   factorization (LAPACK ``pbsv`` through :func:`scipy.linalg.solveh_banded`),
   one per round, all coordinates at once;
2. the knots are FITPACK's (Dierckx 1993, *Curve and Surface Fitting with
   Splines*, Sec. 5.2.1; routines ``fpcurf`` and ``fpknot`` of ``curfit``,
   which scipy's ``splrep``/``make_splrep`` run): the residual energy of each
   point (its weighted squared distance; for ``norm="max"`` its squared excess
   over the tolerance) is summed per knot span (``fpint``, :func:`span_energies`:
   the first point of a span gives half to the span below), and each new knot goes into the span of the
   largest sum that has data parameters strictly inside, at the middle one of
   them (the upper middle of an even count, as ``fpknot``); the split span's
   sum is shared between its halves in proportion to the parameters each
   keeps, so the next knot of the same round may split a half again;
3. ``nplus`` knots a round, by FITPACK's rule
   (:func:`fitpack_count`); once the tolerance holds,
   the last round's knots are cut to the shortest prefix, in their order of
   insertion, that still meets it (bisection, rounds marked ``"trim"``).

The result is the least-squares spline with its knots: scipy's
``make_lsq_spline(s, x, knots, degree, w=weights)`` gives the same control
points to rounding (the tests check it).  Unlike ``make_splrep``, no
smoothing parameter is sought once the knots are found: the fit keeps its
least-squares residual, at most the tolerance.

Examples
--------
>>> import numpy as np
>>> from funcnets.surface import fit_curve
>>> x = np.linspace(0, 1, 200)
>>> curve = fit_curve(np.abs(x - 0.37), params=x, tolerance=1e-4)     # a kink at 0.37
>>> bool(curve.metadata["rms_error"] <= 1e-4), curve.size < 20
(True, True)
"""

import numpy as np
from scipy.linalg import lapack

from ..bases.bspline_kernels import MIN_FIT_ROWS, basis_rows, kernels
from ..learn.tensor._grid import band_gram

__all__ = ["BandedCurveFit", "GramBand", "span_energies", "fitpack_knots", "fitpack_count", "distinct_knots"]

#: LAPACK's banded Cholesky solve (``pbsv``; :func:`scipy.linalg.solveh_banded` calls it after
#: checks the rounds do not need: the band is built here, finite and of the right shape).
_PBSV = lapack.get_lapack_funcs("pbsv", (np.empty(1),))


class BandedCurveFit:
    """The least-squares curve through points ``X`` at parameters ``s`` for a given knot vector.

    ``s`` ``(n,)`` in [0, 1], ``X`` ``(n, d)`` and ``weights`` ``(n,)`` (or None)
    are trusted (checked by ``fit_curve``).  Calling it with a clamped knot
    vector returns ``(P, fitted)``: the control points ``(M, d)`` and the
    curve at the data ``(n, d)``; it raises :class:`numpy.linalg.LinAlgError`
    where the normal matrix is not positive definite (a basis function
    without data, weights zero where it lives).

    >>> import numpy as np
    >>> s = np.linspace(0, 1, 50)
    >>> P, fitted = BandedCurveFit(s, np.c_[s**3], None, 3)(np.r_[0, 0, 0, 0, 0.5, 1, 1, 1, 1])
    >>> bool(np.allclose(fitted[:, 0], s**3))
    True
    """

    def __init__(self, s, X, weights, degree):
        self.s, self.X, self.w, self.degree = np.ascontiguousarray(s, dtype=float), X, weights, int(degree)
        self._columns = np.arange(self.degree + 1)
        self._kernels = kernels()  # looked up once: the rounds call the compiled rows directly

    def _rows(self, knots):
        """:func:`~funcnets.bases.bspline_kernels.basis_rows` of the points for ``knots``."""
        if self._kernels is None:
            return basis_rows(self.s, knots, self.degree)
        first, values = np.empty(len(self.s), dtype=np.int64), np.empty((len(self.s), self.degree + 1))
        self._kernels.basis_rows(self.s, knots, self.degree, len(knots) - self.degree - 1, first, values)
        return first, values

    def __call__(self, knots):
        k, d = self.degree, self.X.shape[1]
        M = len(knots) - k - 1
        first, B = self._rows(knots)
        wB = B if self.w is None else B * self.w[:, None]
        at = first[:, None] + self._columns  # the columns of each row's nonzero B-splines
        band = band_gram(first, B, M, None if self.w is None else wB)
        flat, rhs = at.ravel(), np.empty((M, d))
        for j in range(d):
            rhs[:, j] = np.bincount(flat, (wB * self.X[:, j, None]).ravel(), minlength=M)
        _, P, info = _PBSV(band, rhs, lower=1, overwrite_ab=1, overwrite_b=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"the normal matrix is not positive definite (LAPACK pbsv info {info})")
        return P, np.einsum("ij,ijk->ik", B, P[at])


class GramBand:
    """``B^T W B`` of a spline design in LAPACK's upper band storage ``(degree + 1, M)``, from its rows:
    :func:`~funcnets.learn.tensor._grid.band_gram`'s lower band, stored the other way.

    ``first`` ``(n,)`` and ``B`` ``(n, degree + 1)``: each row's first column and
    its nonzero values (:func:`~funcnets.bases.bspline_kernels.basis_rows`);
    ``wB`` the rows times their weights (``B`` unweighted).

    >>> B = np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]])
    >>> GramBand(1)(np.array([0, 0, 0]), B, 2).tolist()      # [[., G01], [G00, G11]]
    [[0.0, 0.25], [1.25, 1.25]]
    """

    def __init__(self, degree):
        self.degree = int(degree)

    def __call__(self, first, B, M, wB=None):
        lower, k = band_gram(first, B, M, wB), self.degree
        upper = np.zeros_like(lower)
        for o in range(k + 1):
            upper[k - o, o:] = lower[o, :M - o]
        return upper


def span_energies(u, energy, edges, span=None, split=True, coord=False):
    """FITPACK's ``fpint``: the sum of ``energy`` (per point) over the points of each knot span.

    ``edges`` the distinct knots (the spans' ends).  A point belongs to the
    span ``edges[j] <= u < edges[j + 1]`` (the last span closed): a point on an
    interior knot to the span above, as FITPACK puts it -- ``fporde`` for
    ``surfit`` (scipy's ``SmoothBivariateSpline``), the loops over the points
    in ``fpcurf`` (``curfit``: ``splrep``, ``make_splrep``) and ``fpgrre``
    (``regrid``: ``RectBivariateSpline``).  With ``split`` (``fpcurf`` and
    ``fpgrre``, whose knots are data parameters), the first point at or past
    each interior knot gives half its energy to the span below (the point on
    the knot is shared by its two spans); without (``fpsurf``, whose knots lie
    between the points), none is shared.  ``u`` is sorted where ``split``
    (a curve's parameters, a grid's lines); ``span``, each point's span where
    it is known already (:class:`~funcnets.surface.tolerance_scattered.PanelKnots`
    keeps it between rounds).  All of ``fpcurf``, ``fpgrre`` and ``fpsurf``
    assume every span has data; here a span without any gets 0 and takes no
    half from the span above.  ``coord``: also the sums of ``energy * u`` per
    span (``fpsurf``'s ``coord``; without ``split`` only), returned after
    fpint.  The sums are ``np.bincount``'s, point by point; from
    :data:`~funcnets.bases.bspline_kernels.MIN_FIT_ROWS` points the compiled
    kernels take them, both in one pass (``span_sums``: the same sums in the
    same order, so the same to the last bit).

    >>> span_energies(np.array([0.0, 0.5, 1.0]), np.array([1.0, 2.0, 4.0]), np.array([0.0, 0.5, 1.0])).tolist()
    [2.0, 5.0]
    >>> span_energies(np.array([0.0, 0.5, 1.0]), np.array([1.0, 2.0, 4.0]), np.array([0.0, 0.5, 1.0]),
    ...               split=False).tolist()
    [1.0, 6.0]
    >>> [a.tolist() for a in span_energies(np.array([0.0, 0.5, 1.0]), np.array([1.0, 2.0, 4.0]),
    ...                                    np.array([0.0, 0.5, 1.0]), split=False, coord=True)]
    [[1.0, 6.0], [0.0, 5.0]]
    """
    if coord and split:
        raise ValueError("span_energies: coord is fpsurf's, without split")  # a programming error
    inner = edges[1:-1]
    if span is None:
        span = np.searchsorted(inner, u, "right")
    fpint, moment = _span_sums(u, energy, span, len(edges) - 1, coord)
    if coord:
        return fpint, moment
    if split and len(inner):
        first = np.searchsorted(u, inner, "left")  # the first point at or past each interior knot
        ok = first < len(u)
        j, first = np.flatnonzero(ok) + 1, first[ok]
        own = span[first] == j  # in the span above that knot (else that span has no data)
        j, half = j[own], 0.5 * energy[first[own]]
        fpint[j] -= half  # (each knot once: no repeated index)
        fpint[j - 1] += half
    return fpint


def _span_sums(u, energy, span, n_spans, coord):
    """``(fpint, coord)`` of :func:`span_energies` before any split (``coord`` None unless asked for)."""
    compiled = kernels(len(span), MIN_FIT_ROWS)
    if compiled is None:
        return (np.bincount(span, energy, minlength=n_spans),
                np.bincount(span, energy * u, minlength=n_spans) if coord else None)
    fpint, moment = np.zeros(n_spans), np.zeros(n_spans if coord else 0)
    compiled.span_sums(span, energy, u, fpint, moment)
    return fpint, moment if coord else None


def fitpack_knots(edges, distinct, fpint, nplus, limit):
    """Up to ``nplus`` new knots by FITPACK's ``fpknot``, in their order of insertion.

    ``edges`` the distinct knots (the spans' ends), ``distinct`` the sorted
    distinct data parameters, ``fpint`` the energy per span
    (:func:`span_energies`), ``limit`` how many knots may be added at most.
    Each knot goes into the span of largest positive ``fpint`` with
    parameters strictly inside, at the upper middle one; the span's energy is
    then shared by its halves in proportion to the parameters each keeps.

    >>> fitpack_knots(np.r_[0, 1.0], np.arange(11) / 10, np.array([1.0]), 2, 5)
    [0.5, 0.3]
    """
    lo = np.searchsorted(distinct, edges[:-1], "right")  # first parameter strictly inside
    count = np.searchsorted(distinct, edges[1:], "left") - lo
    energy = np.where(count > 0, fpint, -1.0).tolist()  # -1: no parameter inside, never split
    lo, count, new = lo.tolist(), count.tolist(), []
    for _ in range(min(nplus, limit)):
        j = max(range(len(energy)), key=energy.__getitem__)  # the first of the largest, as fpknot
        if energy[j] <= 0:
            break
        half, total, e = count[j] // 2, count[j], energy[j]
        rest = total - half - 1
        new.append(float(distinct[lo[j] + half]))
        lo[j: j + 1] = [lo[j], lo[j] + half + 1]
        count[j: j + 1] = [half, rest]
        energy[j: j + 1] = [e * half / total if half else -1.0, e * rest / total if rest else -1.0]
    return new


def fitpack_count(nplus, fp, drop, target):
    """FITPACK's number of knots to add next (``fpcurf``, ``fpregr``): 1 while none was added, then
    ``min(2 nplus, max(nplus (fp - target) / drop, nplus / 2, 1))``, ``drop`` the energy the last
    ``nplus`` knots took away (twice as many where it is negligible).

    >>> fitpack_count(0, 1.0, 0.0, 0.1), fitpack_count(2, 1.0, 0.5, 0.1), fitpack_count(4, 1.0, 0.0, 0.1)
    (1, 3, 8)
    """
    if nplus == 0:
        return 1
    npl1 = 2 * nplus
    if drop > 1e-3 * max(target, 1e-300):
        npl1 = int(nplus * (fp - target) / drop)
    return min(2 * nplus, max(npl1, nplus // 2, 1))


def distinct_knots(knots):
    """The distinct entries of a sorted knot vector (the ends of its spans).

    >>> distinct_knots(np.r_[0, 0, 0.5, 0.5, 1, 1.0]).tolist()
    [0.0, 0.5, 1.0]
    """
    keep = np.ones(len(knots), dtype=bool)
    np.greater(knots[1:], knots[:-1], out=keep[1:])
    return knots[keep]
