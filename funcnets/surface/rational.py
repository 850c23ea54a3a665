"""Rational (NURBS) fitting: the homogeneous linear fit of the engine's model, then Levenberg-Marquardt.

``fit_surface(..., rational=True)`` and ``fit_curve(..., rational=True)`` run
two stages on the data ``x_k`` at parameters ``(s_k, t_k)``:

1. **Linear: the homogeneous model.**  The network
   :func:`funcnets.models.rational_surface` (or ``rational_curve``) states
   ``x W(s, t) - N(s, t) = 0`` with ``W`` and each coordinate of ``N`` tensor
   products of the B-spline families, linear in the weights ``w_ij`` and the
   homogeneous control points ``N_ij = w_ij P_ij``.  :func:`funcnets.simplify`
   returns it unchanged (no functional equation: it is already Fig. 2's form)
   and :func:`funcnets.fit` solves its homogeneous least squares with the
   scale gauge ``sum_ij w_ij = M N`` (a constraint row): :func:`linear_rational`.
   The learner registry gives it to its homogeneous tensor learner
   (:class:`~funcnets.learn.solvers.homogeneous.HomogeneousTensor`: the normal
   equations of the scattered tensor fit, with the compiled kernels where
   they pay, as the polynomial surface fit builds them; ``N`` eliminated, the
   gauge by a KKT row).  The fits make the problem less its data and the
   registry's choice once per size and run that learner's solve on the
   points (:func:`linear_stage`), as the polynomial surface fit does.  This is the
   *algebraic* error ``|W x - N|``, which weighs points by ``W``.
2. **The geometric error, parameters with the net** (orthogonal distance
   regression): Levenberg-Marquardt on the control points, the log-weights
   and every point's parameters from the linear fit
   (:func:`funcnets.surface.rational_refine.refine`, which says how it
   stops, what it holds and what it leaves free).  On exact conic shapes it
   converges to rounding on grids, and on scattered points inside the patch
   to 1e-12 or less (docs/nurbs.md).  A grid's points are parameterized one by one here (the
   result's ``parameters`` are per point).

Weights must be positive: a linear fit that leaves a weight ``<= 0`` (the
denominator would vanish or change sign inside the patch) is refused by name
(:class:`~funcnets.errors.FitError`) -- use fewer control points or a
polynomial fit.

What ``rational=True`` takes: grids, scattered points and heights, point
``weights``, every parameterization and knot rule.  Not (refused by name):
``smoothing`` (the roughness penalties are quadratic in the control points,
not in the rational surface), prescribed ``curves``, streamed points; size
selection (:func:`~funcnets.surface.select_surface`) has no rational option.

Examples
--------
>>> import numpy as np
>>> import funcnets as fn
>>> theta = np.linspace(0, np.pi / 2, 25)
>>> arc = fn.surface.fit_curve(np.c_[np.cos(theta), np.sin(theta)], size=3, degree=2, rational=True)
>>> arc
NURBSCurve(size=3, degree=2, dim=2)
>>> r = np.hypot(*arc(np.linspace(0, 1, 200)).T)          # on the unit circle everywhere
>>> bool(np.max(np.abs(r - 1)) < 1e-10), np.round(arc.weights / arc.weights[0], 8).tolist()
(True, [1.0, 0.70710678, 1.0])
"""

from functools import lru_cache
from math import comb

import numpy as np
from scipy.interpolate import BSpline

from .._io import check_spline_file
from ..errors import DataError, FileFormatError, FitError, FuncNetError, ParameterError, SingularSystemError
from .. import bases, models
from .rational_refine import ROUNDS, refine
from ..learn import fit
from ..learn.solvers.homogeneous import solve_homogeneous
from ..learn.solvers.problem import check_problem
from ..learn.solvers.registry import learner_for
from ..simplify import simplify

__all__ = ["RationalFiles", "basis_values", "rational_derivatives", "check_positive_weights", "rational_network",
           "rational_curve_network", "linear_rational", "homogeneous_fit", "LinearStage", "linear_stage",
           "check_weights_positive", "fit_rational_curve", "check_rational_options", "read_nurbs",
           "ROUNDS"]

