"""``fit_surface``: B-spline surface reconstruction through the functional-network engine.

The surface is learned exactly as the paper prescribes (Iglesias et al.
2004, Sec. 5): the network of Fig. 1 (:func:`funcnets.models.tensor_product_surface`)
is simplified to Fig. 2 (:func:`funcnets.simplify`, Theorem 1 -- a tensor
product), and the simplified network is learned (:func:`funcnets.fit`) with
B-spline bases for the two given families ``f`` and ``f*``.  The learned
constants ``P_i_j`` are the control points.  This module only prepares the
data (layout, parameters, knots), calls that path and packs the result into a
:class:`~funcnets.surface.BSplineSurface`.

Input layouts (``d`` = 1, 2 or 3 coordinates per point):

* ``(n_s, n_t, d)`` -- a grid: point ``[a, b]`` at parameters ``(s_a, t_b)``;
* ``(n, d)`` -- scattered points;
* ``(n,)`` -- heights, with ``params=(s, t)`` of length ``n``.

Parameters (``params=``): a pair of arrays in [0, 1] (grid: lengths ``n_s``
and ``n_t``; scattered: length ``n`` each), or a method name -- ``"chord"``
(grids, the default) or ``"uniform"`` (grids), ``"plane"`` (scattered:
best-fit-plane projection refined by foot-point correction, see
:mod:`funcnets.surface.parameterize` for the method and its limits) or
``"xy"``.  The default for scattered points is ``"plane"``, or ``"xy"`` where
the best-fit plane folds a height field that x, y do not
(:func:`~funcnets.surface.parameterize.choose_scattered`; the metadata's
``parameterization_reason`` says which and why).  Every fit is checked
against its data (:mod:`funcnets.surface.fit_check`).

Examples
--------
>>> import numpy as np
>>> import funcnets as fn
>>> s = t = np.linspace(0, 1, 12)
>>> S, T = np.meshgrid(s, t, indexing="ij")
>>> grid = np.stack([S, T, np.sin(3 * S) * T], axis=-1)         # (12, 12, 3)
>>> surf = fn.surface.fit_surface(grid, params="uniform", size=(6, 5))
>>> surf.control_points.shape, surf.degree
((6, 5, 3), (3, 3))
>>> bool(surf.metadata["rms_error"] < 1e-3)
True
"""

import numbers
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from .._validation import MAX_BASIS, check_int, check_weights, is_complex
from ..errors import DataError, ParameterError
from .bspline_surface import BSplineSurface, _degree_pair
from .fit_check import check_fit_to_points
from .knots import resolve_knots
from .parameterize import GRID_METHODS, choose_scattered, foot_points, grid_parameters, plane_parameters

__all__ = ["fit_surface", "SurfaceData", "prepare_data", "surface_network", "learn_control_points"]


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

    @property
    def n_points(self):
        return int(np.prod(self.values.shape[:-1]))

    @property
    def dim(self):
        return self.values.shape[-1]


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
    if not np.all(np.isfinite(X)):
        raise DataError(f"points contain {int(np.sum(~np.isfinite(X)))} non-finite values.")
    layout = "grid" if X.ndim == 3 else "scattered"
    reason = None
    if params is None and layout == "grid":
        params = "chord"
    elif params is None:
        params, reason = choose_scattered(X)
    frame = None
    if isinstance(params, str) and params == "xy":
        s, t, frame = _xy_parameters(X, layout)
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



def _xy_parameters(X, layout):
    """Height fields: s, t = x, y scaled to [0, 1], and the frame ``(origin, span)``."""
    if layout != "scattered" or X.shape[1] != 3:
        raise DataError(
            "params='xy' needs scattered x y z points, shape (n, 3): it treats z as a height over "
            f"(x, y). Got shape {X.shape}."
        )
    lo, span = X[:, :2].min(axis=0), np.ptp(X[:, :2], axis=0)
    if np.any(span == 0):
        raise DataError("params='xy' needs points that vary in both x and y.")
    st = (X[:, :2] - lo) / span
    return st[:, 0], st[:, 1], ([float(v) for v in lo], [float(v) for v in span])


