"""Surfaces and curves to a tolerance: knots inserted where the residual is, until the error holds.

``fit_surface(points, tolerance=T)`` (and ``fit_curve(points, tolerance=T)``)
fits with the fewest knots this rule finds such that the error at the data is
at most ``T``, in one of three norms (``norm=``):

``"rms"``
    the (weighted) root mean square of the distances ``|S(s, t) - x|``;
``"max"``
    the largest distance;
``"sse"``
    the (weighted) sum of squared distances -- FITPACK's smoothing condition
    ``fp <= s`` (scipy's ``splrep(s=...)``, ``make_splrep(s=...)``,
    ``RectBivariateSpline(s=...)``, ``SmoothBivariateSpline(s=...)``).  Here
    a weight multiplies the *squared* distance; scipy's ``w`` multiplies the
    residual before it is squared, so scipy's ``w`` is ``weights=w**2``.

The method (:func:`refine`) is FITPACK's knot placement (Dierckx 1993,
*Curve and Surface Fitting with Splines*, Sec. 5.2 and 5.3 -- routines
``fpcurf``, ``fpknot``, ``fpregr``, ``fpsurf``), run on the functional
network's own solve (each candidate is a linear fit with given knots): a plain
round (no penalty, prescribed curves or foot points) is the tensor path's
least-squares solve alone -- on an unweighted grid the separable solve of
:class:`~funcnets.surface.tolerance_grid.GridRounds`, which keeps each
direction's banded factor between rounds, for scattered points
:func:`~funcnets.learn.tensor.solve_scattered` with ``residual=True`` (its
residual pass gives every point's residual: no evaluation of the surface a
round; ``keep_normal=True``, so that knot removal reads the last round's ``G``) on rows held per direction, else
:func:`~funcnets.learn.tensor.solve_tensor_lstsq` -- and the learner
(:class:`~funcnets.surface.learner.SurfaceLearner`) fits the chosen knots
once at the end, for the metadata of a fit of that size; other rounds run the
learner.  A curve runs FITPACK's curve rule itself (:func:`curve_to_tolerance`,
:mod:`funcnets.surface.curve_refine`: one banded least-squares solve a round
and ``fpknot``'s spans):

1. start with no interior knots (a polynomial in each direction), or with the
   ``knots=`` given;
2. fit; the residual energy ``fp`` is the (weighted) sum of squared
   distances (for ``norm="max"``, of the squared excesses over the tolerance);
3. if the error meets the tolerance, stop; otherwise insert knots where
   FITPACK would put them, as many as FITPACK's count ``nplus = min(2 nplus,
   max(nplus fpms / (fpold - fp), nplus / 2, 1))`` says (``fp`` the current
   energy, ``fpold`` the last one, ``fpms = fp - target``: as many knots as
   the last gain says are needed, at most twice as many as last time):

   * a grid (:class:`~funcnets.surface.tolerance_grid.GridRule`,
     ``fpregr``): the round's knots go into one direction, the one whose
     count is smaller (each direction keeps its own count and gain), into
     the spans of largest energy summed over the other direction, at the
     middle grid line inside (``fpknot``); a direction where no knot can
     lower the energy (data linear in t, say) is passed over, which FITPACK
     does not do;
   * scattered points (:class:`~funcnets.surface.tolerance_scattered.PanelKnots`,
     ``fpsurf``): each knot goes into the span, of either direction, of
     largest energy, at the energy's centre; FITPACK adds one knot a fit;
   * where the parameters move between rounds (``refine_positions=True``,
     which moves the knots too and takes one knot a round, and
     ``params="plane"``, whose foot points move): each knot goes into the span
     where it gains most per coefficient it adds (the gain estimated without
     a refit, :class:`_Gains`), at its middle data parameter;

4. repeat from 2; once the tolerance holds, the last round's knots are cut
   to the shortest prefix (in their order) that still meets it, by bisection
   (rounds marked ``"trim"``): FITPACK's count may overshoot.  Scattered
   points and unweighted grids (least squares in the ``"rms"`` or ``"sse"``
   norm, no penalty or prescribed curves; a grid started without interior
   knots) instead have knots taken away again, any of them, each priced
   exactly (:mod:`funcnets.surface.knot_removal`: from one pass over the
   points, on a grid from each direction's ``B^T B``,
   :func:`_grid_removals`; a round marked ``"removed"``), and the first
   rounds of scattered points run on every k-th point
   (:func:`_coarse_rounds`; rounds marked ``"points"``);
5. an unweighted grid started without interior knots also tries uniform
   nets (:class:`_UniformNets`, rounds marked ``"uniform"``: the smallest
   square, then the rectangles beside it,
   :func:`~funcnets.surface.tolerance_grid.smallest_uniform`), from the
   round where the rule's error comes within :data:`UNIFORM_NEAR` times the
   tolerance; the rule stops once its count reaches the uniform net's, and
   the fewer coefficients are returned (on data with detail everywhere, a
   DEM, the uniform net), after knot removal from each (the rule's knots
   and the uniform net's).  So a grid
   gets at most FITPACK's coefficients (its knots are some of ``regrid``'s,
   or of a uniform net of fewer), and scattered points, whose rounds take several knots at once,
   usually fewer than ``surfit``'s.  This is refinement where the error is,
   as in Lee, Wolberg and Shin (1997, multilevel B-splines), but with the
   knot vectors non-uniform and separate per direction.

For ``params="plane"`` the parameters are corrected once per round (one
foot-point round, :mod:`funcnets.surface.parameterize`), from the last round's
parameters, so a 3-D cloud's parameterization improves as its knots do.

What cannot be met is refused (:class:`~funcnets.errors.ToleranceError`): a
tolerance below :data:`NOISE_FACTOR` times the noise the data show
(:mod:`funcnets.surface.noise`), and a tolerance that would need more control
points than the data determine (no span with data left to split, or more
coefficients than points).  At :data:`MAX_ROUNDS` rounds (``max_rounds=``), or
at the size cap (``size=`` with a tolerance is the largest net allowed), the
fit stops with the best surface found and a
:class:`~funcnets.errors.ToleranceWarning`.

``refine_positions=True`` moves the knots of every round to a least-squares
optimum (:mod:`funcnets.surface.knot_positions`, free knots), one knot a
round: for small knot counts.

Streamed and Dask points run the scattered rule on one pass over the source a
round (:mod:`funcnets.surface.tolerance_streamed`).

Not done: knot removal on weighted grids and for ``norm="max"``; reuse of factorizations between the rounds of scattered points
(their knots change in both directions; what a round reuses is each
direction's B-spline rows while its knots stay, and its residual comes from
the solve's own pass over the points,
:class:`~funcnets.surface.tolerance_scattered.HeldRows`).

Examples
--------
>>> import numpy as np
>>> from funcnets.surface import fit_surface
>>> s = t = np.linspace(0, 1, 60)
>>> S, T = np.meshgrid(s, t, indexing="ij")
>>> z = np.tanh(20 * (S - 0.3)) + T                  # a sharp front across s, linear in t
>>> surf = fit_surface(z[..., None], params=(s, t), tolerance=1e-3)
>>> bool(surf.metadata["rms_error"] <= 1e-3), surf.size[1]      # t needs no interior knot
(True, 4)
"""

