"""One checked surface problem: points, parameters, weights and options, validated once.

Every surface fit -- in memory (:func:`funcnets.surface.fit_surface`), streamed
(:mod:`funcnets.surface.stream`), size selection and sweeps -- checks its input
here, at the public boundary, and the learner (:mod:`funcnets.surface.learner`)
trusts what it is given: the foot-point rounds re-solve on new parameters
without validating the points again.

* :func:`prepare_data`: points (grid, scattered, heights), their parameters
  (given, ``"chord"`` / ``"uniform"`` grids, ``"plane"``, ``"som"``, ``"xy"``) and weights,
  into a :class:`SurfaceData`;
* :func:`check_shape`: ``size`` and ``degree`` (at least degree + 1 control
  points per direction); :func:`knot_specs`: the knot rule per direction;
* :func:`check_smoothing`, :func:`check_roughness`: the smoothing options;
* :func:`check_enough`: enough points for the control net (unsmoothed fits);
* :func:`curve_constraints`: isoparametric curves as constraints on the net.
"""

import math
from dataclasses import dataclass, replace

import numpy as np

from .._validation import MAX_BASIS, check_int, check_weights, is_complex
from ..errors import DataError, ParameterError
from ..learn.form.constraints import CoefficientConstraints
from ..learn.smoothing._penalty import roughness_order
from ..learn.solvers.problem import check_smoothing_weight
from ..learn.solvers.system import expand_grid
from ..learn.tensor import ErrorStats
from .bspline_surface import _degree_pair
from .curve_constraints import isocurve_constraints
from .som import som_parameters
from .parameterize import (GRID_METHODS, PlaneFrame, choose_scattered, foot_points, grid_parameters,
                           plane_parameters)

#: Parameterizations of scattered points that foot-point rounds refine (:func:`funcnets.surface.learner.fit_data`).
FOOT_POINT_METHODS = ("plane", "som")

__all__ = ["SurfaceData", "FOOT_POINT_METHODS", "prepare_data", "xy_frame", "check_shape", "knot_specs", "check_smoothing",
           "check_roughness", "check_enough", "curve_constraints"]


@dataclass
class SurfaceData:
    """Points with their parameters, in one of two layouts.

    ``layout`` is ``"grid"`` (``values (n_s, n_t, d)``, ``s (n_s,)``,
    ``t (n_t,)``) or ``"scattered"`` (``values (n, d)``, ``s``, ``t (n,)``).
    ``weights`` matches ``values`` without its last axis (or is None).
    ``method`` records how the parameters were obtained; ``frame`` is the
    ``(origin, span)`` of x and y for ``params="xy"`` (``s = (x - x0) / span_x``,
    ``t = (y - y0) / span_y``); ``reason`` says why the default chose
    ``method`` for scattered points (:func:`~funcnets.surface.parameterize.choose_scattered`),
    None where it was given.
    """

    layout: str
    values: np.ndarray
    s: np.ndarray
    t: np.ndarray
    weights: object = None
    method: str = "given"
    frame: tuple = None
    reason: str = None
    source = None  # points in memory (streamed points carry their chunk source: funcnets.surface.stream)

    @property
    def n_points(self):
        return math.prod(self.values.shape[:-1])  # (math.prod: numpy's prod of a tuple costs 3 us a call)

    @property
    def dim(self):
        return self.values.shape[-1]

    def scattered(self):
        """These data as scattered points: a grid's in row-major order at their grid parameters,
        weights alike (:func:`funcnets.learn.solvers.system.expand_grid`); scattered data as they are."""
        if self.layout != "grid":
            return self
        flat, w = expand_grid({"s": self.s, "t": self.t, "x": self.values}, self.weights, ("s", "t"), "x")
        return replace(self, layout="scattered", values=flat["x"], s=flat["s"], t=flat["t"], weights=w)

    def foot_pointed(self, surface):
        """These data with every point's parameters moved to its foot point on ``surface`` (one round)."""
        s, t = foot_points(surface, self.values, self.s, self.t)
        return replace(self, s=s, t=t)

    def distances(self, surface):
        """``(rms, mean, max)`` of the distances ``|S(s, t) - x|`` of the points from ``surface``."""
        residual = surface(self.s, self.t, grid=self.layout == "grid") - self.values
        errors = ErrorStats.of(residual.reshape(-1, self.dim)).summary()  # as the learner's, from its design
        return errors["distance_rms"], errors["distance_mean"], errors["distance_max"]