def _parameters_by_method(X, layout, method):
    if layout == "grid":
        if method not in GRID_METHODS:
            raise ParameterError(
                "The 'params' parameter of fit_surface must be 'chord', 'uniform' or a pair of "
                f"arrays for a grid of points. Got {method!r} instead."
            )
        return grid_parameters(X, method)
    if method != "plane":
        raise ParameterError(
            "The 'params' parameter of fit_surface must be 'plane' or a pair of arrays for "
            f"scattered points. Got {method!r} instead."
        )
    if X.shape[1] == 1:
        raise DataError("Scattered heights (d = 1) need params=(s, t).")
    s, t, _ = plane_parameters(X)
    return s, t


def _given_parameters(params, X, layout):
    if len(params) != 2:
        raise ParameterError(
            "The 'params' parameter of fit_surface must be a pair (s, t) of arrays or a method "
            f"name. Got {len(params)} entries instead."
        )
    try:
        s, t = (np.asarray(p, dtype=float).ravel() for p in params)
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
        missing = ~np.isfinite(p)
        if np.any(missing):
            raise DataError(f"{int(missing.sum())} of the '{name}' parameters are not finite "
                            f"(the first at index {int(np.flatnonzero(missing)[0])}). Give every "
                            "point a parameter in [0, 1].")
        bad = ~((p >= 0) & (p <= 1))
        if np.any(bad):
            raise DataError(
                f"{int(bad.sum())} of the '{name}' parameters lie outside [0, 1]. "
                "Rescale them, e.g. (x - x.min()) / (x.max() - x.min())."
            )
    return s, t