def basis_values(knots, degree, x, nu=0):
    """The ``nu``-th derivatives of every B-spline of ``(knots, degree)`` at ``x``: dense ``(len(x), n)``."""
    n = len(knots) - degree - 1
    x = np.asarray(x, dtype=float).ravel()
    if nu > degree:
        return np.zeros((x.size, n))
    if nu == 0:
        return BSpline.design_matrix(x, knots, degree).toarray()
    return BSpline(knots, np.eye(n), degree, extrapolate=True)(x, nu)


def check_positive_weights(weights, shape, owner):
    """``weights`` as a finite, positive float array of ``shape``, or DataError naming the first bad one."""
    w = np.array(weights, dtype=float)
    if w.shape != tuple(shape):
        raise DataError(f"The weights of a {owner} must have shape {tuple(shape)}, one per control "
                        f"point. Got shape {w.shape} instead.")
    bad = ~(np.isfinite(w) & (w > 0))
    if np.any(bad):
        index = tuple(int(k) for k in np.argwhere(bad)[0])
        raise DataError(f"The weights of a {owner} must be finite and positive: weight {index} is "
                        f"{float(w[index])!r}. Use positive weights (a non-positive weight makes the "
                        "denominator vanish or change sign).")
    return w


def rational_derivatives(H, ds, dt):
    """The partials ``d^(a+b) S / ds^a dt^b`` for ``a <= ds``, ``b <= dt`` from homogeneous ones.

    ``H[a][b]`` is the ``(n, d + 1)`` partial of the homogeneous map
    ``(w S, w)``; returns ``S[a][b]`` (``(n, d)``), NURBS Book Algorithm A4.4.
    """
    S = [[None] * (dt + 1) for _ in range(ds + 1)]
    w = H[0][0][:, -1:]
    for a in range(ds + 1):
        for b in range(dt + 1):
            v = H[a][b][:, :-1].copy()
            for j in range(1, b + 1):
                v -= comb(b, j) * H[0][j][:, -1:] * S[a][b - j]
            for i in range(1, a + 1):
                v -= comb(a, i) * H[i][0][:, -1:] * S[a - i][b]
                for j in range(1, b + 1):
                    v -= comb(a, i) * comb(b, j) * H[i][j][:, -1:] * S[a - i][b - j]
            S[a][b] = v / w
    return S


NO_CAD = ("A NURBS {kind} has weights, and funcnets' {fmt} writer writes non-rational B-splines "
           "only (it would drop them); write it with to_3dm (Rhino keeps the weights) or to_json.")


class RationalFiles:
    """The STEP and IGES files of a NURBS class (:class:`~funcnets.surface.NURBSCurve`, ``NURBSSurface``).

    funcnets' STEP and IGES writers write non-rational B-splines, so a NURBS
    refuses them (:data:`NO_CAD`); reading one gives its B-spline as a NURBS
    with all weights 1 (:meth:`of_plain`).  A subclass sets ``kind`` and
    ``plain`` (its non-rational class) and lists this mixin first.
    """

    kind, plain = None, None

    @classmethod
    def of_plain(cls, spline):
        """The non-rational ``spline`` as this NURBS class, all weights 1."""
        return cls(spline.control_points, np.ones(spline.size), spline.knots, spline.degree, spline.metadata)

    def to_step(self, path):
        """Refused: the STEP writer writes non-rational B-splines only; use ``to_3dm`` or ``to_json``."""
        raise ParameterError(NO_CAD.format(kind=self.kind, fmt="STEP"))

    def to_iges(self, path):
        """Refused, as :meth:`to_step`."""
        raise ParameterError(NO_CAD.format(kind=self.kind, fmt="IGES"))

    @classmethod
    def from_step(cls, path, index=None):
        """The (non-rational) B-spline of a STEP file as a NURBS, all weights 1."""
        return cls.of_plain(cls.plain.from_step(path, index))

    @classmethod
    def from_iges(cls, path, index=None):
        """The (non-rational) B-spline of an IGES file as a NURBS, all weights 1."""
        return cls.of_plain(cls.plain.from_iges(path, index))


