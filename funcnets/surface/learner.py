"""The surface learner: the engine's tensor block, built once per fit and re-solved per parameterization.

A surface is learned as the paper prescribes (Iglesias et al. 2004, Sec. 5):
the network of Fig. 1 (:func:`funcnets.models.tensor_product_surface`) is
simplified to Fig. 2 (:func:`funcnets.simplify`, Theorem 1 -- a tensor product;
:func:`surface_network`, cached per size); its
:class:`~funcnets.learn.linear_form.LinearForm` recognizes the one
tensor-product block ``sum_ij P_ij f_i(s) f*_j(t)``.  The learner registry
(:func:`funcnets.learn.registry.learner_for`, asked once per learner with the
checked problem less its data) chooses the tensor-block learner for it, as
``fn.fit`` does, and that learner's solve
(:meth:`~funcnets.learn.learners.TensorBlockLeastSquares.solve`, the
structured least squares of :mod:`funcnets.learn.tensor`) learns the
constants ``P_i_j`` -- the control points -- with B-spline bases for ``f``
and ``f*``.

:class:`SurfaceLearner` builds the network's linear form, the bases and the
roughness penalties once; each call builds only the design matrices for the
current ``(s, t)`` and runs the chosen learner's solve again.  The foot-point rounds of a ``"plane"`` fit
(:func:`fit_data`) are such calls: one linear form, one penalty per energy and
one check of the points (:mod:`funcnets.surface.problem`), however many
rounds.  Where the structured solve finds the system singular, the coverage
check of ``fn.fit`` (:func:`funcnets.learn.solvers.system.covered`) names the
knot spans without data, as for any tensor fit.  Streamed
points (:class:`funcnets.surface.stream.StreamedPoints`) are the same calls on
another source, solved by the streamed ``fn.fit``'s own passes
(:func:`funcnets.learn.solvers.streamed.solve_block`): one pass sums the
block's normal equations, chunk by chunk or block by block on Dask, and
:meth:`~funcnets.learn.tensor.TensorBlock.solve_normal` solves them.

Examples
--------
>>> import numpy as np
>>> from funcnets.surface.problem import prepare_data
>>> s = t = np.linspace(0, 1, 9)
>>> S, T = np.meshgrid(s, t, indexing="ij")
>>> data = prepare_data((S + 2 * T)[..., None], params=(s, t))       # a plane, heights on a grid
>>> U = V = np.r_[0, 0, 0, 0, 0.5, 1, 1, 1, 1]
>>> learner = SurfaceLearner(U, V, (3, 3), "grid")
>>> surf = learner(data)
>>> surf.control_points.shape, bool(surf.metadata["distance_max"] < 1e-12)
((5, 5, 1), True)
"""

import functools
from dataclasses import replace
from functools import lru_cache

import numpy as np

from .._blas import blas_threads
from .._progress import progress
from .._validation import check_int
from ..errors import SingularSystemError
from ..learn.solution import REFINE_ABOVE
from ..learn.solvers.problem import check_problem
from ..learn.solvers.registry import learner_for
from ..learn.solvers.streamed import ChunkJob, error_pass, solve_block
from ..learn.solvers.system import coverage_counts, covered, smoothing_diagnostics
from .bspline_surface import BSplineSurface
from .knots import resolve_knots
from .fit_check import check_fit_to_points
from .problem import (FOOT_POINT_METHODS, SurfaceData, check_enough, check_roughness, check_shape, check_smoothing,
                      curve_constraints, knot_specs, prepare_data)
from .. import bases, models
from ..simplify import simplify

__all__ = ["SurfaceLearner", "shared_learner", "surface_network", "learn_control_points", "fit_data", "fit_in_memory",
           "learner_meta"]

#: What the learner reports (``fn.fit``'s diagnostics) that a surface keeps in its metadata.
LEARNER_META = {"penalty": "smoothing", "edf": "edf", "gcv": "gcv", "gcv_curve": "gcv_curve",
                "roughness": "roughness", "roughness_gcv": "roughness_gcv", "gcv_weight": "gcv_weight",
                "n_constraints": "n_curve_constraints"}


@lru_cache(maxsize=128)
def surface_network(M, N):
    """The simplified network of Fig. 2 for ``M x N`` control points (cached)."""
    return simplify(models.tensor_product_surface(M - 1, N - 1), cache=False)


