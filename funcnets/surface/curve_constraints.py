"""Prescribed isoparametric curves as linear equality constraints on a control net.

The mixed problem of the paper's Sec. 7: a surface that *interpolates* given
isoparametric curves and *approximates* data points.  For the tensor-product
surface ``S(s, t) = sum_ab P[a, b] B_a(s) N_b(t)`` (``M x N`` control points,
knots ``(U, V)``, degrees ``(p, q)``) the isoparametric curve at ``s = s_i`` is
the B-spline curve in t with control points ``sum_a B_a(s_i) P[a, :]``.  It is
the prescribed curve ``g_i`` exactly when ``g_i`` lies in the t-spline space
``(V, q)`` with coefficients ``c_i`` and ::

    sum_a B_a(s_i) P[a, b] = c_i[b]             b = 0..N-1

-- ``N`` linear equations on the control net.  Likewise a curve ``f_j`` at
``t = t_j`` gives ``sum_b N_b(t_j) P[a, b] = e_j[a]``, ``a = 0..M-1``.  Least
squares under these equalities is the mixed problem.

A curve on a *subset* of the surface's knots (of a degree not above the
surface's, its knots' multiplicities raised by the degree difference) lies in
the space exactly: knot insertion and degree elevation
(:func:`funcnets.surface.curve.embedding_matrix`) give its ``c_i``.  Any other
curve is refused, with the reason.  An s-curve and a t-curve share the point
``S(s_i, t_j)``: they must meet there (eq. 19), and one of their equations is
then redundant; :func:`isocurve_constraints` drops such dependent rows.

Examples
--------
>>> import numpy as np
>>> from scipy.interpolate import BSpline
>>> from funcnets.surface.knots import uniform_knots
>>> U = V = uniform_knots(4, 3)                                  # 4 x 4 cubic control net
>>> edge = BSpline(V, np.c_[np.zeros(4), np.linspace(0, 1, 4), np.zeros(4)], 3)   # S(0, t)
>>> C, d = isocurve_constraints({"s": [(0.0, edge)]}, (U, V), 3)
>>> C.shape, d.shape                                             # P[0, b] = edge's control points
((4, 16), (4, 3))
>>> np.flatnonzero(C[1]).tolist(), d[1].round(6).tolist()
([1], [0.0, 0.333333, 0.0])
"""

import numpy as np
import scipy.linalg as sla
from scipy.interpolate import BSpline

from ..errors import DataError, ParameterError
from .bspline_surface import _degree_pair
from .curve import as_bspline, embedding_matrix, space_difference
from .gordon import TOLERANCE, check_crossings, curve_evaluator
from .knots import check_knots

__all__ = ["isocurve_constraints"]

#: Rows whose pivot in the QR factorization of C^T falls below this (relative) are dependent.
RANK_TOLERANCE = 1e-10


