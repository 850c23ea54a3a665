"""Knot vectors of the B-spline surfaces: clamped on [0, 1].

Terminology, stated once: ``degree`` is the polynomial degree ``p`` of the
pieces (the paper's "order" is ``p + 1``); a direction with ``M`` control
points has a knot vector of length ``M + p + 1`` whose first and last
``p + 1`` entries are 0 and 1 (a *clamped*, or in the paper's words
*nonperiodic*, knot vector: the surface passes through the corner control
points).

Placement rules (``knots=`` of :func:`funcnets.surface.fit_surface`):

``"uniform"``
    ``M - p - 1`` uniformly spaced interior knots.  The paper's choice.
``"averaging"``
    The NURBS Book's rule for least-squares approximation (Piegl & Tiller,
    eq. 9.69): with the ``m + 1`` sorted parameter values ``u_0..u_m`` and
    ``d = (m + 1) / (M - p)``, the interior knot ``j = 1..M-p-1`` is
    ``(1 - a) u_{i-1} + a u_i`` with ``i = floor(j d)`` and ``a = j d - i``.
    Every knot span then holds about the same number of parameters, which
    guarantees data under every basis function (the Schoenberg-Whitney
    condition) for any parameter distribution.
array
    A full knot vector (length ``M + p + 1``, clamped on [0, 1]) or only the
    ``M - p - 1`` interior knots.

Knot insertion (the refinement of :mod:`funcnets.surface.tolerance`):
:func:`split_point` is where a span is split -- FITPACK's rule (Dierckx 1993,
Sec. 5.2.1, routine ``fpknot``): at the middle one of the data parameters
lying strictly inside the span, so that every new span keeps data and a span
without interior data is never split -- and :func:`insert_knot` puts it in.

Examples
--------
>>> from funcnets.surface.knots import uniform_knots, averaging_knots
>>> uniform_knots(6, 3).tolist()
[0.0, 0.0, 0.0, 0.0, 0.3333333333333333, 0.6666666666666666, 1.0, 1.0, 1.0, 1.0]
>>> import numpy as np
>>> averaging_knots(np.linspace(0, 1, 11) ** 2, 5, 2).round(4).tolist()
[0.0, 0.0, 0.0, 0.0733, 0.4033, 1.0, 1.0, 1.0]
"""

from functools import lru_cache

import numpy as np

from ..errors import BasisError, ParameterError

__all__ = ["uniform_knots", "averaging_knots", "resolve_knots", "check_knots", "split_point",
           "insert_knot"]


def uniform_knots(n_basis, degree):
    """Clamped knot vector on [0, 1] with uniformly spaced interior knots.

    >>> uniform_knots(5, 2).round(4).tolist()
    [0.0, 0.0, 0.0, 0.3333, 0.6667, 1.0, 1.0, 1.0]
    """
    return np.array(_uniform_knots(int(n_basis), int(degree)))  # a fresh array: callers may write to it


@lru_cache(maxsize=256)
def _uniform_knots(n_basis, degree):
    return tuple(_clamp(np.linspace(0.0, 1.0, n_basis - degree + 1)[1:-1], degree).tolist())


def averaging_knots(params, n_basis, degree):
    """Clamped knot vector by the NURBS Book's averaging rule (eq. 9.69).

    ``params`` are the parameter values of the data in this direction (any
    order, repeats allowed; they are sorted here).
    """
    u = np.sort(np.asarray(params, dtype=float).ravel())
    if len(u) < n_basis:
        raise BasisError(
            f"The averaging knot rule needs at least as many parameter values as basis "
            f"functions; got {len(u)} values for {n_basis} functions. Use fewer control points."
        )
    d = len(u) / (n_basis - degree)
    j = np.arange(1, n_basis - degree)
    i = np.floor(j * d).astype(int)
    a = j * d - i
    interior = (1 - a) * u[i - 1] + a * u[np.minimum(i, len(u) - 1)]
    return _clamp(interior, degree)


def resolve_knots(spec, n_basis, degree, params, direction):
    """The knot vector that ``spec`` ("uniform", "averaging" or an array) describes."""
    if isinstance(spec, str):
        if spec == "uniform":
            return uniform_knots(n_basis, degree)
        if spec == "averaging":
            return averaging_knots(params, n_basis, degree)
        raise ParameterError(
            "The 'knots' parameter of fit_surface must be 'uniform', 'averaging', an array "
            f"or a pair of those. Got {spec!r} instead."
        )
    knots = np.asarray(spec, dtype=float).ravel()
    if len(knots) == n_basis - degree - 1:
        knots = _clamp(knots, degree)
    return check_knots(knots, n_basis, degree, direction)


def check_knots(knots, n_basis, degree, direction):
    """Validate a full clamped knot vector on [0, 1]; return it as a float array."""
    knots = np.asarray(knots, dtype=float).ravel()
    where = f"the {direction}-direction"
    if len(knots) != n_basis + degree + 1:
        raise BasisError(
            f"The knot vector of {where} must have {n_basis + degree + 1} entries "
            f"({n_basis} control points of degree {degree}), or give only the "
            f"{n_basis - degree - 1} interior knots. Got {len(knots)} entries instead."
        )
    if not np.all(np.isfinite(knots)) or np.any(np.diff(knots) < 0):
        raise BasisError(f"The knot vector of {where} must be finite and nondecreasing.")
    clamped = np.all(knots[: degree + 1] == 0.0) and np.all(knots[-degree - 1 :] == 1.0)
    if not clamped:
        raise BasisError(
            f"The knot vector of {where} must be clamped on [0, 1]: its first and last "
            f"{degree + 1} entries must be 0 and 1. Got {knots[0]:g}..{knots[-1]:g}."
        )
    inner = knots[degree + 1 : -degree - 1]
    if np.any((inner <= 0) | (inner >= 1)):
        raise BasisError(f"The interior knots of {where} must lie strictly inside (0, 1).")
    _, counts = np.unique(inner, return_counts=True)
    if np.any(counts > degree + 1):
        raise BasisError(
            f"An interior knot of {where} is repeated more than degree + 1 = {degree + 1} "
            "times, which leaves basis functions that are identically zero. Remove the extra copies."
        )
    return knots


def _clamp(interior, degree):
    interior = np.asarray(interior, dtype=float)
    return np.concatenate([np.zeros(degree + 1), interior, np.ones(degree + 1)])


def split_point(knots, values, span):
    """Where span ``span`` (an index among the distinct spans) is split, or None where it cannot be.

    ``values`` are the distinct data parameters of this direction, sorted.
    The new knot is the middle one of those lying strictly inside the span
    (FITPACK's ``fpknot``); a span without such a parameter is not split.

    >>> split_point([0, 0, 0.5, 1, 1], np.linspace(0, 1, 11), 0)
    0.2
    >>> split_point([0, 0, 0.5, 1, 1], np.array([0.0, 0.5, 1.0]), 1) is None
    True
    """
    edges = np.unique(np.asarray(knots, dtype=float))
    lo, hi = np.searchsorted(values, edges[span], "right"), np.searchsorted(values, edges[span + 1], "left")
    if hi <= lo:
        return None
    return float(values[lo + (hi - lo - 1) // 2])


def insert_knot(knots, x):
    """The knot vector with ``x`` inserted (kept sorted).

    >>> insert_knot(np.array([0.0, 0, 1, 1]), 0.25).tolist()
    [0.0, 0.0, 0.25, 1.0, 1.0]
    """
    knots = np.asarray(knots, dtype=float)
    return np.insert(knots, np.searchsorted(knots, x), x)
