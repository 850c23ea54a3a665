"""Does a fitted surface stay with its data?  A :class:`~funcnets.errors.SurfaceFitWarning` where not.

A least-squares surface can be wrong while every solve succeeds: a
parameterization that folds the points (two sheets over one parameter pair),
far more control points than sparse data fix, a hole or an empty corner left
uncontrolled.  Two symptoms are checked after every fit (in memory, streamed
and the surface :func:`~funcnets.surface.select_surface` returns):

* the control net leaves the data's bounding box by more than
  :data:`NET_REACH` times the box's diagonal.  A surface that follows its data
  has its control points near them; a net far beyond lets the surface swing
  far from the data between the points;
* for points with 2 or 3 coordinates, the RMS distance to the data exceeds
  :data:`ERROR_SPREAD` times the data's spread (the RMS distance of the
  points from their centroid): the surface misses them by a good part of
  their extent.  Heights (``d = 1``) are not checked so: their spread is the
  heights' own, and a noisy height field is fitted right when it is missed
  by its noise.

The warning names the fixes that apply: ``params="xy"`` for plane parameters
of x y z points (a height field ``z = f(x, y)`` whose best-fit plane folds),
``smoothing="gcv"`` for an unsmoothed fit, and fewer control points.  The
``funcnets`` command prints it as one line naming its options instead
(:meth:`funcnets.FuncNetWarning.for_cli`).

Examples
--------
>>> import warnings
>>> import numpy as np
>>> import funcnets as fn
>>> rng = np.random.default_rng(0)
>>> xy = rng.uniform(-1, 1, (400, 2))
>>> cloud = np.c_[xy, 0.1 * xy[:, 0] * xy[:, 1]]
>>> with warnings.catch_warnings(record=True) as caught:
...     warnings.simplefilter("always")
...     surf = fn.surface.fit_surface(cloud, size=(5, 5))
>>> [str(w.message) for w in caught if w.category is fn.SurfaceFitWarning]
[]
"""

import numpy as np

from ..errors import SurfaceFitWarning, warn
from ..learn.tensor import ErrorStats

__all__ = ["Box", "check_fit", "check_fit_to_points", "NET_REACH", "ERROR_SPREAD"]

#: A control point farther outside the data's bounding box than this many box diagonals strays.
NET_REACH = 2.0
#: An RMS distance to the data above this fraction of the data's spread misses them.
ERROR_SPREAD = 0.5


class Box:
    """Bounding box ``lo``, ``hi`` (per coordinate) of points; ``+`` widens (for chunked scans)."""

    def __init__(self, lo, hi):
        self.lo, self.hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)

    @classmethod
    def of(cls, X):
        X = np.asarray(X, dtype=float).reshape(-1, np.shape(X)[-1])
        return cls(X.min(axis=0, initial=np.inf), X.max(axis=0, initial=-np.inf))

    def __add__(self, other):
        return Box(np.minimum(self.lo, other.lo), np.maximum(self.hi, other.hi))

    def reach(self, points):
        """Largest distance of ``points (..., d)`` outside the box (0 for points inside)."""
        P = np.asarray(points, dtype=float).reshape(-1, len(self.lo))
        outside = np.maximum(self.lo - P, 0.0) + np.maximum(P - self.hi, 0.0)
        return float(np.max(np.linalg.norm(outside, axis=1), initial=0.0))


def check_fit(surface, box, spread, rms=None):
    """Warn (:class:`~funcnets.errors.SurfaceFitWarning`) when ``surface`` strays from its data.

    ``box`` is the data's :class:`Box`, ``spread`` the RMS distance of the
    points from their centroid (None for heights, ``d = 1``, which have no
    spread test), ``rms`` the RMS distance of the surface to them (default:
    the metadata's ``rms_error``).  Returns the warning's message, or None.
    """
    meta = surface.metadata
    diagonal = float(np.linalg.norm(box.hi - box.lo))
    reach = box.reach(surface.control_points)
    rms = float(meta["rms_error"] if rms is None else rms)
    symptoms = []
    if reach > NET_REACH * diagonal:
        symptoms.append(f"its control net reaches {reach:.3g} outside the data's bounding box "
                        f"(diagonal {diagonal:.3g})")
    if box.lo.size > 1 and rms > ERROR_SPREAD * spread:
        symptoms.append(f"its RMS distance to the data, {rms:.3g}, is {rms / spread:.0%} of their "
                        f"spread ({spread:.3g})")
    if not symptoms:
        return None
    method = str(meta.get("parameterization", ""))
    advice, fixes = [], []
    if method.startswith("plane") and box.lo.size == 3:
        fixes.append("{%d} if z is a height over x, y" % len(advice))
        advice.append(("params", "xy"))
    if meta.get("smoothing") is None:
        fixes.append("{%d}" % len(advice))
        advice.append(("smoothing", "gcv"))
    fixes.append("fewer control points (a smaller {%d})" % len(advice))
    advice.append(("size", None))
    warning = SurfaceFitWarning(
        f"The fitted surface strays from the data ({method} parameters): {' and '.join(symptoms)}. "
        f"Try {', '.join(fixes[:-1]) + ' or ' if len(fixes) > 1 else ''}{fixes[-1]}.", advice)
    warn(warning)
    return str(warning)


def check_fit_to_points(surface, values, weights=None):
    """:func:`check_fit` against the points ``values (..., d)`` in memory (those of weight > 0).

    Points of weight 0 are left out of the box, the spread and the error (a
    no-data value kept in a file must not raise an alarm).
    """
    X = np.asarray(values, dtype=float).reshape(-1, np.shape(values)[-1])
    rms = None
    if weights is not None and np.any(np.asarray(weights) == 0):
        used = np.asarray(weights).ravel() > 0
        X = X[used]
        rms = ErrorStats.of(surface.residuals.reshape(-1, X.shape[1])[used]).summary()["distance_rms"]
    # heights (d = 1) have no spread test (check_fit), so no pass over them for it
    spread = ErrorStats.of(X - X.mean(axis=0)).summary()["distance_rms"] if X.shape[1] > 1 else None
    return check_fit(surface, Box.of(X), spread, rms)