import contextlib
from dataclasses import replace

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import BSpline

from .._blas import blas_threads, one_thread
from .._validation import MAX_BASIS, check_choice, check_int
from ..bases.bspline_kernels import SplineRows
from ..errors import (DataError, FuncNetError, ParameterError, SingularSystemError, ToleranceError,
                      ToleranceWarning, warn)
from ..learn.tensor import solve_scattered, solve_tensor_lstsq
from . import curve as curve_module
from .bspline_surface import BSplineSurface, _degree_pair
from .curve_refine import BandedCurveFit, distinct_knots, fitpack_count, fitpack_knots, span_energies
from .knot_positions import optimize_positions
from .knot_removal import insertion_matrix, removable, remove_grid_knots, remove_knots
from .knots import insert_knot, resolve_knots, split_point, uniform_knots
from .fit_check import check_fit_to_points
from .learner import fit_data, with_errors
from .noise import line_noise, noise_level
from .tolerance_grid import REDUCIBLE, USEFUL, GridRounds, GridRule, smallest_uniform
from .tolerance_scattered import HeldRows, PanelKnots
from .problem import SurfaceData, check_roughness, check_smoothing, knot_specs, prepare_data

__all__ = ["fit_to_tolerance", "curve_to_tolerance", "refine", "check_tolerance", "NORMS", "NOISE_FACTOR", "MAX_ROUNDS"]

#: The error norms a tolerance is stated in.
NORMS = ("rms", "max", "sse")
#: A tolerance (as an RMS distance) below this many times the noise the data show is refused.
NOISE_FACTOR = 0.5
#: Refinement rounds at most, by default (each round is one fit).
MAX_ROUNDS = 60
#: On a grid, uniform nets are searched beside the rule once its error is within this factor of the tolerance.
UNIFORM_NEAR = 1.25
#: A uniform net meets below the tolerance less this fraction of it (its error from the energy formula).
UNIFORM_MARGIN = 1e-9
#: Scattered points the first rounds run on at most (every k-th point: :func:`_coarse_rounds`) ...
COARSE_POINTS = 2000
#: ... while their RMS error is above this many times the tolerance (an RMS distance), and
COARSE_ABOVE = 2.0
#: ... while they are at least this many to a coefficient.
COARSE_PER_COEFFICIENT = 10


def check_tolerance(tolerance, norm, max_rounds, owner="fit_surface"):
    """``(tolerance, norm, max_rounds)`` checked: a positive finite number, a norm of :data:`NORMS`."""
    check_choice(norm, "norm", owner, NORMS)
    try:
        value = float(tolerance)
    except (TypeError, ValueError):
        value = float("nan")
    if not np.isfinite(value) or value <= 0 or isinstance(tolerance, bool):
        raise ParameterError(f"The 'tolerance' parameter of {owner} must be a positive finite number "
                             f"(an error in the units of the points). Got {tolerance!r} instead.")
    rounds = check_int(MAX_ROUNDS if max_rounds is None else max_rounds, "max_rounds", owner, minimum=1)
    return value, norm, rounds


def fit_to_tolerance(points, params, size, degree, knots, weights, *, tolerance, norm="rms",
                     max_rounds=None, smoothing=None, roughness="auto", curves=None, iterations=4,
                     refine_positions=False):
    """:func:`funcnets.surface.fit_surface` with ``tolerance=``: points in memory, checked once, refined."""
    tolerance, norm, max_rounds = check_tolerance(tolerance, norm, max_rounds)
    data = prepare_data(points, params, weights)
    surf, data = refine(data, tolerance, norm, _degree_pair(degree, "fit_surface"), knots, size,
                        smoothing=check_smoothing(smoothing), roughness=check_roughness(roughness),
                        curves=curves, iterations=iterations, max_rounds=max_rounds,
                        refine_positions=_check_positions(refine_positions, curves))
    check_fit_to_points(surf, data.values, data.weights)
    return surf


def _check_positions(refine_positions, curves):
    if not isinstance(refine_positions, (bool, np.bool_)):
        raise ParameterError(f"The 'refine_positions' parameter must be True or False. Got {refine_positions!r}.")
    if refine_positions and curves is not None:
        raise ParameterError("refine_positions=True moves the knots, and the prescribed curves need the "
                             "surface's knots to hold their spline spaces: use one or the other.")
    return bool(refine_positions)


def curve_to_tolerance(X, s, method, degree, knots, weights, *, tolerance, norm="rms", max_rounds=None,
                       size=None, refine_positions=False):
    """The control polygon, knots and metadata of :func:`funcnets.surface.fit_curve` with ``tolerance=``.

    ``X`` ``(n, d)``, ``s`` and ``weights`` are checked already.  The rounds
    run on one banded least-squares solve each, with FITPACK's knots
    (:mod:`funcnets.surface.curve_refine`); with ``refine_positions=True`` the
    curve is the surface network with one constant function in t (degree 0,
    knots ``[0, 1]``) and runs through :func:`refine`, t never refined.
    """
    tolerance, norm, max_rounds = check_tolerance(tolerance, norm, max_rounds, "fit_curve")
    if _check_positions(refine_positions, None):
        return _curve_on_surface_path(X, s, method, degree, knots, weights, tolerance, norm, max_rounds, size)
    measure = _Measure(tolerance, norm, weights, len(X))
    noise = line_noise(s, X)
    _check_noise(measure, noise)
    U = _start_vector("uniform" if isinstance(knots, str) else knots, degree, s, "s")
    cap = _cap(None if size is None else (size, 1), (degree, 0))
    fit, distinct = BandedCurveFit(s, X, weights, degree), np.unique(s)
    rounds, best, nplus, fpold, order = [], None, 0, None, []

    def attempt(U, trim=False):
        candidate = _curve_round(fit, U, degree, measure, distinct, rounds, best)
        rounds.append({"size": candidate[1], "n_coefficients": candidate[1], "error": candidate[0]}
                      | ({"trim": True} if trim else {}))
        return measure.met(candidate[0]), candidate

    for _ in range(max_rounds):
        met, candidate = attempt(U)
        error, M, _, _, _, fp, energy = candidate
        if best is None or error < best[0]:
            best = candidate
        if met:
            if len(order) > 1:  # the round's knots in their order: the fewest that still meet it
                best = _shortest_prefix(len(order), lambda m: attempt(np.sort(np.concatenate([last, order[:m]])), True),
                                        best)
            break
        nplus = _how_many(nplus, fp, fpold, measure.target)
        fpold, last, edges = fp, U, distinct_knots(U)
        order = fitpack_knots(edges, distinct, span_energies(s, energy, edges), nplus,
                              min(cap[0], len(distinct)) - M)
        if not order:
            _limit(rounds, best[0], measure, cap[:1], len(X), "size" if M >= cap[0] else "data")
            break
        U = np.sort(np.concatenate([U, order]))
    else:
        _limit(rounds, best[0], measure, cap[:1], len(X), "rounds")
    error, M, U, P, fitted, _, _ = best
    dist = np.linalg.norm(fitted - X, axis=1)
    meta = {"size": M, "degree": degree, "n_points": len(X), "parameterization": method,
            "rms_error": float(np.sqrt(np.mean(dist**2))), "mean_error": float(np.mean(dist)),
            "max_error": float(np.max(dist)),
            "tolerance": {"value": tolerance, "norm": norm, "met": bool(measure.met(error)), "error": error,
                          "noise": noise, "knots": [U.tolist()], "rounds": rounds}}
    return P, U, meta