def read_nurbs(cls, data, fmt, kind):
    """The one JSON reader of :class:`NURBSSurface` and :class:`NURBSCurve`: ``cls`` from the dict ``data``.

    ``fmt`` is the file's ``format`` field and ``kind`` ``"surface"`` (a pair
    of knot vectors) or ``"curve"`` (one).  The fields are checked by
    :func:`funcnets._io.check_spline_file`; a file without weights, with
    weights that are not numbers or that do not fit the net is a
    FileFormatError naming the field.

    >>> from funcnets.surface import NURBSCurve
    >>> text = {"format": "funcnets.NURBSCurve", "degree": 1, "knots": [0, 0, 1, 1],
    ...         "control_points": [[0, 0], [1, 1]], "weights": [1, 2]}
    >>> read_nurbs(NURBSCurve, text, "funcnets.NURBSCurve", "curve").weights.tolist()
    [1.0, 2.0]
    """
    data = check_spline_file(data, fmt, kind)
    if "weights" not in data:
        raise FileFormatError(f"The NURBS {kind} file has no 'weights' field; a NURBS needs one weight "
                              "per control point.")
    try:
        weights = np.array(data["weights"], dtype=float)
    except (TypeError, ValueError) as err:
        raise FileFormatError(f"The NURBS {kind} file's 'weights' are not numbers ({err}).") from None
    try:
        knots = data["knots"]
        knots = (tuple(np.array(k, dtype=float) for k in knots) if kind == "surface"
                 else np.array(knots, dtype=float))
        return cls(np.array(data["control_points"], dtype=float), weights, knots, data["degree"],
                   data.get("metadata"))
    except (ValueError, TypeError, FuncNetError) as err:
        raise FileFormatError(f"The NURBS {kind} file is inconsistent: {err}") from err


@lru_cache(maxsize=64)
def rational_network(M, N, d):
    """The simplified :func:`funcnets.models.rational_surface` of ``M x N`` control points (cached)."""
    return simplify(models.rational_surface(M - 1, N - 1, d), cache=False)


@lru_cache(maxsize=64)
def rational_curve_network(M, d):
    """The simplified :func:`funcnets.models.rational_curve` of ``M`` control points (cached)."""
    return simplify(models.rational_curve(M - 1, d), cache=False)


def check_rational_options(smoothing=None, curves=None, owner="fit_surface"):
    """Refuse the options that ``rational=True`` does not take, by name."""
    if smoothing is not None:
        raise ParameterError(
            f"{owner}(..., rational=True) takes no 'smoothing': the roughness penalty is quadratic "
            "in the control points of a polynomial surface, not in a rational one. Fit without "
            "smoothing, or with rational=False.")
    if curves is not None:
        raise ParameterError(
            f"{owner}(..., rational=True) takes no prescribed 'curves': the curve constraints are "
            "linear in a polynomial net only. Fit with rational=False to interpolate curves.")


def linear_rational(network, data, family, n_weights, weights=None):
    """Stage 1: the engine's homogeneous fit ``x W - N = 0``; returns ``(w (K,), N (K, d))`` flat.

    ``data`` holds the inputs (``s`` [, ``t``], ``x_1 .. x_d``); the residual
    outputs are observed as zero and the gauge is ``sum w = K``.  Where
    the system is singular -- the data lie in a smaller rational space, as
    points of a polynomial surface do, so that ``W`` times any spline factor
    fits them too -- the weights start at 1 (one of the solutions) and ``N``
    is None.
    """
    d = sum(1 for name in data if name.startswith("x_"))
    n = len(data["s"])
    values = {**data, **{f"r_{k}": np.zeros(n) for k in range(1, d + 1)}}
    names = [c for c in network.network.constants if c.startswith("w_")]
    gauge = " + ".join(names) + f" - {n_weights}"
    try:
        fitted = fit(network, values, bases=family, constraints=[gauge], weights=weights)
    except SingularSystemError:  # the data leave the weights free (a polynomial fits them exactly)
        return np.ones(n_weights), None
    w = np.array([float(fitted.coefficients(c)) for c in names])
    N = np.column_stack([[float(fitted.coefficients(c.replace("w_", f"N{k}_", 1))) for c in names]
                         for k in range(1, d + 1)])
    return w, N