@lru_cache(maxsize=256)
def _spline_basis(degree, knots):
    """The B-spline basis of ``degree`` on a knot vector (its bytes), made and checked once."""
    U = np.frombuffer(knots, dtype=float)
    return bases.BSpline(len(U) - degree - 1, degree=degree, knots=U, domain=(0.0, 1.0))


def spline_family(U, V, degree):
    """``{"f": basis in s, "f*": basis in t}``: the given families of Fig. 2 on knots ``U``, ``V``."""
    return {"f": _spline_basis(degree[0], np.asarray(U, dtype=float).tobytes()),
            "f*": _spline_basis(degree[1], np.asarray(V, dtype=float).tobytes())}


class SurfaceLearner:
    """The control points of Fig. 2 for fixed knots, on data whose parameters may change.

    Parameters
    ----------
    U, V : array
        Knot vectors in s and t (checked; ``M = len(U) - p - 1``).
    degree : (p, q)
    layout : {"grid", "scattered"}
    smoothing : None, float or "gcv"
        Checked (:func:`~funcnets.surface.problem.check_smoothing`).
    constraints : CoefficientConstraints, optional
        On the ``P_a_b`` (:func:`~funcnets.surface.problem.curve_constraints`).
    roughness : str
        Checked (:func:`~funcnets.surface.problem.check_roughness`).

    Calling it with a :class:`~funcnets.surface.problem.SurfaceData` (checked)
    returns a :class:`~funcnets.surface.BSplineSurface` whose metadata hold the
    errors at the data (``distance_rms``, ``distance_mean``, ``distance_max``)
    and what the learner chose (:data:`LEARNER_META`).  ``normal``, where given
    (unpenalized, unconstrained scattered points in memory), is the
    :class:`~funcnets.learn.tensor.TensorNormal` of these knots on those points,
    summed already (the tolerance rounds hold it): the block solves it as it
    solves summed chunks (:meth:`~funcnets.learn.tensor.TensorBlock.solve_normal`),
    and one pass over the points gives the errors -- unless the system is too
    ill-conditioned to trust the normal equations alone (condition number above
    :data:`~funcnets.learn.solution.REFINE_ABOVE`, which the solve from the
    points refines, or singular): then the points are solved as without it.
    """

    def __init__(self, U, V, degree, layout, smoothing=None, constraints=None, roughness="auto"):
        self.knots, self.degree, self.grid = (U, V), tuple(degree), layout == "grid"
        self.smoothing, self.constraints, self.roughness = smoothing, constraints, roughness
        self.M, self.N = len(U) - degree[0] - 1, len(V) - degree[1] - 1
        self.network = surface_network(self.M, self.N)
        self.family = spline_family(U, V, degree)
        # the problem without its data (each call brings new (s, t)), and the registry's one choice for it
        self.problem = check_problem(self.network, None, self.family, penalty=smoothing, constraints=constraints,
                                     grid=self.grid, roughness=roughness, streamed=True)
        self.learner = learner_for(self.problem)
        if self.learner.name != "tensor_block":  # Fig. 2 is one tensor-product block, whatever the options
            raise AssertionError(f"the surface network was given to the {self.learner.name!r} learner")
        self.form = self.problem.form
        self.form.attach_bases(self.family, {}, refit=False)  # B-splines on given knots: fitted
        self.block = self.form.tensor  # its penalties come from roughness.py's cache, built once per knots
        self.energy = self.problem.energy
        # no penalty nor constraints: a singular solve names the knot spans without data, as fn.fit's
        self.coverage = smoothing is None and constraints is None

    def __call__(self, data, normal=None):
        if data.source is not None:
            return self._from_source(data)
        if normal is not None and self.coverage and not self.grid:
            surface = self._from_normal(data, normal)
            if surface is not None:
                return surface
        held = None if self.constraints is None else self.constraints.over(self.form.spec.constants,
                                                                            data.dim)
        values = {"s": data.s, "t": data.t, "P": data.values}
        design = self.block.design(self.form, values)  # built once: for the solve and the errors
        counts = functools.partial(coverage_counts, self.form, values) if self.coverage else None
        with blas_threads(self.M * self.N, banded=True):
            sol = covered(self.form, counts,
                          lambda: self.learner.solve(self.problem, values, data.weights, design, held), True)
        coef = np.asarray(sol.coefficients, dtype=float)
        errors = sol.errors or self.block.errors(self.form, coef, values, self.grid, design=design)
        return self._surface(self.block.control_net(self.form, coef), errors["P"], _diagnostics(sol))

    def _from_normal(self, data, normal):
        """The surface from the summed normal equations ``normal`` of ``data`` (:meth:`__call__`), or None
        where the solve from the points is needed (its QR, or its step of refinement)."""
        problem = self.problem
        try:
            with blas_threads(self.M * self.N, banded=True):
                sol = self.block.solve_normal(self.form, normal, problem.max_condition)
        except SingularSystemError:
            return None
        if not sol.condition <= REFINE_ABOVE:
            return None
        values = {"s": data.s, "t": data.t, "P": data.values}
        coef = np.asarray(sol.coefficients, dtype=float)
        errors = self.block.errors(self.form, coef, values, False)
        return self._surface(self.block.control_net(self.form, coef), errors["P"], _diagnostics(sol))

    def _from_source(self, data):
        """The surface for streamed points: the streamed ``fn.fit``'s solve of the block
        (:func:`~funcnets.learn.solvers.streamed.solve_block`, one pass of normal equations).

        ``data.source`` yields chunks ``{"X", "s", "t"}`` (and weights); the
        penalty, the constraints and the mean taken out of a penalized solve
        (``data.mean``, from the scan) are the in-memory solve's.  Errors at
        the points are :meth:`errors`' (one more pass, for the final surface only).
        """
        problem = self.problem
        job = ChunkJob(self.form, problem.penalty, problem.numeric, problem.energy, output="X", label="points")
        with blas_threads(self.M * self.N, banded=True):
            sol = solve_block(job, data.source, problem.max_condition, (np.asarray(data.mean, dtype=float), 1.0),
                              self.coverage)
        return self._surface(self.block.control_net(self.form, sol.coefficients), {}, _diagnostics(sol))

    def errors(self, surface, source):
        """``surface`` with its errors at streamed points in its metadata: the streamed ``fn.fit``'s
        error pass over ``source`` (:func:`~funcnets.learn.solvers.streamed.error_pass`)."""
        coef = self.block.columns(self.form, surface.control_points)
        errors, _ = error_pass(self.form, coef, {}, source, output="X", label="points")
        return surface.with_metadata({**surface.metadata, **errors["tensor"].summary()})

    def _surface(self, P, errors, diagnostics):
        meta = learner_meta(errors, diagnostics, self.smoothing, self.constraints, self.roughness)
        return BSplineSurface._trusted(P, self.knots, self.degree, meta)  # knots checked by the caller