def _curve_round(fit, U, degree, measure, distinct, rounds, best):
    """``(error, M, U, P, fitted, fp, energy per point)`` of the least-squares curve with knots ``U``."""
    M = len(U) - degree - 1
    try:
        if M > len(distinct):
            raise np.linalg.LinAlgError("more control points than distinct parameters")
        P, fitted = fit(U)
    except np.linalg.LinAlgError:
        done = "" if best is None else f" The best fit had {best[0]:.4g} with {best[1]} control points."
        raise ToleranceError(
            f"Meeting the tolerance needs more control points than the data determine: {M} control "
            f"points on {len(distinct)} distinct parameters leave a basis function without data (or with "
            f"weights 0 only).{done} Ask for a larger tolerance, or give those points positive weights.") from None
    dist = np.sqrt(np.square(fitted - fit.X).sum(axis=1))
    energy = measure.energy(dist)
    error, fp = measure.errors(dist, energy)
    return error, M, U, P, fitted, fp, energy


def _curve_on_surface_path(X, s, method, degree, knots, weights, tolerance, norm, max_rounds, size):
    """A curve as the surface network with one constant t function, refined by :func:`refine`."""
    data = SurfaceData("grid", X[:, None, :], s, np.array([0.5]),
                       None if weights is None else weights[:, None], method)
    start = "uniform" if isinstance(knots, str) else knots
    surf, _ = refine(data, tolerance, norm, (degree, 0), (start, np.array([0.0, 1.0])),
                     None if size is None else (size, 1), max_rounds=max_rounds, refine_t=False,
                     refine_positions=True)
    meta = dict(surf.metadata)
    meta["size"] = surf.size[0]
    meta["degree"] = degree
    meta["tolerance"]["knots"] = meta["tolerance"]["knots"][:1]
    for r in meta["tolerance"]["rounds"]:
        r["size"] = r["size"][0]
    for key in ("layout", "xy_frame"):
        meta.pop(key, None)
    return surf.control_points[:, 0, :], surf.knots[0], meta


curve_module.TO_TOLERANCE[:] = [curve_to_tolerance]  # fit_curve(tolerance=) (curve.py cannot import this)


class _Measure:
    """The error of a fit in the tolerance's norm, and the residual energy the knots go after."""

    def __init__(self, tolerance, norm, weights, n_points):
        self.tolerance, self.norm = tolerance, norm
        self.w = None if weights is None else np.asarray(weights, dtype=float)
        total = n_points if self.w is None else float(self.w.sum())
        self.total = total
        #: The target of FITPACK's ``fp`` (the energy): the SSE the tolerance allows, 0 for max.
        self.target = {"rms": tolerance**2 * total, "sse": tolerance, "max": 0.0}[norm]

    def rms_tolerance(self):
        """The tolerance as an RMS distance (for the comparison with the noise)."""
        return {"rms": self.tolerance, "max": self.tolerance,
                "sse": np.sqrt(self.tolerance / self.total)}[self.norm]

    def energy(self, dist):
        """The residual energy of each point: its weighted squared distance (for max, squared excess)."""
        e = np.maximum(dist - self.tolerance, 0.0) if self.norm == "max" else dist
        return e**2 if self.w is None else self.w * e**2

    def error_of(self, fp):
        """The error in a least-squares norm ("rms", "sse") of the residual energy ``fp``."""
        return fp if self.norm == "sse" else float(np.sqrt(fp / self.total))

    def energy_of(self, error):
        """The residual energy ``fp`` of an ``error`` in a least-squares norm (:meth:`error_of` inverted)."""
        return error if self.norm == "sse" else error**2 * self.total

    def errors(self, dist, energy=None):
        """``(error in the norm, fp)`` of the distances ``dist``: fp is FITPACK's energy (the sum of
        :meth:`energy`, given or computed)."""
        fp = float((self.energy(dist) if energy is None else energy).sum())
        if self.norm == "max":
            return float(dist.max()), fp
        return self.error_of(fp), fp

    def of_residual(self, R):
        """``(error in the norm, fp, energy per point)`` of residual vectors ``R`` (last axis the coordinates)."""
        sq = np.einsum("...k,...k->...", R, R)
        if self.norm == "max":
            dist = np.sqrt(sq)
            energy = self.energy(dist)
            return float(dist.max()), float(energy.sum()), energy
        energy = sq if self.w is None else self.w * sq
        fp = float(energy.sum())
        return self.error_of(fp), fp, energy

    def met(self, error):
        return error <= self.tolerance