def fit_surface(points, params=None, size=None, degree=3, knots="uniform", weights=None,
                *, smoothing=None, roughness="auto", curves=None, iterations=4):
    """Fit a B-spline surface to points by the functional network of Fig. 2.

    Parameters
    ----------
    points : array_like
        ``(n, d)`` scattered points, an ``(n_s, n_t, d)`` grid, or ``(n,)``
        heights together with ``params``; ``d`` in 1, 2, 3.
    params : pair of arrays or str, optional
        ``(s, t)`` in [0, 1], or ``"chord"`` / ``"uniform"`` (grids, default
        ``"chord"``), ``"plane"`` or ``"xy"`` (scattered x y z heights: x and
        y scaled to [0, 1]; evaluate the result in the data's units with
        :meth:`BSplineSurface.at_xy`).  For scattered points the default is
        ``"plane"``, or ``"xy"`` where the points fold over their best-fit
        plane and not over x, y (docs/surface.md).
    size : (M, N) or int
        Numbers of control points in s and t (an int means ``M = N``).
    degree : int or (p, q), default 3
        Polynomial degrees (cubic; the paper's "third order" is degree 2, but
        its experiments are cubic -- see docs/reproduction.md).
    knots : "uniform", "averaging", array or pair of those
        Knot placement per direction (:mod:`funcnets.surface.knots`).
    weights : array_like, optional
        Nonnegative weight of each point's squared error.
    smoothing : None, float >= 0 or "gcv"
        Weight of a roughness penalty, a thin-plate energy (per coordinate;
        ``roughness``), or ``"gcv"`` to choose it by generalized
        cross-validation.  It is
        ``fn.fit``'s ``penalty=`` on the tensor block
        (:mod:`funcnets.learn.roughness`).  Planes are reproduced exactly; with
        smoothing, holes, empty knot spans and fewer points than control
        points are fine as long as the data fix a plane.  See docs/smoothing.md.
    roughness : {"auto", "thin-plate", "thin-plate-3"}
        The energy ``smoothing`` weighs: the thin-plate (bending) energy
        ``int int S_ss^2 + 2 S_st^2 + S_tt^2 ds dt``, or the third-order one
        ``S_sss^2 + 3 S_sst^2 + 3 S_stt^2 + S_ttt^2`` (quadratics reproduced
        exactly, the data must fix one; degree >= 3), which fits smooth
        surfaces more closely but extrapolates less tamely.  ``"auto"`` (the
        default): with ``smoothing="gcv"``, whichever of the two has the lower
        GCV score at its own best weight (order 2 where order 3 is not
        possible); with a fixed weight, the thin-plate energy.  The metadata
        say which was used (docs/smoothing.md).
    curves : dict, optional
        Isoparametric curves the surface must interpolate exactly, ``{"s":
        [(s_i, g_i), ...], "t": [(t_j, f_j), ...]}`` with ``g_i`` a curve in t
        (a scipy ``BSpline`` with ``(n, d)`` coefficients, or a ``BSplineCurve``,
        in the spline space of the surface's t-knots; fit a measured curve first
        with :func:`funcnets.surface.fit_curve`): the
        mixed problem of the paper's Section 7
        (:func:`funcnets.surface.curve_constraints.isocurve_constraints`; the
        constraints are the network's, solved with the data).  See docs/gordon.md.
    iterations : int, default 4
        Foot-point correction rounds for ``params="plane"`` (0 keeps the projection).

    Returns
    -------
    BSplineSurface
        ``metadata`` holds the size, degree, number of points, parameterization
        (and, where the default chose it, ``parameterization_reason``)
        and the errors at the data: ``rms_error``, ``mean_error``, ``max_error``
        (Euclidean distances ``|S(s, t) - x|``); with ``smoothing``, also
        ``smoothing`` (the weight), ``edf`` (effective degrees of freedom;
        None for a fixed weight above 2000 coefficients), ``gcv`` (the score;
        None for a fixed weight), ``gcv_curve`` (when chosen by GCV),
        ``roughness`` (the energy used), where ``"auto"`` with GCV compared
        two energies ``roughness_gcv`` (each one's score), and ``gcv_weight``
        where GCV's own weight left the system too ill-conditioned and a larger
        one was used (a ``SmoothingWeightWarning`` says so); with
        ``curves``, ``n_curve_constraints``.  ``surface.parameters`` and
        ``surface.residuals`` give the fitted ``(s, t)`` of every point and its
        residual.

    Raises
    ------
    DataError
        Bad shapes, parameters outside [0, 1], fewer points than coefficients.
    ParameterError
        Size or degree out of range, unknown knot or parameter rule.
    BasisError, SingularSystemError
        Knot spans (or tensor cells) without data.
    """
    # -- streamed / distributed input (funcnets.surface.stream); a plain array skips the import --
    if type(points) is not np.ndarray:
        from .stream import fit_surface_streamed, is_streamed_points

        if is_streamed_points(points):
            return fit_surface_streamed(points, params, size, degree, knots, weights,
                                        smoothing=smoothing, roughness=roughness, curves=curves,
                                        iterations=iterations)
    # -- end of streamed input --
    data = prepare_data(points, params, weights)
    surf, data = _fit(data, size, degree, knots, iterations, _check_smoothing(smoothing), curves,
                      _check_roughness(roughness))
    check_fit_to_points(surf, data.values, data.weights)
    return surf


def _check_smoothing(smoothing, owner="fit_surface"):
    """``smoothing`` checked: None, a finite float >= 0 or ``"gcv"``."""
    if smoothing is None or (isinstance(smoothing, str) and smoothing == "gcv"):
        return smoothing
    if isinstance(smoothing, np.ndarray) and smoothing.ndim == 0 and smoothing.dtype.kind in "iuf":
        smoothing = smoothing.item()  # a 0-d array: its number
    ok = isinstance(smoothing, numbers.Real) and not isinstance(smoothing, bool)
    if not ok or not np.isfinite(smoothing) or smoothing < 0:
        raise ParameterError(
            f"The 'smoothing' parameter of {owner} must be None, a number >= 0 or 'gcv'. "
            f"Got {smoothing!r} instead.")
    return float(smoothing)


