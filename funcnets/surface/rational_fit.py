"""``fit_surface(..., rational=True)``: a NURBS surface through the engine (:mod:`funcnets.surface.rational`).

The stages are :mod:`funcnets.surface.rational`'s; this module checks the
points once (:func:`~funcnets.surface.problem.prepare_data`), refuses the
options a rational fit does not take, and returns a
:class:`~funcnets.surface.nurbs.NURBSSurface` with the metadata of a fit.
"""

from dataclasses import replace

import numpy as np

from ..learn.tensor._block import TensorDesign
from .fit_check import check_fit_to_points
from .knots import resolve_knots
from .learner import spline_family, with_errors
from .nurbs import NURBSSurface
from .problem import check_enough, check_shape, knot_specs, prepare_data
from .rational import check_rational_options, check_weights_positive, linear_stage
from .rational_refine import refine

__all__ = ["fit_rational_in_memory", "fit_rational_surface"]


def fit_rational_in_memory(points, params=None, size=None, degree=3, knots="uniform", weights=None, *,
                           smoothing=None, curves=None, iterations=None):
    """:func:`funcnets.surface.fit_surface` with ``rational=True`` on points in memory."""
    check_rational_options(smoothing, curves)
    data = prepare_data(points, params, weights)
    surf, data = fit_rational_surface(data, size, degree, knots, iterations)
    surf = with_errors(surf, data)
    surf.metadata["rational"] = True
    check_fit_to_points(surf, data.values, data.weights)
    return surf


def fit_rational_surface(data, size, degree, knots, iterations=None):
    """A :class:`NURBSSurface` fitted to checked ``data`` (:class:`~funcnets.surface.problem.SurfaceData`).

    Returns ``(surface, data)`` with the final parameters, as
    :func:`funcnets.surface.learner.fit_data` does.
    """
    (M, N), (p, q) = check_shape(size, degree)
    check_enough(data, M, N)
    spec_s, spec_t = knot_specs(knots)
    U = resolve_knots(spec_s, M, p, data.s, "s")
    V = resolve_knots(spec_t, N, q, data.t, "t")
    family = tuple(spline_family(U, V, (p, q)).values())
    for basis, x in zip(family, (data.s, data.t)):
        basis.check_coverage(x)  # an empty knot span, by name (as the polynomial fit says it)
    data = data.scattered()  # a grid's points at their grid parameters (the rounds move each one)
    X, pw = data.values, data.weights
    design = TensorDesign(family, (data.s, data.t)).scattered  # the compiled kernels' rows where they pay
    w, Nw = linear_stage((M, N), X.shape[1])(design, X, pw)
    w = check_weights_positive(w, (M, N))
    done = refine((U, V), (p, q), X, np.c_[data.s, data.t], w, Nw, pw, iterations)
    # the errors at the data from the refinement's last points (with_errors takes them, as it takes the
    # polynomial learner's): the surface at the final parameters, not evaluated again
    dist = np.linalg.norm(done.fitted - X, axis=1)
    errors = {"distance_rms": float(np.sqrt(np.mean(dist ** 2))), "distance_mean": float(np.mean(dist)),
              "distance_max": float(np.max(dist))}
    surf = NURBSSurface._trusted(done.control_points.reshape(M, N, -1), tuple(done.knots), (p, q), errors,
                                 done.weights.reshape(M, N))
    method = f"{data.method}+orthogonal({done.steps})" if done.steps else data.method
    u = done.parameters
    return surf, replace(data, s=u[:, 0], t=u[:, 1], method=method)