def prepare_data(points, params=None, weights=None):
    """Check ``points`` / ``params`` / ``weights`` and return :class:`SurfaceData`."""
    if isinstance(points, (str, bytes)) or hasattr(points, "__fspath__"):
        raise DataError(
            f"points must be an array, not the file name {str(points)!r}; read the file first "
            f"with funcnets.files.read_points(path)."
        )
    if is_complex(points):
        raise DataError("points must be real numbers; got a complex array. Pass its real part "
                        "(points.real) if the imaginary part is rounding noise.")
    try:
        X = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as err:
        raise DataError(
            f"points must be a numeric array with rows of equal length (an (n, d) array, an "
            f"(n_s, n_t, d) grid or (n,) heights); numpy could not read it ({err})."
        ) from None
    if X.ndim == 1:
        if params is None or isinstance(params, str):
            raise DataError(
                f"An (n,) array of heights needs its parameters: pass params=(s, t) with two "
                f"arrays of length {len(X)} in [0, 1]."
            )
        X = X[:, None]
    if X.ndim not in (2, 3) or X.shape[-1] not in (1, 2, 3) or X.shape[0] == 0:
        raise DataError(
            "points must be an (n, d) array of scattered points, an (n_s, n_t, d) grid or an "
            f"(n,) array of heights with params, with d in 1, 2, 3. Got shape {np.shape(points)}."
        )
    check_finite(int(np.sum(~np.isfinite(X))))
    layout = "grid" if X.ndim == 3 else "scattered"
    reason = None
    if params is None and layout == "grid":
        params = "chord"
    elif params is None:
        params, reason = choose_scattered(X)
    frame = None
    if isinstance(params, str) and params == "xy":
        s, t, frame = _xy_parameters(X)
        method = "xy"
    elif isinstance(params, str):
        s, t = _parameters_by_method(X, layout, params)
        method = params
    else:
        s, t = _given_parameters(params, X, layout)
        method = "given"
    if weights is not None:
        weights = check_weights(weights, X.shape[:-1], "fit_surface", per="point")
    return SurfaceData(layout, X, s, t, weights, method, frame, reason)


def _xy_parameters(X):
    """Height fields: s, t = x, y scaled to [0, 1], and the frame ``(origin, span)``."""
    flat = X.reshape(-1, X.shape[-1])[:, :2]
    frame = xy_frame(X.shape, flat.min(axis=0), flat.max(axis=0))  # (a grid's shape is refused)
    st = frame(X)
    return st[:, 0], st[:, 1], ([float(v) for v in frame.lo], [float(v) for v in frame.span])


def xy_frame(shape, lo, hi):
    """The :class:`~funcnets.surface.parameterize.PlaneFrame` of ``params="xy"``, checked.

    ``shape``: the points' ``(n, d)``; ``lo``, ``hi``: the least and largest x
    and y (in memory of the points, streamed of the scan).
    """
    if len(shape) != 2 or shape[1] != 3:
        raise DataError(
            "params='xy' needs scattered x y z points, shape (n, 3): it treats z as a height over "
            f"(x, y). Got shape {tuple(shape)}."
        )
    span = np.asarray(hi, dtype=float) - np.asarray(lo, dtype=float)
    if not np.all(span > 0):
        raise DataError("params='xy' needs points that vary in both x and y.")
    return PlaneFrame.xy(lo, span)


def _parameters_by_method(X, layout, method):
    if layout == "grid":
        if method not in GRID_METHODS:
            raise ParameterError(
                "The 'params' parameter of fit_surface must be 'chord', 'uniform' or a pair of "
                f"arrays for a grid of points. Got {method!r} instead."
            )
        return grid_parameters(X, method)
    if method not in FOOT_POINT_METHODS:
        raise ParameterError(
            "The 'params' parameter of fit_surface must be 'plane', 'som', 'xy' or a pair of arrays "
            f"for scattered points. Got {method!r} instead."
        )
    if X.shape[1] == 1:
        raise DataError("Scattered heights (d = 1) need params=(s, t).")
    if method == "som":
        return som_parameters(X)
    s, t, _ = plane_parameters(X)
    return s, t


def check_pair(params):
    """``params`` given as arrays: a pair ``(s, t)`` (in memory and streamed)."""
    if len(params) != 2:
        raise ParameterError(
            "The 'params' parameter of fit_surface must be a pair (s, t) of arrays or a method "
            f"name. Got {len(params)} entries instead.")
    return params