def isocurve_constraints(curves, knots, degree, *, tol=TOLERANCE, independent=True):
    """Linear equality constraints ``C @ P.reshape(M * N, d) = d`` for prescribed curves.

    Parameters
    ----------
    curves : dict
        ``{"s": [(s_i, g_i), ...], "t": [(t_j, f_j), ...]}`` (either key may
        be left out): ``g_i`` is the curve ``t -> S(s_i, t)``, ``f_j`` the
        curve ``s -> S(s, t_j)``; each a ``scipy.interpolate.BSpline``
        (coefficients ``(n, d)`` or ``(n,)``) or a
        :class:`~funcnets.surface.curve.BSplineCurve`, clamped on [0, 1].
        Parameters in [0, 1], in any order, distinct within a family.
    knots : pair of array_like
        The surface's clamped knot vectors ``(U, V)`` (lengths ``M + p + 1``,
        ``N + q + 1``).
    degree : int or (p, q)
        The surface's degrees.
    tol : float, default 1e-8
        Tolerance of the crossing conditions ``g_i(t_j) = f_j(s_i)`` and of
        the consistency of dependent rows, relative to ``max(1, largest
        coordinate magnitude)``.
    independent : bool, default True
        Drop the rows that depend on others (one per crossing of an s-curve
        with a t-curve, and any more when more curves are given than the net
        can carry), so that ``C`` has full row rank.

    Returns
    -------
    C : ndarray, shape (k, M * N)
        Over the row-major control net: column ``a * N + b`` is ``P[a, b]``
        (``a`` along s, ``b`` along t), i.e. ``P.reshape(M * N, d)``.
    d : ndarray, shape (k, dim)
        The right-hand sides, one column per coordinate.

    With ``independent=False`` the rows are, in this order: for every
    s-curve (in the order given) ``N`` rows ``b = 0..N-1`` with
    ``C[r, a * N + b] = B_a(s_i)`` and ``d[r] = c_i[b]``; then for every
    t-curve ``M`` rows ``a = 0..M-1`` with ``C[r, a * N + b] = N_b(t_j)`` and
    ``d[r] = e_j[a]`` (``c_i``, ``e_j``: the curves' coefficients in the
    surface's spline spaces).  With ``independent=True`` a subset of these
    rows, in the same order.

    Raises
    ------
    DataError
        No curves, a curve that is not a B-spline, a curve outside the
        surface's spline space (the message says why: degree, or the knots
        that are missing), parameters outside [0, 1] or repeated, curves of
        different dimensions, an s-curve and a t-curve that do not meet, or
        curves that over-determine the net inconsistently.
    ParameterError
        Keys other than "s" and "t", bad degrees.
    BasisError
        Knot vectors that are not clamped on [0, 1] or of the wrong length.

    Examples
    --------
    The boundary ``s = 0`` of a bilinear 2 x 2 net and the boundary ``t = 0``
    share the corner ``P[0, 0]``: 2 + 2 equations, one of them redundant.

    >>> import numpy as np
    >>> from scipy.interpolate import BSpline
    >>> line = lambda a, b: BSpline([0, 0, 1, 1], np.array([a, b], dtype=float), 1)
    >>> curves = {"s": [(0.0, line([0, 0], [0, 1]))], "t": [(0.0, line([0, 0], [1, 0]))]}
    >>> C, d = isocurve_constraints(curves, ([0, 0, 1, 1], [0, 0, 1, 1]), 1)
    >>> C.tolist(), d.tolist()
    ([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]], [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    >>> isocurve_constraints(curves, ([0, 0, 1, 1], [0, 0, 1, 1]), 1, independent=False)[0].shape
    (4, 4)
    """
    (p, q) = _degree_pair(degree, "isocurve_constraints")
    U, V = _surface_knots(knots, (p, q))
    M, N = len(U) - p - 1, len(V) - q - 1
    s_curves, t_curves = _families(curves)
    s_rows = [_curve_rows(x, c, f"curves['s'][{k}]", (U, p), (V, q), "t") for k, (x, c) in enumerate(s_curves)]
    t_rows = [_curve_rows(x, c, f"curves['t'][{k}]", (V, q), (U, p), "s") for k, (x, c) in enumerate(t_curves)]
    _check_dims(s_rows + t_rows)
    if s_curves and t_curves:
        _check_meet(s_curves, t_curves, tol)
    C = np.vstack([np.kron(b[None, :], np.eye(N)) for b, _ in s_rows]
                  + [np.kron(np.eye(M), b[None, :]) for b, _ in t_rows])
    d = np.vstack([c for _, c in s_rows + t_rows])
    return _independent_rows(C, d, tol) if independent else (C, d)


def _surface_knots(knots, degree):
    if not isinstance(knots, (tuple, list)) or len(knots) != 2:
        raise ParameterError("The 'knots' parameter of isocurve_constraints must be a pair (U, V) of "
                             "the surface's knot vectors.")
    out = []
    for k, deg, name in zip(knots, degree, "st"):
        k = np.asarray(k, dtype=float).ravel()
        out.append(check_knots(k, len(k) - deg - 1, deg, name))
    return out