def refine(data, tolerance, norm, degree, knots="uniform", size=None, *, smoothing=None,
           roughness="auto", curves=None, iterations=4, max_rounds=None, refine_t=True,
           refine_positions=False):
    """The surface (and final data) of the fewest knots the rule finds that meet ``tolerance``.

    Parameters
    ----------
    data : SurfaceData
        Checked points in memory (:func:`~funcnets.surface.problem.prepare_data`).
    tolerance, norm, max_rounds
        Checked by :func:`check_tolerance`.
    degree : (p, q)
    knots : "uniform" or a pair of knot vectors
        The starting knots: "uniform" starts with none inside; arrays start
        from them (the spline space of prescribed ``curves`` must lie in it).
    size : (M_max, N_max), optional
        The largest net allowed (a limit: the fit stops there with a warning).
    refine_t : bool
        False keeps the t knots (a curve is a surface with one t function).
    refine_positions : bool
        Move the interior knots to a least-squares optimum after every round's
        insertion (:mod:`funcnets.surface.knot_positions`); one knot a round.

    Returns
    -------
    (BSplineSurface, SurfaceData)
        The surface's metadata hold ``tolerance`` (the value, the norm,
        whether it was met, the noise estimate, ``knots`` per direction and
        ``rounds``: per round the size, coefficients and the error in the norm).
    """
    (p, q) = degree
    measure = _Measure(tolerance, norm, data.weights, data.n_points)
    noise = noise_level(data)
    _check_noise(measure, noise)
    U, V = _start_knots(knots, degree, data)
    started = len(U) > 2 * (p + 1) or len(V) > 2 * (q + 1)  # interior knots given to start from
    cap = _cap(size, degree)
    rounds, best, nplus, fpold, order = [], None, 0, None, []
    ruled = None  # the rule's best where a uniform net is tried beside it
    method = data.method
    fixed = not refine_positions and method != "plane"  # the parameters stay: FITPACK's rules, set up once
    grid = GridRounds(data, degree) if fixed and data.layout == "grid" else None
    rule = GridRule(measure.target) if grid is not None else None
    panels = PanelKnots((data.s, data.t)) if fixed and data.layout == "scattered" else None
    held = HeldRows((data.s, data.t), degree) if panels is not None else None
    # the distinct parameters, for the grid's rules and the insertion by gains (FITPACK's scattered rule,
    # PanelKnots, has the sorted parameters it needs)
    distinct = None if panels is not None else (np.unique(data.s), np.unique(data.t))
    nets = _UniformNets(grid, degree, measure, cap, distinct, rounds,
                        grid is not None and data.weights is None and refine_t and not started)
    removes = panels is not None and norm != "max" and smoothing is None and curves is None
    grid_removes = (grid is not None and data.weights is None and norm != "max" and smoothing is None
                    and curves is None and not started)
    threads = contextlib.ExitStack()
    if held is not None:  # the scattered rounds' small solves in one BLAS thread, set once (not a round)
        threads.enter_context(one_thread())
    with threads:
        if panels is not None and norm != "max":
            U, V, nplus, fpold = _coarse_rounds(data, U, V, degree, measure, cap, refine_t, max_rounds - 1, rounds)
        for _ in range(max_rounds - len(rounds)):
            surf, data, R = _fit_round(data, U, V, degree, smoothing, roughness, curves, method, rounds, best,
                                       grid=grid, rows=held)
            error, fp, energy = measure.of_residual(R)
            M, N = len(U) - p - 1, len(V) - q - 1
            rounds.append({"size": [M, N], "n_coefficients": M * N, "error": error})
            if best is None or error < best[2]:
                best = (surf, data, error, (U, V))
            if measure.met(error):
                # the fewest of the round's knots that still meet it, by refits (knot removal, where it follows,
                # prices every knot from one pass instead); on a grid the uniform net of fewest coefficients
                # below this round's, if any, beside them (the trim is left out where it cannot win)
                uniform = nets.search(data, M * N)
                if len(order) > 1 and not (removes and removable(M * N)) and not grid_removes and not (
                        uniform is not None and _count(uniform[3], degree) <= _count(last, degree)):
                    best = _fewest(last, order, measure, best, data, degree, smoothing, roughness, curves,
                                   method, rounds, grid, held)
                ruled = best
                if uniform is not None and _count(uniform[3], degree) < _count(best[3], degree):
                    best = uniform
                break
            if nets.beaten(data, M * N, error):  # a uniform net has no more coefficients than the rule's next
                best = nets.candidate
                break
            if method == "plane":  # of this round's parameters (foot points move them)
                distinct = (np.unique(data.s), np.unique(data.t))
            last = (U, V)
            if grid is not None:  # FITPACK's grid rule (fpregr): one direction a round
                U, V, order, capped = _grid_insert(grid, rule, U, V, degree, data, R, measure, fp, energy,
                                                   distinct, cap, refine_t)
            else:
                nplus = 1 if refine_positions else _how_many(nplus, fp, fpold, measure.target)
                fpold = fp
                if panels is None:
                    U, V, order, capped = _insert(U, V, degree, data, _weighted(R, measure), distinct, nplus,
                                                  cap, refine_t)
                else:  # FITPACK's rule for scattered points (fpsurf)
                    U, V, order, capped = _scattered_insert(panels, U, V, degree, energy, nplus, cap, refine_t)
            if not order:
                _limit(rounds, best[2], measure, cap, data.n_points, "size" if capped else "data")
                break
            if refine_positions:
                U, V = optimize_positions(data, U, V, degree, smoothing, roughness, refine_t)
        else:
            _limit(rounds, best[2], measure, cap, data.n_points, "rounds")
        fallbacks = [] if ruled is None or best is ruled else [ruled]
        if grid_removes and measure.met(best[2]):
            best, fallbacks = _grid_removals(grid, best, ruled, measure, degree, rounds, refine_t)
        surf, data, error, (U, V) = best
        if removes and measure.met(error):
            U, V, error = _removal(held, data, surf, measure, error, rounds, refine_t)
    if method == "plane":
        data = replace(data, method=f"plane+foot-point({len(rounds)})")
        result = with_errors(surf, data)
    else:  # the learner's fit of the chosen knots, once: its metadata (and errors), as a fit of that size has
        # (scattered rounds: from the normal equations they hold for those knots, where they do: no pass to sum them)
        result, data, _ = _fit_round(data, U, V, degree, smoothing, roughness, curves, method, rounds, best,
                                     False, normal=None if held is None else held.normal_in((U, V)))
        for fallback in fallbacks:  # (a grid's removal or uniform net at the edge of the tolerance: the
            if measure.met(_learned_error(result, measure)):  # learner's fit misses it by rounding)
                break
            _, data, error, (U, V) = best = fallback
            result, data, _ = _fit_round(data, U, V, degree, smoothing, roughness, curves, method, rounds, best,
                                         False)
    result.metadata["tolerance"] = {
        "value": tolerance, "norm": norm, "met": bool(measure.met(error)), "error": error,
        "noise": noise, "knots": [np.asarray(U).tolist(), np.asarray(V).tolist()], "rounds": rounds}
    return result, data