def shared_learner(U, V, degree, layout, smoothing=None, roughness="auto"):
    """The :class:`SurfaceLearner` of these knots and options without constraints, made once.

    A selection fits every size on all the points and on each training fold,
    and the fits of one size share their knots: they share one learner (its
    linear form, bases and penalties) too.  A learner keeps nothing of the data
    it solves, so sharing it changes no result.
    """
    return _shared_learner(np.asarray(U, dtype=float).tobytes(), np.asarray(V, dtype=float).tobytes(),
                           tuple(degree), layout, smoothing, roughness)


@lru_cache(maxsize=64)
def _shared_learner(U, V, degree, layout, smoothing, roughness):
    return SurfaceLearner(np.frombuffer(U), np.frombuffer(V), degree, layout, smoothing, None, roughness)


def _diagnostics(sol):
    """The learner's choices in a tensor solution, named as ``fn.fit``'s diagnostics name them."""
    return {**smoothing_diagnostics(sol), "n_constraints": int(sol.n_constraints)}


def learner_meta(errors, diagnostics, smoothing, constraints, roughness):
    """A surface's metadata from its learner: errors at the data and the choices (:data:`LEARNER_META`).

    The one mapping for in-memory and streamed fits: ``errors`` is the
    learner's training errors of ``P``, ``diagnostics`` its diagnostics.
    """
    meta = {k: errors[k] for k in ("distance_rms", "distance_mean", "distance_max") if k in errors}
    meta.update({name: diagnostics[key] for key, name in LEARNER_META.items()
                 if key in diagnostics and (key != "n_constraints" or constraints is not None)})
    if smoothing is not None:
        meta.setdefault("roughness", roughness)  # the learner says which energy it used
        for name in ("edf", "gcv"):  # None where not computed (a fixed weight; edf above EDF_LIMIT)
            meta.setdefault(name, None)
    return meta