def check_weights_positive(w, shape):
    if np.sum(w) < 0:
        w = -w
    bad = np.flatnonzero(w <= 1e-12 * np.max(np.abs(w)))
    if bad.size:
        index = np.unravel_index(int(bad[0]), shape)
        name = "w_" + "_".join(str(int(i)) for i in index)
        raise FitError(
            f"The rational fit needs the weight {name} = {w[bad[0]] / np.mean(w):.3g} (relative to "
            f"their mean; {bad.size} of the {w.size} weights are <= 0): a NURBS needs positive "
            "weights, or its denominator vanishes inside the patch. Use fewer control points, "
            "other knots, or a polynomial fit (rational=False).")
    return w


def homogeneous_fit(Bs, Bt, X, weights=None):
    """``(w (K,), N (K, d))`` of stage 1 from the design matrices, or ``(1, None)`` where a polynomial fits.

    The numerical step of the engine's learner of the rational network
    (:func:`~funcnets.learn.solvers.homogeneous.solve_homogeneous`, the gauge
    ``sum w = K``), for callers that hold the matrices ``Bs`` ``(n, M)`` and
    ``Bt`` ``(n, N)`` (a curve: one column of ones); the fits go through
    :func:`linear_stage` instead.
    """
    solution = solve_homogeneous(Bs, Bt, X, weights)
    return solution.w, solution.N


class LinearStage:
    """Stage 1 through the engine for one rational network: its problem less the data, and its learner.

    ``network`` is :func:`rational_network` or :func:`rational_curve_network`.
    The checked problem without data, with the gauge ``sum w = K``, and the
    registry's learner for it (:func:`~funcnets.learn.solvers.registry.learner_for`:
    the homogeneous tensor learner) are made once, as
    :class:`~funcnets.surface.learner.SurfaceLearner` makes them, and shared
    by every fit of that size (:func:`linear_stage`: the learner keeps nothing
    of the data it solves).  Calling it runs that learner's solve on a fit's
    design ``(Bs, Bt)`` (the matrices or their spline rows at the points; a
    curve: ``Bt`` a column of ones), coordinates ``X`` ``(n, d)`` and point
    weights: ``(w (K,), N (K, d))``, or ``(1, None)`` where a polynomial fits.
    """

    def __init__(self, network):
        names = [c for c in network.network.constants if c.startswith("w_")]
        gauge = " + ".join(names) + f" - {len(names)}"
        self.problem = check_problem(network, None, None, constraints=[gauge], streamed=True)
        self.learner = learner_for(self.problem)
        if self.learner.name != "homogeneous_tensor":  # x W - N = 0 with the scale gauge, whatever the size
            raise AssertionError(f"the rational network was given to the {self.learner.name!r} learner")

    def __call__(self, design, X, point_weights=None):
        data = dict(zip(models.coordinate_names(X.shape[1]), X.T))
        solution = self.learner.solve(self.problem, data, point_weights, design)
        return solution.w, solution.N


@lru_cache(maxsize=64)
def linear_stage(shape, d):
    """The shared :class:`LinearStage` of a rational surface (``shape = (M, N)``) or curve (``(M,)``)."""
    network = rational_network(*shape, d) if len(shape) == 2 else rational_curve_network(*shape, d)
    return LinearStage(network)


def fit_rational_curve(X, s, U, degree, weights=None, iterations=None):
    """``(P (M, d), w (M,), final parameters, knots, steps)`` of a rational curve fit to ``X`` at ``s``.

    The knots are ``U`` unless the refinement stretched the curve over
    parameters beyond [0, 1] (:func:`~funcnets.surface.rational_refine.stretch`).
    """
    M = len(U) - degree - 1
    family = bases.BSpline(M, degree=degree, knots=np.asarray(U), domain=(0.0, 1.0))
    family.check_coverage(s)
    design = family.design_matrix(s), np.ones((len(s), 1))
    w, N = linear_stage((M,), X.shape[1])(design, X, weights)
    w = check_weights_positive(w, (M,))
    done = refine([U], (degree,), X, s[:, None], w, N, weights, iterations)
    return done.control_points, done.weights, done.parameters[:, 0], done.knots[0], done.steps