def _given_parameters(params, X, layout):
    try:
        s, t = (np.asarray(p, dtype=float).ravel() for p in check_pair(params))
    except (TypeError, ValueError) as err:
        raise DataError(
            f"params must be a pair (s, t) of numeric 1-D arrays in [0, 1] ({err})."
        ) from None
    want = X.shape[:2] if layout == "grid" else (X.shape[0], X.shape[0])
    if (len(s), len(t)) != tuple(want):
        raise DataError(
            f"params must have lengths {want} for points of shape {X.shape} ({layout}). "
            f"Got lengths ({len(s)}, {len(t)}) instead."
        )
    for name, p in (("s", s), ("t", t)):
        if p.size and 0.0 <= p.min() and p.max() <= 1.0:
            continue  # one pass each for the common case; NaN fails the comparisons
        missing = ~np.isfinite(p)
        if np.any(missing):
            raise DataError(f"{int(missing.sum())} of the '{name}' parameters are not finite "
                            f"(the first at index {int(np.flatnonzero(missing)[0])}). Give every "
                            "point a parameter in [0, 1].")
        check_unit_interval(name, int(np.sum(~((p >= 0) & (p <= 1)))))
    return s, t


def check_finite(n_bad):
    """Refuse points with ``n_bad`` non-finite coordinates (counted in memory, or by the streamed scan)."""
    if n_bad:
        raise DataError(f"points contain {n_bad} non-finite values.")


def check_unit_interval(name, n_outside):
    """Refuse ``n_outside`` parameters ``name`` ("s" or "t") outside [0, 1] (counted in memory or streamed)."""
    if n_outside:
        raise DataError(f"{n_outside} of the '{name}' parameters lie outside [0, 1]. "
                        "Rescale them, e.g. (x - x.min()) / (x.max() - x.min()).")


def check_smoothing(smoothing, owner="fit_surface"):
    """``smoothing`` checked: None, a finite float >= 0 or ``"gcv"`` (as ``fit``'s ``penalty``)."""
    return check_smoothing_weight(smoothing, "smoothing", owner)


def check_roughness(roughness, owner="fit_surface"):
    """``roughness`` checked: a name in :data:`funcnets.learn.roughness.ROUGHNESS`."""
    roughness_order(roughness, owner)
    return roughness


def check_shape(size, degree):
    """``((M, N), (p, q))``: control points and degrees per direction, checked together."""
    (M, N), (p, q) = _size_pair(size), _degree_pair(degree, "fit_surface")
    for n_basis, deg, name in ((M, p, "M"), (N, q, "N")):
        if n_basis < deg + 1:
            raise ParameterError(
                f"The 'size' parameter of fit_surface must give at least degree + 1 = {deg + 1} "
                f"control points in each direction. Got {name} = {n_basis} instead."
            )
    return (M, N), (p, q)


def curve_constraints(curves, U, V, degree):
    """``curves`` (``{"s": [...], "t": [...]}``) as constraints on the ``P_a_b`` of the net."""
    C, d = isocurve_constraints(curves, (U, V), degree)
    M, N = len(U) - degree[0] - 1, len(V) - degree[1] - 1
    names = [f"P_{a}_{b}" for a in range(M) for b in range(N)]  # column a * N + b is P[a, b]
    return CoefficientConstraints(C, d, constants=names, description="curve constraints")


def _size_pair(size):
    if size is None:
        raise ParameterError(
            "The 'size' parameter of fit_surface must be an int or a pair (M, N) of control "
            "point counts. Got None instead; use funcnets.surface.select_surface to choose it."
        )
    if isinstance(size, (tuple, list, np.ndarray)):
        if len(size) != 2:
            raise ParameterError(
                "The 'size' parameter of fit_surface must be an int or a pair (M, N). "
                f"Got {size!r} instead."
            )
        return tuple(check_int(v, "size", "fit_surface", minimum=1, limit=MAX_BASIS) for v in size)
    m = check_int(size, "size", "fit_surface", minimum=1, limit=MAX_BASIS)
    return m, m


def knot_specs(knots):
    if isinstance(knots, str):
        return knots, knots
    if isinstance(knots, (tuple, list)) and len(knots) == 2 and not np.isscalar(knots[0]):
        return knots[0], knots[1]
    raise ParameterError(
        "The 'knots' parameter of fit_surface must be 'uniform', 'averaging', or a pair of "
        f"knot arrays / rules (one per direction). Got {type(knots).__name__} instead."
    )


def check_enough(data, M, N):
    if data.layout == "grid":
        n_s, n_t = data.values.shape[:2]
        if n_s < M or n_t < N:
            raise DataError(
                f"A {n_s} x {n_t} grid cannot determine {M} x {N} control points: use at most "
                f"{n_s} x {n_t} control points, or more data."
            )
    elif data.n_points < M * N:
        raise DataError(
            f"{data.n_points} points cannot determine {M} x {N} = {M * N} control points. "
            "Use fewer control points or more data."
        )