def _check_roughness(roughness, owner="fit_surface"):
    """``roughness`` checked: a name in :data:`funcnets.learn.roughness.ROUGHNESS`."""
    from ..learn.roughness import roughness_order

    roughness_order(roughness, owner)
    return roughness


def _fit(data, size, degree, knots, iterations=4, smoothing=None, curves=None, roughness="auto"):
    """Fit ``data`` (SurfaceData); returns (surface, data with the final parameters)."""
    (M, N), (p, q) = _size_pair(size), _degree_pair(degree, "fit_surface")
    for n_basis, deg, name in ((M, p, "M"), (N, q, "N")):
        if n_basis < deg + 1:
            raise ParameterError(
                f"The 'size' parameter of fit_surface must give at least degree + 1 = {deg + 1} "
                f"control points in each direction. Got {name} = {n_basis} instead."
            )
    if smoothing is None and curves is None:
        _check_enough(data, M, N)
    spec_s, spec_t = _knot_specs(knots)
    U = resolve_knots(spec_s, M, p, data.s, "s")
    V = resolve_knots(spec_t, N, q, data.t, "t")
    held = None if curves is None else _curve_constraints(curves, U, V, (p, q))
    surf = solve_surface(data, U, V, (p, q), smoothing, held, roughness)
    if data.layout == "scattered" and data.method == "plane":
        X = data.values
        for _ in range(check_int(iterations, "iterations", "fit_surface", minimum=0)):
            s, t = foot_points(surf, X, data.s, data.t)
            data = replace(data, s=s, t=t)
            surf = solve_surface(data, U, V, (p, q), smoothing, held, roughness)
        data = replace(data, method=f"plane+foot-point({iterations})")
    return _with_errors(surf, data), data


def _curve_constraints(curves, U, V, degree):
    from ..learn.constraints import CoefficientConstraints
    from .curve_constraints import isocurve_constraints

    C, d = isocurve_constraints(curves, (U, V), degree)
    M, N = len(U) - degree[0] - 1, len(V) - degree[1] - 1
    names = [f"P_{a}_{b}" for a in range(M) for b in range(N)]  # column a * N + b is P[a, b]
    return CoefficientConstraints(C, d, constants=names, description="curve constraints")


#: What the learner reports that a surface keeps in its metadata.
_LEARNER_META = {"penalty": "smoothing", "edf": "edf", "gcv": "gcv", "gcv_curve": "gcv_curve",
                 "roughness": "roughness", "roughness_gcv": "roughness_gcv", "gcv_weight": "gcv_weight",
                 "n_constraints": "n_curve_constraints"}


def solve_surface(data, U, V, degree, smoothing=None, constraints=None, roughness="auto"):
    """Learn the control points for fixed parameters and knots; a :class:`BSplineSurface`.

    Its ``meta`` holds the errors at the data that the learner computed from
    its design matrices (read by :func:`_with_errors`: no second evaluation),
    and what the learner chose (smoothing weight, edf, GCV score).
    """
    P, fitted = _control_points(data, U, V, degree, smoothing, constraints, roughness)
    errors = fitted.training_errors.get("P", {})
    meta = {k: errors[k] for k in ("distance_rms", "distance_mean", "distance_max") if k in errors}
    diag = fitted.diagnostics
    meta.update({name: diag[key] for key, name in _LEARNER_META.items()
                 if key in diag and (key != "n_constraints" or constraints is not None)})
    if smoothing is not None:
        meta.setdefault("roughness", roughness)  # the learner says which energy it used
        for name in ("edf", "gcv"):  # None where not computed (a fixed weight; edf above EDF_LIMIT)
            meta.setdefault(name, None)
    return BSplineSurface._trusted(P, (U, V), degree, meta)  # knots and degree checked in _fit


