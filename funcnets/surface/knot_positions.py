"""Knot positions refined by least squares: free knots for a fit to a tolerance.

``fit_surface(..., tolerance=T, refine_positions=True)`` moves the interior
knots of every round (both directions together) to minimize the residual sum
of squares of the least-squares fit with those knots -- the free-knot problem
(Jupp 1978; Dierckx 1993, Sec. 4.2 and 5.4).  The control points are not
unknowns of the search: each evaluation is the learner's linear fit with the
candidate knots (variable projection, Golub and Pereyra 1973), and the knots
are parameterized by the logarithms of their gaps (``gaps = softmax(z)``, a
form of Jupp's transformation), so they stay ordered and inside (0, 1) for
any ``z``.  The search is scipy's Levenberg-Marquardt
(``scipy.optimize.least_squares(method="lm")``) with a forward-difference
Jacobian: a few fits per unknown and step, so it is meant for small knot
counts.  A candidate whose system is singular (knots crowding a span without
data) scores a large residual, and the search keeps away from it.

Exact data from a spline whose knots lie between the data parameters are
then recovered with its knot count, where the inserted knots start close
enough to the true ones (a least-squares search finds a local minimum).
"""

import numpy as np
from scipy.optimize import least_squares

from ..errors import FuncNetError
from .learner import SurfaceLearner

__all__ = ["optimize_positions", "MAX_EVALUATIONS"]

#: Fits at most in one search (function and Jacobian evaluations together).
MAX_EVALUATIONS = 400
#: The least gap between knots the search starts from (coincident knots have a gap of 0).
MIN_GAP = 1e-9


def optimize_positions(data, U, V, degree, smoothing=None, roughness="auto", refine_t=True):
    """The knot vectors ``(U, V)`` with their interior knots moved to a (local) least-squares optimum.

    Returns the given vectors where the search does not lower the residual.
    """
    (p, q) = degree
    inner = [U[p + 1: len(U) - p - 1], V[q + 1: len(V) - q - 1]]
    moving = [len(inner[0]) > 0, refine_t and len(inner[1]) > 0]
    if not any(moving):
        return U, V
    sizes = [len(k) + 1 if m else 0 for k, m in zip(inner, moving)]
    x0 = np.concatenate([np.log(np.maximum(np.diff(np.r_[0.0, k, 1.0]), MIN_GAP)) for k, m in zip(inner, moving) if m])
    worst = 10.0 * (np.sqrt(np.sum(data.values**2)) + 1.0)

    def knots_at(x):
        out, at = [], 0
        for k, m, n, d in zip(inner, moving, sizes, degree):
            new = _from_gaps(x[at: at + n]) if m else k
            at += n
            out.append(np.r_[np.zeros(d + 1), new, np.ones(d + 1)])
        return out

    def residual(x):
        Ux, Vx = knots_at(x)
        if not (np.all(np.isfinite(Ux)) and np.all(np.isfinite(Vx))):
            return np.full(data.values.size, worst / np.sqrt(data.values.size))
        try:
            surf = SurfaceLearner(Ux, Vx, degree, data.layout, smoothing, None, roughness)(data)
        except FuncNetError:
            return np.full(data.values.size, worst / np.sqrt(data.values.size))
        fit = surf(data.s, data.t, grid=data.layout == "grid")
        r = fit - data.values
        if data.weights is not None:
            r = r * np.sqrt(data.weights)[..., None]
        return r.ravel()

    start = residual(x0)
    found = least_squares(residual, x0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                          max_nfev=MAX_EVALUATIONS)
    if not found.x.size or np.sum(found.fun**2) >= np.sum(start**2):
        return U, V
    return tuple(knots_at(found.x))


def _from_gaps(z):
    """Interior knots from the logarithms of their ``len(z)`` gaps (a softmax: ordered, in (0, 1))."""
    g = np.exp(z - z.max())
    return np.cumsum(g / g.sum())[:-1]