def _families(curves):
    if not isinstance(curves, dict) or set(curves) - {"s", "t"}:
        extra = sorted(set(curves) - {"s", "t"}) if isinstance(curves, dict) else type(curves).__name__
        raise ParameterError("The 'curves' parameter of isocurve_constraints must be a dict with the "
                             f"keys 's' and/or 't'. Got {extra!r} instead.")
    families = []
    for key in "st":
        pairs = list(curves.get(key, []))
        if any(not isinstance(pr, (tuple, list)) or len(pr) != 2 for pr in pairs):
            raise DataError(f"curves['{key}'] must be a list of pairs (parameter, curve).")
        values = [_value(x, f"curves['{key}']", k) for k, (x, _) in enumerate(pairs)]
        seen = {}
        for k, x in enumerate(values):
            if any(abs(x - y) <= 1e-12 for y in seen):
                raise DataError(f"curves['{key}'][{k}] is at {key} = {x:.6g}, where another curve of "
                                f"the family already is; give each parameter once.")
            seen[x] = k
        families.append([(x, c) for x, (_, c) in zip(values, pairs)])
    if not families[0] and not families[1]:
        raise DataError("curves holds no curves: give curves={'s': [(s_i, g_i), ...], 't': "
                        "[(t_j, f_j), ...]}.")
    return families


def _value(x, family, k):
    try:
        x = float(x)
    except (TypeError, ValueError):
        raise DataError(f"{family}[{k}] must start with its parameter, a number in [0, 1]. "
                        f"Got {type(x).__name__}.") from None
    if not 0.0 <= x <= 1.0:
        raise DataError(f"{family}[{k}] is at {x!r}, outside the surface's parameters [0, 1].")
    return x


def _curve_rows(x, curve, name, across, along, direction):
    """``(B(x) over the other direction's basis, the curve's coefficients (n, d))``."""
    (K, k), (L, l) = across, along
    spline = as_bspline(curve, name)
    if spline is None:
        raise DataError(
            f"The curve {name} must be a B-spline (scipy BSpline or BSplineCurve) to be matched "
            f"exactly; got {type(curve).__name__}. Fit the measured curve first, on the surface's "
            f"{direction}-knots: fn.surface.fit_curve(points, size={len(L) - l - 1}, degree={l}, "
            f"knots=<the surface's {direction}-knots>)."
        )
    knots, deg, coef = spline
    reason = space_difference(knots, deg, L, l)
    if reason:
        raise DataError(
            f"The curve {name} is not in the surface's spline space along {direction} (degree {l}, "
            f"{len(L) - l - 1} control points): {reason}. Refit it with fit_curve(..., "
            f"degree={l}, knots=<the surface's {direction}-knots>), or give the surface knots that "
            "contain the curve's."
        )
    b = BSpline.design_matrix(np.array([x]), K, k).toarray()[0]
    return b, embedding_matrix(knots, deg, L, l) @ coef


def _check_dims(rows):
    dims = [c.shape[1] for _, c in rows]
    if len(set(dims)) > 1:
        raise DataError(f"Every curve must have the same dimension; got d = {sorted(set(dims))}.")


def _check_meet(s_curves, t_curves, tol):
    g_eval = [curve_evaluator(c, f"curves['s'][{k}]") for k, (_, c) in enumerate(s_curves)]
    f_eval = [curve_evaluator(c, f"curves['t'][{k}]") for k, (_, c) in enumerate(t_curves)]
    s = np.array([x for x, _ in s_curves])
    t = np.array([x for x, _ in t_curves])
    check_crossings(g_eval, s, f_eval, t, tol, names=("curves['s']", "curves['t']"))


def _independent_rows(C, d, tol):
    """The rows of a pivoted QR basis of C's row space (in their order); checks the others."""
    _, R, piv = sla.qr(C.T, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    rank = int(np.sum(diag > RANK_TOLERANCE * max(diag[0], 1e-300))) if diag.size else 0
    keep = np.sort(piv[:rank])
    drop = np.setdiff1d(np.arange(len(C)), keep)
    if drop.size:
        weights = np.linalg.lstsq(C[keep].T, C[drop].T, rcond=None)[0]     # C[drop] = w^T C[keep]
        gap = np.abs(weights.T @ d[keep] - d[drop])
        scale = max(1.0, float(np.max(np.abs(d))))
        if np.max(gap) > tol * scale:
            raise DataError(
                f"The curves over-determine the control net inconsistently: {drop.size} of their "
                f"{len(C)} equations follow from the others but disagree with them by up to "
                f"{np.max(gap):.3g}. Give fewer curves (at most as many as control points in each "
                "direction, and not more within one knot span than the degree allows) or curves "
                "taken from one surface."
            )
    return C[keep], d[keep]