def learn_control_points(data, U, V, degree):
    """The engine path: the ``(M, N, d)`` control net for fixed parameters and knots.

    ``models.tensor_product_surface(M - 1, N - 1)`` -> ``simplify`` (cached per
    size) -> ``fit`` with ``bases.BSpline`` for the given families ``f`` (in s)
    and ``f*`` (in t); the learned constants ``P_i_j`` are the control points.
    ``fit`` hands the single tensor block to :mod:`funcnets.learn.tensor`.  Any
    number ``d`` of coordinates share one factorization (the reproduction fits
    all surfaces and noise draws of a size in one call).
    """
    return _control_points(data, U, V, degree)[0]


def _control_points(data, U, V, degree, smoothing=None, constraints=None, roughness="auto"):
    """``(control net (M, N, d), FittedNetwork)`` of :func:`learn_control_points`."""
    from ..learn import fit

    (p, q), M, N = degree, len(U) - degree[0] - 1, len(V) - degree[1] - 1
    family = {"f": _spline_basis(p, np.asarray(U, dtype=float).tobytes()),
              "f*": _spline_basis(q, np.asarray(V, dtype=float).tobytes())}
    fitted = fit(
        surface_network(M, N),
        data={"s": data.s, "t": data.t, "P": data.values},
        bases=family,
        weights=data.weights,
        grid=data.layout == "grid",
        penalty=smoothing,
        constraints=constraints,
        roughness=roughness,
    )
    return np.asarray(fitted.coefficients("P"), dtype=float).reshape(M, N, data.dim), fitted


@lru_cache(maxsize=256)
def _spline_basis(degree, knots):
    """The B-spline basis of ``degree`` on a knot vector (its bytes), made and checked once."""
    from .. import bases

    U = np.frombuffer(knots, dtype=float)
    return bases.BSpline(len(U) - degree - 1, degree=degree, knots=U, domain=(0.0, 1.0))


@lru_cache(maxsize=128)
def surface_network(M, N):
    """The simplified network of Fig. 2 for ``M x N`` control points (cached)."""
    from .. import models
    from ..simplify import simplify

    return simplify(models.tensor_product_surface(M - 1, N - 1), cache=False)


def _with_errors(surf, data):
    known = surf.metadata
    if "distance_rms" in known:  # computed by the learner from its design matrices
        rms, mean, largest = known["distance_rms"], known["distance_mean"], known["distance_max"]
    else:
        fit = surf(data.s, data.t, grid=True) if data.layout == "grid" else surf(data.s, data.t)
        dist = np.linalg.norm(fit - data.values, axis=-1).ravel()
        rms, mean, largest = float(np.sqrt(np.mean(dist**2))), float(np.mean(dist)), float(np.max(dist))
    meta = {
        "size": list(surf.size),
        "degree": list(surf.degree),
        "n_points": data.n_points,
        "layout": data.layout,
        "parameterization": data.method,
        "rms_error": float(rms),
        "mean_error": float(mean),
        "max_error": float(largest),
    }
    meta.update({k: known[k] for k in _LEARNER_META.values() if k in known})
    if data.reason is not None:
        meta["parameterization_reason"] = data.reason
    if data.frame is not None:
        meta["xy_frame"] = {"origin": data.frame[0], "span": data.frame[1]}
    result = surf.with_metadata(meta)
    result._fit_data = data
    return result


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


def _knot_specs(knots):
    if isinstance(knots, str):
        return knots, knots
    if isinstance(knots, (tuple, list)) and len(knots) == 2 and not np.isscalar(knots[0]):
        return knots[0], knots[1]
    raise ParameterError(
        "The 'knots' parameter of fit_surface must be 'uniform', 'averaging', or a pair of "
        f"knot arrays / rules (one per direction). Got {type(knots).__name__} instead."
    )


def _check_enough(data, M, N):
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