def learn_control_points(data, U, V, degree):
    """The engine path: the ``(M, N, d)`` control net for fixed parameters and knots.

    ``models.tensor_product_surface(M - 1, N - 1)`` -> ``simplify`` (cached per
    size) -> the linear form's tensor block with ``bases.BSpline`` for the
    given families ``f`` (in s) and ``f*`` (in t), solved by
    :mod:`funcnets.learn.tensor` (:class:`SurfaceLearner`); the learned
    constants ``P_i_j`` are the control points.  Any number ``d`` of
    coordinates share one factorization (the reproduction fits all surfaces
    and noise draws of a size in one call).
    """
    return SurfaceLearner(U, V, degree, data.layout)(data).control_points


def fit_data(data, size, degree, knots, iterations=4, smoothing=None, curves=None, roughness="auto", normal=None):
    """Fit checked ``data``; returns (surface, data with the final parameters).

    ``data`` is a :class:`~funcnets.surface.problem.SurfaceData` (points in
    memory) or streamed points (:class:`funcnets.surface.stream.StreamedPoints`,
    ``source`` set): the same fit with another source.  ``smoothing`` and
    ``roughness`` are checked already; ``size``, ``degree``, ``knots``,
    ``curves`` and ``iterations`` are checked here.  One
    :class:`SurfaceLearner` serves the first fit and every foot-point round
    of ``"plane"`` parameters (``data.foot_pointed``).  ``normal``: the summed
    normal equations of these knots on ``data``, for the first fit
    (:class:`SurfaceLearner`).
    """
    (M, N), (p, q) = check_shape(size, degree)
    if smoothing is None and curves is None:
        check_enough(data, M, N)
    rounds = check_int(iterations, "iterations", "fit_surface", minimum=0)
    spec_s, spec_t = knot_specs(knots)
    U = resolve_knots(spec_s, M, p, data.s, "s")
    V = resolve_knots(spec_t, N, q, data.t, "t")
    if curves is None:
        learner = shared_learner(U, V, (p, q), data.layout, smoothing, roughness)
    else:
        learner = SurfaceLearner(U, V, (p, q), data.layout, smoothing,
                                 curve_constraints(curves, U, V, (p, q)), roughness)
    surf = learner(data, normal)
    if data.layout == "scattered" and data.method in FOOT_POINT_METHODS:
        for _ in progress(range(rounds), total=rounds, desc="foot-point rounds"):
            data = data.foot_pointed(surf)
            surf = learner(data)
        data = replace(data, method=f"{data.method}+foot-point({iterations})")
    if data.source is not None:  # streamed points: the final surface's errors, one pass
        surf = learner.errors(surf, data.source)
    return with_errors(surf, data), data


def fit_in_memory(points, params=None, size=None, degree=3, knots="uniform", weights=None, *,
                  smoothing=None, roughness="auto", curves=None, iterations=4):
    """:func:`funcnets.surface.fit_surface` on points in memory: checked once (``points`` a
    :class:`~funcnets.surface.problem.SurfaceData`: checked already), fitted, checked against them."""
    data = points if isinstance(points, SurfaceData) else prepare_data(points, params, weights)
    surf, data = fit_data(data, size, degree, knots, iterations, check_smoothing(smoothing), curves,
                          check_roughness(roughness))
    check_fit_to_points(surf, data.values, data.weights)
    return surf


def with_errors(surf, data):
    """The fitted surface with the metadata of a fit: size, layout, parameterization, errors.

    The errors come from the learner where it computed them (its solve, or its
    error pass over streamed points), else from ``data.distances``.
    """
    known = surf.metadata
    if "distance_rms" in known:  # computed by the learner from its design matrices
        rms, mean, largest = known["distance_rms"], known["distance_mean"], known["distance_max"]
    else:
        rms, mean, largest = data.distances(surf)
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
    meta.update({k: known[k] for k in LEARNER_META.values() if k in known})
    if data.reason is not None:
        meta["parameterization_reason"] = data.reason
    if data.frame is not None:
        meta["xy_frame"] = {"origin": data.frame[0], "span": data.frame[1]}
    result = surf.with_metadata(meta)
    if data.source is None:  # points in memory: surface.parameters and .residuals
        result._fit_data = data
    return result