def _coarse_rounds(data, U, V, degree, measure, cap, refine_t, max_rounds, rounds):
    """The first rounds of scattered points, on every k-th point: ``(U, V, nplus, fpold)`` to go on from.

    While the error is far above the tolerance, where the next knots go is
    decided by the energy of broad spans, which every k-th point (at most
    :data:`COARSE_POINTS` of them) tells as well as all do, at a k-th of the
    cost of a round.  So FITPACK's rounds (:class:`~funcnets.surface.tolerance_scattered.PanelKnots`
    and the count rule) run on that subsample, with the tolerance as an RMS
    distance, until its RMS error is within :data:`COARSE_ABOVE` times the
    tolerance, a round fails (a span without enough points) or the points
    are fewer than :data:`COARSE_PER_COEFFICIENT` a coefficient; the rounds
    on all points then go on from those knots, with FITPACK's count rule fed
    the last coarse energy scaled to all points (``fpold``).  Only the rounds
    on all points can meet the tolerance or be returned: a coarse round
    chooses knots, nothing else.  Each is recorded as a round with its
    ``"points"`` and the subsample's error.
    """
    step = -(-data.n_points // COARSE_POINTS)
    if step < 2:
        return U, V, 0, None
    w = None if data.weights is None else data.weights[::step]
    sub = replace(data, values=data.values[::step], s=data.s[::step], t=data.t[::step], weights=w)
    coarse = _Measure(measure.rms_tolerance(), "rms", w, sub.n_points)
    panels, held = PanelKnots((sub.s, sub.t)), HeldRows((sub.s, sub.t), degree)
    nplus, fpold = 0, None
    for _ in range(max_rounds):
        M, N = len(U) - degree[0] - 1, len(V) - degree[1] - 1
        if M * N * COARSE_PER_COEFFICIENT > sub.n_points:
            break
        surf, R = _plain_round(sub, U, V, degree, held)
        if surf is None:
            break
        error, fp, energy = coarse.of_residual(_residual(surf, sub) if R is None else R)
        if error <= COARSE_ABOVE * coarse.tolerance:
            break
        rounds.append({"size": [M, N], "n_coefficients": M * N, "error": error, "points": sub.n_points})
        nplus, fpold = _how_many(nplus, fp, fpold, coarse.target), fp
        U2, V2, order, _ = _scattered_insert(panels, U, V, degree, energy, nplus, cap, refine_t)
        if not order:
            break
        U, V = U2, V2
    return U, V, nplus, None if fpold is None else fpold * measure.total / coarse.total


def _removal(held, data, surf, measure, error, rounds, refine_t):
    """``(U, V, error)`` after knot removal (:mod:`funcnets.surface.knot_removal`), recorded as a round."""
    U, V = surf.knots
    fp = measure.energy_of(error)
    U2, V2, fp2, removed = remove_knots((held.rows(0, U), held.rows(1, V)), data.values, data.weights, (U, V),
                                        surf.degree, surf.control_points, fp, measure.target, refine_t,
                                        G=held.normal_of((U, V)))
    if not removed:
        return U, V, error
    held.keep_normal((U2, V2), _carried(held.normal_in((U, V)), (U, V), (U2, V2), surf.degree))
    error = measure.error_of(fp2)
    M, N = len(U2) - surf.degree[0] - 1, len(V2) - surf.degree[1] - 1
    rounds.append({"size": [M, N], "n_coefficients": M * N, "error": error, "removed": removed})
    return U2, V2, error


def _carried(normal, fine, knots, degree):
    """The normal equations ``normal`` of the knots ``fine`` carried into the spline space of ``knots``
    (``fine`` less the knots removal took away): ``T^T G T`` and ``T^T h``, ``T`` the knot insertion
    matrices of both directions (``B_coarse = B_fine T``: the normal equations of the same points on
    the coarser rows, to rounding); None without ``normal``."""
    if normal is None:
        return None
    Ts, Tt = (insertion_matrix(k, f, p) for k, f, p in zip(knots, fine, degree))
    T = np.kron(Ts, Tt)  # (the unknowns in natural order i * N + j: s outer)
    G = normal.G.toarray() if sp.issparse(normal.G) else np.asarray(normal.G, dtype=float)
    return replace(normal, G=T.T @ G @ T, h=T.T @ normal.h, shape=(Ts.shape[1], Tt.shape[1]))


def _check_noise(measure, noise):
    """Refuse a tolerance below :data:`NOISE_FACTOR` times the ``noise`` the data show."""
    if measure.rms_tolerance() < NOISE_FACTOR * noise:
        raise ToleranceError(
            f"A tolerance of {measure.tolerance:g} ({measure.norm}) lies below the noise the data show: "
            f"their point-to-point scatter is about {noise:.3g} (a standard deviation, "
            "funcnets.surface.noise), and meeting the tolerance would fit the noise. Ask for a "
            f"tolerance of at least {NOISE_FACTOR * noise:.3g} as an RMS distance, or smooth the data.")


def _shortest_prefix(n, attempt, best):
    """The candidate of the shortest prefix ``m < n`` of a round's knots that meets, by bisection.

    ``attempt(m)`` fits with the first ``m`` knots and returns ``(met, candidate)``;
    ``n`` knots meet (``best``).
    """
    lo, hi = 1, n
    while lo < hi:
        mid = (lo + hi) // 2
        met, candidate = attempt(mid)
        if met:
            hi, best = mid, candidate
        else:
            lo = mid + 1
    return best


def _fewest(last, order, measure, best, data, degree, smoothing, roughness, curves, method, rounds, grid=None,
            held=None):
    """The shortest prefix of the last round's knots (bisection) that still meets the tolerance.

    FITPACK's count rule may overshoot in the last round (it doubles); the
    knots of a round were chosen in order of gain, so a prefix is the natural
    smaller candidate.  Each try is one more fit, recorded as a round.
    """
    def attempt(m):
        U, V = last
        for axis, x in order[:m]:
            U, V = (insert_knot(U, x), V) if axis == 0 else (U, insert_knot(V, x))
        surf, fitted, R = _fit_round(data, U, V, degree, smoothing, roughness, curves, method, rounds, best,
                                     grid=grid, rows=held)
        error = measure.of_residual(R)[0]
        M, N = len(U) - degree[0] - 1, len(V) - degree[1] - 1
        rounds.append({"size": [M, N], "n_coefficients": M * N, "error": error, "trim": True})
        return measure.met(error), (surf, fitted, error, (U, V))

    return _shortest_prefix(len(order), attempt, best)


def _start_knots(knots, degree, data):
    """The starting knot vectors: none inside for "uniform", else the arrays given."""
    spec_s, spec_t = knots if isinstance(knots, tuple) and len(knots) == 2 else knot_specs(knots)
    return _start_vector(spec_s, degree[0], data.s, "s"), _start_vector(spec_t, degree[1], data.t, "t")


def _start_vector(spec, degree, params, name):
    """One direction's starting knots: none inside for "uniform", else the array given (checked)."""
    if isinstance(spec, str):
        check_choice(spec, "knots", "fit_surface (with a tolerance)", ("uniform",))
        return resolve_knots("uniform", degree + 1, degree, params, name)
    arr = np.asarray(spec, dtype=float).ravel()
    n_basis = len(arr) - degree - 1 if len(arr) >= 2 * (degree + 1) else len(arr) + degree + 1
    return resolve_knots(arr, n_basis, degree, params, name)


def _cap(size, degree):
    """The largest ``(M, N)``: ``size`` where given, else :data:`MAX_BASIS` per direction."""
    if size is None:
        return MAX_BASIS, MAX_BASIS
    pair = size if isinstance(size, (tuple, list)) else (size, size)
    if len(pair) != 2:
        raise ParameterError(f"The 'size' parameter of fit_surface must be an int or a pair (M, N). "
                             f"Got {size!r} instead.")
    return tuple(check_int(v, "size", "fit_surface", minimum=d + 1, limit=MAX_BASIS)
                 for v, d in zip(pair, degree))


def _fit_round(data, U, V, degree, smoothing, roughness, curves, method, rounds, best, plain=True, grid=None,
               rows=None, normal=None):
    """One candidate ``(surface, data, residual at the data)``: the linear fit with knots ``U``, ``V``
    (one foot-point round for "plane"); not ``plain``, the learner's fit with its metadata and errors
    (:func:`~funcnets.surface.learner.fit_data`) and no residual.

    Without a penalty, prescribed curves or foot-point rounds (``plain``), the
    round is the tensor path's least-squares solve alone: on an unweighted grid
    the separable solve of :class:`~funcnets.surface.tolerance_grid.GridRounds`
    (``grid``), which keeps each direction's factor between rounds, else
    :func:`_plain_round` (scattered points: on the rows ``rows``, a
    :class:`~funcnets.surface.tolerance_scattered.HeldRows`, holds); otherwise, or where that solve is singular, the
    learner's fit, which names why.  ``normal``: the normal equations of these
    knots on ``data``, summed already, for the learner (:func:`~funcnets.surface.learner.fit_data`).
    """
    M, N = len(U) - degree[0] - 1, len(V) - degree[1] - 1
    if smoothing is None and curves is None:
        _check_determined(data, M, N, rounds, best)
        if plain and method != "plane":
            solved = grid.fit(U, V) if grid is not None and data.weights is None else None
            if solved is not None:
                return BSplineSurface._trusted(solved[0], (U, V), degree), data, solved[1]
            surf, R = _plain_round(data, U, V, degree, rows)
            if surf is not None:
                return surf, data, _residual(surf, data) if R is None else R
    try:
        surf, fitted = fit_data(replace(data, method=method), (M, N), degree, (U, V),
                                iterations=1 if method == "plane" else 0, smoothing=smoothing,
                                curves=curves, roughness=roughness, normal=normal)
    except (DataError, FuncNetError) as err:
        if best is None:
            raise
        raise ToleranceError(
            f"Meeting the tolerance needs more control points than the data determine: the fit "
            f"with {M} x {N} control points fails ({err}). The best fit had {best[2]:.4g} with "
            f"{rounds[-1]['size'][0]} x {rounds[-1]['size'][1]}; ask for a larger tolerance, or "
            "add smoothing= (a penalty lets knot spans go without data).") from None
    return surf, fitted, _residual(surf, fitted) if plain else None


def _plain_round(data, U, V, degree, held=None):
    """``(surface, residual or None)``: the least-squares surface with knots ``U``, ``V`` from the tensor
    solve alone, or ``(None, None)`` where singular.

    The learner of a round's knots would build the network of ``M N``
    control points anew (the knots change every round); the solve it runs is
    :func:`~funcnets.learn.tensor.solve_tensor_lstsq` on the B-spline design
    matrices, called here directly on the checked data.  Scattered points run
    its scattered path with ``residual=True``: the solve's own pass over the
    points for the residual sum keeps the residual at every point, so the round
    needs no evaluation of the surface (None where that pass is not the final
    one: weights, or a refined solve).
    """
    grid = data.layout == "grid"
    if held is not None and not grid:
        rows = held.rows(0, U), held.rows(1, V)
    else:
        rows = SplineRows(data.s, U, degree[0]), SplineRows(data.t, V, degree[1])
    threads = (contextlib.nullcontext() if held is not None and not grid  # (refine holds one thread)
               else blas_threads((len(U) - degree[0] - 1) * (len(V) - degree[1] - 1), banded=True))  # as the learner
    try:
        with threads:
            if grid:
                sol = solve_tensor_lstsq(*(r.matrix() for r in rows), data.values, grid=True, weights=data.weights)
            else:
                sol = solve_scattered(*rows, data.values, data.weights, residual=True, keep_normal=held is not None)
    except SingularSystemError:
        return None, None
    if held is not None and not grid:  # (knot removal after the rounds reads the last G)
        held.keep_normal((U, V), sol.normal)
    C = np.asarray(sol.coefficients, dtype=float).reshape(len(U) - degree[0] - 1, len(V) - degree[1] - 1, -1)
    return BSplineSurface._trusted(C, (U, V), degree), getattr(sol, "residual", None)


class _UniformNets:
    """Uniform nets beside FITPACK's rule, on an unweighted grid started without interior knots (``eligible``).

    :meth:`search` finds the uniform net of fewest coefficients below a bound
    (:func:`_uniform`), once for each larger bound.  It is asked first while the
    rule still runs, once the rule's error comes within :data:`UNIFORM_NEAR`
    times the tolerance (below a bound of the rule's count scaled by the
    squared ratio of error to tolerance: the count the rule would need were
    its error to fall as the knot spacing), so that the rule stops
    (:meth:`beaten`) as soon as its count reaches the uniform net's -- every
    later round of the rule, and so its result, has more coefficients.
    """

    def __init__(self, grid, degree, measure, cap, distinct, rounds, eligible):
        self.grid, self.degree, self.measure, self.cap, self.distinct, self.rounds = (grid, degree, measure, cap,
                                                                                    distinct, rounds)
        self.bound = 0 if eligible else None  # the largest bound searched below (None: never)
        self.candidate = None

    def search(self, data, bound):
        """The candidate ``(None, data, error, knots)`` of the uniform net of fewest coefficients below
        ``bound`` that meets the tolerance, or None."""
        if self.bound is not None and bound > self.bound:
            self.candidate = _uniform(self.grid, self.degree, self.measure, self.cap, self.distinct, self.rounds,
                                      data, bound)
            self.bound = bound
        return self.candidate

    def beaten(self, data, count, error):
        """Whether the rule, at ``count`` coefficients with ``error`` (not met), can stop: a uniform net
        meets with at most ``count`` (searched here once the error is near the tolerance)."""
        if self.bound == 0:
            ratio = error / self.measure.tolerance
            ratio = np.sqrt(ratio) if self.measure.norm == "sse" else ratio  # (sse: an energy)
            if ratio <= UNIFORM_NEAR:
                self.search(data, int(np.ceil(count * ratio**2)) + 1)
        return self.candidate is not None and count >= _count(self.candidate[3], self.degree)


def _uniform(grid, degree, measure, cap, distinct, rounds, data, bound):
    """The candidate ``(None, data, error, knots)`` of the uniform net of fewest coefficients below ``bound``
    that meets the tolerance, or None (:func:`~funcnets.surface.tolerance_grid.smallest_uniform`; its tries
    are rounds marked ``"uniform"``).

    A try's error comes from :meth:`~funcnets.surface.tolerance_grid.GridRounds.energy` (no residual
    formed), for ``norm="max"`` from the residual of :meth:`~funcnets.surface.tolerance_grid.GridRounds.fit`;
    it meets below the tolerance less :data:`UNIFORM_MARGIN` of it, so that the learner's own fit of the
    net, which differs by rounding, meets it too.
    A net where the normal equations are not trusted does not meet.  The candidate's surface is left to
    the learner's final fit (None here).
    """
    p, q = degree
    errors = {}

    def error(M, N):
        Uu, Vu = uniform_knots(M, p), uniform_knots(N, q)
        if measure.norm == "max":
            solved = grid.fit(Uu, Vu)
            value = None if solved is None else measure.of_residual(solved[1])[0]
        else:
            fp = grid.energy(Uu, Vu)
            value = None if fp is None else measure.error_of(fp)
        if value is not None:
            rounds.append({"size": [M, N], "n_coefficients": M * N, "error": value, "uniform": True})
            errors[M, N] = value
        return value

    high = (min(cap[0], len(distinct[0])), min(cap[1], len(distinct[1])))
    net = smallest_uniform(error, measure.tolerance * (1 - UNIFORM_MARGIN), bound, (p + 1, q + 1), high)
    return None if net is None else (None, data, errors[net], (uniform_knots(net[0], p), uniform_knots(net[1], q)))


def _grid_removals(grid, best, ruled, measure, degree, rounds, refine_t):
    """``(candidate, fallbacks)``: knot removal on an unweighted grid from the rule's result (``ruled``,
    where it met) and from the uniform net chosen (``best``, where it is one), the fewer coefficients
    (a tie: ``best``'s); ``fallbacks`` the candidates it came from, fewest coefficients first, for a
    learner's fit that misses by rounding.  Each removal is a round marked ``"removed"``."""
    starts = [best] + ([ruled] if ruled is not None and ruled is not best else [])
    removed = [_grid_removal(grid, start, measure, degree, rounds, refine_t) for start in starts]
    k = min(range(len(starts)), key=lambda k: (_count(removed[k][3], degree), k))
    others = sorted((start for start in starts if start is not starts[k]), key=lambda c: _count(c[3], degree))
    return removed[k], [c for c in [starts[k]] + others if c is not removed[k]]


def _grid_removal(grid, candidate, measure, degree, rounds, refine_t):
    """The candidate ``(None, data, error, knots)`` after knot removal from ``candidate`` on an unweighted
    grid (:func:`~funcnets.surface.knot_removal.remove_grid_knots`, from each direction's ``B^T B`` and
    the least-squares fit with its knots), recorded as a round; ``candidate`` itself where no knot can go
    or the normal equations are not trusted."""
    surf, data, error, (U, V) = candidate
    grams = grid.grams(U, V)
    if grams is None:
        return candidate
    C = grid.coefficients(U, V) if surf is None else surf.control_points  # (a uniform net's is left to the learner)
    fp = measure.energy_of(error)
    U2, V2, fp2, removed = remove_grid_knots(grams, C, (U, V), degree, fp, measure.target, refine_t)
    if not removed:
        return candidate
    error = measure.error_of(fp2)
    M, N = len(U2) - degree[0] - 1, len(V2) - degree[1] - 1
    rounds.append({"size": [M, N], "n_coefficients": M * N, "error": error, "removed": removed})
    return None, data, error, (U2, V2)


def _count(knots, degree):
    """The coefficients of a net with these knot vectors."""
    return (len(knots[0]) - degree[0] - 1) * (len(knots[1]) - degree[1] - 1)


def _learned_error(surf, measure):
    """The error of the learner's unweighted fit in the tolerance's norm (from its metadata)."""
    meta = surf.metadata
    return {"rms": meta["rms_error"], "max": meta["max_error"],
            "sse": meta["rms_error"] ** 2 * meta["n_points"]}[measure.norm]


def _check_determined(data, M, N, rounds, best):
    n_s, n_t = data.values.shape[:2] if data.layout == "grid" else (data.n_points, data.n_points)
    if M * N <= data.n_points and M <= n_s and N <= n_t:
        return
    error = "" if best is None else f" The best fit had {best[2]:.4g} with {rounds[-1]['size'][0]} x " \
                                    f"{rounds[-1]['size'][1]} control points."
    raise ToleranceError(
        f"Meeting the tolerance needs more control points ({M} x {N}) than the data determine "
        f"({data.n_points} points).{error} Ask for a larger tolerance, or add smoothing=.")


def _residual(surf, data):
    """The data less the surface at their parameters (a grid's shape, or ``(n, d)``)."""
    return data.values - surf(data.s, data.t, grid=data.layout == "grid")


def _grid_insert(grid, rule, U, V, degree, data, R, measure, fp, energy, distinct, cap, refine_t):
    """FITPACK's knots of a grid round (:class:`~funcnets.surface.tolerance_grid.GridRule`), in one direction."""
    knots = [U, V]
    sizes = [len(k) - d - 1 for k, d in zip(knots, degree)]
    room = [min(cap[a], len(distinct[a])) - sizes[a] for a in (0, 1)]
    if not refine_t:
        room[1] = 0
    def open_(axis):  # can a knot in this direction lower the energy at all? (once it clearly can: yes)
        if rule.useful[axis]:
            return True
        share = grid.reducible(axis, (U, V), _weighted(R, measure)) / max(fp, 1e-300)
        rule.useful[axis] = share > USEFUL
        return share > REDUCIBLE

    axis, new = rule.insert(knots, fp, energy, (data.s, data.t), distinct, room, open_)
    if axis is not None:
        knots[axis] = np.sort(np.concatenate([knots[axis], new]))
    capped = any(sizes[a] >= cap[a] for a in (0, 1) if a == 0 or refine_t)
    return knots[0], knots[1], [(axis, x) for x in new], capped


def _weighted(R, measure):
    """The residual vectors ``R`` the knots go after: ``sqrt(weight)`` times the residual (for ``"max"``,
    shortened by the tolerance: only the excess counts)."""
    scale = np.ones(R.shape[:-1]) if measure.w is None else np.sqrt(measure.w)
    if measure.norm == "max":
        dist = np.linalg.norm(R, axis=-1)
        scale = scale * np.maximum(dist - measure.tolerance, 0.0) / np.maximum(dist, 1e-300)
    return R * scale[..., None]


def _scattered_insert(panels, U, V, degree, energy, nplus, cap, refine_t):
    """FITPACK's knots of a scattered round (:class:`~funcnets.surface.tolerance_scattered.PanelKnots`)."""
    knots = [U, V]
    sizes = [len(k) - d - 1 for k, d in zip(knots, degree)]
    room = [cap[0] - sizes[0], cap[1] - sizes[1] if refine_t else 0]
    order = panels(knots, energy, nplus, room)
    for axis in (0, 1):  # (all of a direction's new knots at once: one sort, as insert_knot one by one)
        new = [x for a, x in order if a == axis]
        if new:
            knots[axis] = np.sort(np.concatenate([knots[axis], new]))
    capped = any(sizes[a] >= cap[a] for a in (0, 1) if a == 0 or refine_t)
    return knots[0], knots[1], order, capped


def _how_many(nplus, fp, fpold, target):
    """FITPACK's number of knots to add next (``fpcurf``): 1 first, then from the last gain."""
    return 1 if fpold is None else fitpack_count(nplus, fp, fpold - fp, target)


def _insert(U, V, degree, data, residual, distinct, nplus, cap, refine_t):
    """Up to ``nplus`` knots where the gain per added coefficient is largest (:class:`_Gains`)."""
    knots, order, capped = [U, V], [], False
    gains = _Gains(data, residual, degree, (U, V), distinct)
    spans = [gains.spans(0, U), gains.spans(1, V) if refine_t else []]
    for _ in range(nplus):
        M, N = (len(k) - d - 1 for k, d in zip(knots, degree))
        best = None
        for axis in (0, 1):
            if spans[axis] and (M, N)[axis] >= cap[axis]:
                capped = True
                continue
            for k, (a, b, x, gain) in enumerate(spans[axis]):
                score = gain / (N, M)[axis]  # a knot in s adds N control points, one in t adds M
                if x is not None and gain > 0 and (best is None or score > best[0]):
                    best = (score, axis, k)
        if best is None:
            break
        _, axis, k = best
        a, b, x, _ = spans[axis][k]
        knots[axis] = insert_knot(knots[axis], x)
        spans[axis][k: k + 1] = [(a, x, None, 0.0), (x, b, None, 0.0)]  # split once a round
        order.append((axis, x))
    return knots[0], knots[1], order, capped


class _Gains:
    """What a knot would gain: the drop of the residual energy its one new basis function allows.

    Inserting a knot ``x`` in s adds one dimension to the s spline space: the
    function ``g = (I - P_s) b`` left of a new B-spline ``b`` at ``x`` once its
    projection on the old space (at the data's s) is taken out.  On a grid
    the residual ``R`` of a least-squares fit is orthogonal to the old tensor
    space, so the knot lowers the energy by exactly
    ``|Q_t^T R^T g|^2 / |g|^2`` (``Q_t`` an orthonormal basis of the t
    splines at the data's t) -- no refit needed.  For scattered points the new
    B-spline times the t splines gives columns ``G`` on its support; ``G^T r``
    is exact (the old part of ``b`` meets the residual in 0), and the gain is
    taken as ``(G^T r)^T (G^T G)^{-1} (G^T r)`` (a local estimate: ``G^T G``
    counts the old part too).  A residual that the
    other direction explains already (a surface linear in t: no t knot helps)
    gains nothing.  Weights and penalties are left out of the estimate (they
    are in the fit).
    """

    def __init__(self, data, residual, degree, knots, distinct):
        self.data, self.residual, self.degree, self.distinct = data, residual, degree, distinct
        self.knots, self.grid = knots, data.layout == "grid"
        self.Q, self.B = [], []
        for axis in (0, 1):
            B = BSpline.design_matrix((data.s, data.t)[axis], knots[axis], degree[axis]).toarray()
            self.B.append(B)
            self.Q.append(np.linalg.qr(B)[0] if self.grid else None)
        if self.grid:  # R projected on the other direction's splines: (n_u, N_other, d) per direction
            self.RQ = [np.einsum("ijk,jl->ilk", residual, self.Q[1]),
                       np.einsum("jik,jl->ilk", residual, self.Q[0])]

    def spans(self, axis, knots):
        """``[(a, b, split point or None, gain), ...]`` for every knot span of direction ``axis``."""
        edges = np.unique(knots)
        return [self.option(axis, a, b) for a, b in zip(edges[:-1], edges[1:])]

    def option(self, axis, a, b):
        x = split_point([a, b], self.distinct[axis], 0)
        return (a, b, x, 0.0 if x is None else self.gain(axis, x))

    def gain(self, axis, x):
        """The drop of the residual energy a knot at ``x`` in direction ``axis`` allows."""
        u, p = (self.data.s, self.data.t)[axis], self.degree[axis]
        new = insert_knot(self.knots[axis], x)
        j = min(max(int(np.searchsorted(new, x, "left")) - (p + 1) // 2, 0), len(new) - p - 2)
        b = np.nan_to_num(BSpline.basis_element(new[j: j + p + 2], extrapolate=False)(u))  # 0 off its support
        if not self.grid:  # scattered: the new B-spline itself (its old part meets r in 0), on its support
            rows = b != 0
            G = b[rows, None] * self.B[1 - axis][rows]
            c = G.T @ self.residual[rows]
            return float(np.sum(c * np.linalg.lstsq(G.T @ G, c, rcond=None)[0]))
        Q = self.Q[axis]
        g = b - Q @ (Q.T @ b)
        gg = float(g @ g)
        if gg <= 1e-14 * float(b @ b):
            return 0.0
        return float(np.sum(np.einsum("i,ilk->lk", g, self.RQ[axis]) ** 2) / gg)


def _limit(rounds, error, measure, cap, n_points, why):
    """Stop at a limit (rounds, size or no span left): a warning where it is a limit, else a refusal.

    ``cap`` the size limit, ``(M, N)`` of a surface or ``(M,)`` of a curve.
    """
    size = " x ".join(str(v) for v in np.atleast_1d(rounds[-1]["size"]))
    if why == "data":
        raise ToleranceError(
            f"Meeting the tolerance of {measure.tolerance:g} ({measure.norm}) needs more control "
            f"points than the data determine: no knot span with data inside is left to split at "
            f"{size} control points ({n_points} points), where the error is {error:.4g}. Ask for a "
            "larger tolerance.")
    limit = (f"its limit of {len(rounds)} rounds (max_rounds=)" if why == "rounds"
             else f"the size limit {' x '.join(str(v) for v in cap)} (size=)")
    warn(ToleranceWarning(
        f"The fit to a tolerance of {measure.tolerance:g} ({measure.norm}) stopped at {limit} with "
        f"an error of {error:.4g} at {size} control points; this best fit is returned. Raise {{0}} "
        "or {1}, or ask for a larger tolerance.",
        advice=[("max_rounds", None), ("size", None)]))
