"""``fit_surface``: B-spline surface reconstruction through the functional-network engine.

The surface is learned exactly as the paper prescribes (Iglesias et al.
2004, Sec. 5): the network of Fig. 1 (:func:`funcnets.models.tensor_product_surface`)
is simplified to Fig. 2 (:func:`funcnets.simplify`, Theorem 1 -- a tensor
product), and the tensor block of the simplified network is learned with
B-spline bases for the two given families ``f`` and ``f*``
(:mod:`funcnets.surface.learner`: the solve that :func:`funcnets.fit` runs for
this model, its linear form and penalties built once per fit).  The learned
constants ``P_i_j`` are the control points.  This module is the public entry:
it checks the input once (:mod:`funcnets.surface.problem`), hands streamed
points to :mod:`funcnets.surface.stream`, and fits the rest in memory.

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

import numpy as np

from ..errors import ParameterError
from .learner import _spline_basis, fit_data, fit_in_memory, learn_control_points, surface_network
from .tolerance import fit_to_tolerance
from .problem import SurfaceData, check_roughness, check_smoothing, knot_specs, prepare_data
from .rational_fit import fit_rational_in_memory

__all__ = ["fit_surface", "SurfaceData", "prepare_data", "surface_network", "learn_control_points"]

#: The names of the one checked problem and of the learner, where they were before
#: (:mod:`funcnets.surface.sweep`, older callers and tests import them from here;
#: ``_spline_basis`` is :mod:`funcnets.surface.learner`'s).
_fit, _knot_specs, _check_smoothing, _check_roughness = fit_data, knot_specs, check_smoothing, check_roughness


def fit_surface(points, params=None, size=None, degree=3, knots="uniform", weights=None,
                *, smoothing=None, roughness="auto", curves=None, iterations=4, rational=False,
                tolerance=None, norm="rms", max_rounds=None, refine_positions=False):
    """Fit a B-spline surface to points by the functional network of Fig. 2.

    Parameters
    ----------
    points : array_like
        ``(n, d)`` scattered points, an ``(n_s, n_t, d)`` grid, or ``(n,)``
        heights together with ``params``; ``d`` in 1, 2, 3.
    params : pair of arrays or str, optional
        ``(s, t)`` in [0, 1], or ``"chord"`` / ``"uniform"`` (grids, default
        ``"chord"``), ``"plane"``, ``"som"`` (a Kohonen self-organizing map,
        :mod:`funcnets.surface.som`, for clouds that fold over every plane;
        refined by foot-point rounds as ``"plane"``) or ``"xy"`` (scattered x y z heights: x and
        y scaled to [0, 1]; evaluate the result in the data's units with
        :meth:`BSplineSurface.at_xy`).  For scattered points the default is
        ``"plane"``, or ``"xy"`` where the points fold over their best-fit
        plane and not over x, y (docs/surface.md).
    size : (M, N) or int
        Numbers of control points in s and t (an int means ``M = N``).  With
        ``tolerance``, the largest net allowed (optional).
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
        With ``rational=True``: 0 keeps every parameterization as it is;
        otherwise the rational fit moves the parameters itself (at most
        :data:`funcnets.surface.rational.ROUNDS` steps).
    rational : bool, default False
        Fit a NURBS surface (:class:`~funcnets.surface.nurbs.NURBSSurface`):
        the homogeneous linear fit of :func:`funcnets.models.rational_surface`
        through the engine, then weights, control points and parameters
        refined on the distances (:mod:`funcnets.surface.rational`).  Takes
        every layout, ``params``, ``knots`` and ``weights``; refuses
        ``smoothing``, ``curves`` and streamed points (docs/nurbs.md).
    tolerance : float, optional
        Fit to a tolerance instead of a size: knots are inserted where the
        residual is, per knot span and direction (FITPACK's rule), until the
        error in ``norm`` is at most ``tolerance`` (:mod:`funcnets.surface.tolerance`,
        docs/tolerance.md).  ``knots`` is then "uniform" (start with no interior
        knots) or the starting knot vectors.  Streamed points (``params="xy"``
        or streamed ``(s, t)``; norms "rms" and "sse") are read once a round
        (:mod:`funcnets.surface.tolerance_streamed`).
    norm : {"rms", "max", "sse"}
        The error the tolerance bounds: the RMS or the largest distance, or the
        sum of squared distances (FITPACK's and scipy's ``s``).
    max_rounds : int, optional
        Refinement rounds at most (default
        :data:`funcnets.surface.tolerance.MAX_ROUNDS`); at the limit the best
        fit is returned with a ``ToleranceWarning``.
    refine_positions : bool, default False
        With ``tolerance``: after each round, move the interior knots to a
        least-squares optimum (free knots; :mod:`funcnets.surface.knot_positions`),
        one knot a round.  Slow beyond a few dozen knots.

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
    ToleranceError
        A tolerance below the noise the data show, or one that needs more
        control points than the data determine.
    ParameterError
        Size or degree out of range, unknown knot or parameter rule.
    BasisError, SingularSystemError
        Knot spans (or tensor cells) without data.
    """
    # -- streamed / distributed input (funcnets.surface.stream); a plain array skips the import
    # (stream loads the chunked and Dask learners: start-up time) --
    if rational:
        if tolerance is not None:
            raise ParameterError("fit_surface(..., rational=True) takes a size, not a tolerance: the "
                                 "refinement to a tolerance inserts knots into B-spline surfaces only. "
                                 "Fit rational=True with size=, or tolerance= without rational.")
        if callable(points) or hasattr(points, "dask") or hasattr(points, "reduce"):
            raise ParameterError("fit_surface(..., rational=True) takes points in memory only; "
                                 "streamed points are fitted with rational=False.")
        return fit_rational_in_memory(points, params, size, degree, knots, weights, smoothing=smoothing,
                                      curves=curves, iterations=None if iterations else 0)
    if type(points) is not np.ndarray:
        from . import stream, tolerance_streamed

        if stream.is_streamed_points(points):
            if tolerance is not None:
                return tolerance_streamed.to_tolerance(
                    points, params, size, degree, knots, weights, tolerance=tolerance, norm=norm,
                    max_rounds=max_rounds, smoothing=smoothing, roughness=roughness, curves=curves,
                    iterations=iterations, refine_positions=refine_positions)
            return stream.fit_surface_streamed(points, params, size, degree, knots, weights,
                                        smoothing=smoothing, roughness=roughness, curves=curves,
                                        iterations=iterations)
    # -- end of streamed input --
    if tolerance is not None:
        return fit_to_tolerance(points, params, size, degree, knots, weights, tolerance=tolerance, norm=norm,
                                max_rounds=max_rounds, smoothing=smoothing, roughness=roughness,
                                curves=curves, iterations=iterations, refine_positions=refine_positions)
    return fit_in_memory(points, params, size, degree, knots, weights, smoothing=smoothing,
                         roughness=roughness, curves=curves, iterations=iterations)

