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
   regression).  The chord or plane parameters of the data are not those of
   a rational shape (the angle of a circle is not a rational function of the
   NURBS parameter), so the weights alone cannot reach the exact shape.
   Levenberg-Marquardt (:class:`_Orthogonal`) starts from the linear fit's
   weights and control points ``P = N / w`` and moves the control points, the
   log-weights (so the weights stay positive) and every point's parameters
   together on ``sum_k |x_k - S(u_k)|^2``, with the analytic Jacobian, the
   parameters eliminated point by point and the reduced system built from
   Kronecker blocks (no Jacobian of the size of the data is formed).  It
   stops when a step gains less than :data:`GAIN` of the squared distances,
   at :data:`ROUNDS` steps, or at rounding; it does not run where the linear
   fit is already within :data:`EXACT` of the points (they lie on a NURBS at
   their parameters).  ``iterations=0`` holds the parameters (the net and
   the weights still move).  Parameters that start at an end of [0, 1] (a
   grid's rim, a curve's end points) stay there: the data's rim is the
   patch's, or a larger patch of the same shape would fit as well.
   :func:`gauges` fixes the weights' scale and, in a Bezier direction, the
   Moebius reparameterization, and :func:`standard_form` puts the result in
   that form exactly.  On grids it converges in about 10 steps to rounding;
   on scattered points inside the patch, which hold its rim only weakly, it
   stalls near 1e-8 (docs/nurbs.md says why).  Moving the parameters alone
   (foot-point rounds between fits, as ``params="plane"`` does) was tried
   first: on a quarter circle it was still at 1e-3 after 60 rounds.  A grid's
   points are parameterized one by one here (the result's ``parameters``
   are per point).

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
import scipy.linalg
from scipy.interpolate import BSpline

from .._progress import progress
from .._io import check_spline_file
from ..errors import DataError, FileFormatError, FitError, FuncNetError, ParameterError, SingularSystemError
from .. import bases, models
from ..learn import fit
from ..learn.solvers.homogeneous import solve_homogeneous
from ..learn.solvers.problem import check_problem
from ..learn.solvers.registry import learner_for
from ..simplify import simplify

__all__ = ["RationalFiles", "basis_values", "basis_and_slope", "rational_derivatives", "check_positive_weights", "rational_network",
           "rational_curve_network", "linear_rational", "homogeneous_fit", "LinearStage", "linear_stage",
           "check_weights_positive",
           "gauges", "standard_form", "fit_weights_and_parameters", "tensor_rows", "fit_rational_curve",
           "check_rational_options", "read_nurbs", "ROUNDS"]

#: Levenberg-Marquardt steps of stage 2 at most, unless ``iterations`` says otherwise (it stops
#: earlier when a step gains less than GAIN of the cost, or the distance is zero to rounding).
ROUNDS = 300
#: A step that lowers the squared distances by less than this fraction of them (the RMS distance by
#: less than half of it) ends stage 2.
GAIN = 1e-3
#: The Levenberg part of the damping (relative to the largest diagonal entry): it keeps the damped
#: system regular along directions the data leave free.
FLOOR = 1e-12
#: A point's own block is kept at least this fraction of the typical one (relative to the median).
POINT_FLOOR = 1e-8
#: Stage 2 does not run where the homogeneous fit is within this fraction of the points' extent of
#: every point (the points lie on a NURBS at their parameters).
EXACT = 1e-12


def basis_values(knots, degree, x, nu=0):
    """The ``nu``-th derivatives of every B-spline of ``(knots, degree)`` at ``x``: dense ``(len(x), n)``."""
    n = len(knots) - degree - 1
    x = np.asarray(x, dtype=float).ravel()
    if nu > degree:
        return np.zeros((x.size, n))
    if nu == 0:
        return BSpline.design_matrix(x, knots, degree).toarray()
    return BSpline(knots, np.eye(n), degree, extrapolate=True)(x, nu)


def basis_and_slope(knots, degree, x):
    """Dense ``(B, dB)``, each ``(len(x), n)``: the B-splines of ``(knots, degree)`` and their first derivatives.

    The Cox-de Boor recursion (NURBS Book, Algorithms A2.2 and A2.3)
    vectorized over the points: the ``degree + 1`` nonzero functions of each
    point's knot span, and the derivatives from the values of one degree
    less.  ``x`` must lie in the knots' range; the last span is closed.

    >>> knots = np.r_[0, 0, 0, 0.4, 1, 1, 1]
    >>> x = np.array([0.0, 0.3, 0.4, 1.0])
    >>> B, dB = basis_and_slope(knots, 2, x)
    >>> bool(np.allclose(B, basis_values(knots, 2, x)) and np.allclose(dB, basis_values(knots, 2, x, 1)))
    True
    """
    knots = np.asarray(knots, dtype=float)
    x = np.asarray(x, dtype=float).ravel()
    p, n = int(degree), len(knots) - int(degree) - 1
    span = np.clip(np.searchsorted(knots, x, side="right") - 1, p, n - 1)
    left = [None] + [x - knots[span + 1 - j] for j in range(1, p + 1)]
    right = [None] + [knots[span + j] - x for j in range(1, p + 1)]
    values, lower = [np.ones_like(x)], [np.ones_like(x)]
    for j in range(1, p + 1):
        lower = values
        saved, nxt = np.zeros_like(x), []
        for r in range(j):
            temp = lower[r] / (right[r + 1] + left[j - r])
            nxt.append(saved + right[r + 1] * temp)
            saved = left[j - r] * temp
        values = nxt + [saved]
    slopes = []
    for r in range(p + 1):  # function i = span - p + r, from the degree p - 1 values (functions span - p + 1 ..)
        i = span - p + r
        slope = np.zeros_like(x)
        if p > 0 and r > 0:
            gap = knots[i + p] - knots[i]
            slope += np.where(gap > 0, lower[r - 1] / np.where(gap > 0, gap, 1.0), 0.0)
        if p > 0 and r < p:
            gap = knots[i + p + 1] - knots[i + 1]
            slope -= np.where(gap > 0, lower[r] / np.where(gap > 0, gap, 1.0), 0.0)
        slopes.append(p * slope)
    B, dB = np.zeros((x.size, n)), np.zeros((x.size, n))
    rows, cols = np.arange(x.size)[:, None], span[:, None] - p + np.arange(p + 1)
    B[rows, cols], dB[rows, cols] = np.column_stack(values), np.column_stack(slopes)
    return B, dB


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


def tensor_rows(Bs, Bt):
    """``(n, M N)`` rows ``B_i(s_k) B_j(t_k)`` of scattered points (column ``i N + j``)."""
    return (Bs[:, :, None] * Bt[:, None, :]).reshape(len(Bs), -1)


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


def fit_weights_and_parameters(rows, X, u, w, N, point_weights, iterations, shape, degree):
    """Stage 2: ``(u, w, P, steps)`` from the homogeneous fit's ``w`` and ``N`` (None: from the polynomial fit).

    ``rows(u)`` gives the basis rows and their parameter derivatives;
    ``shape`` and ``degree`` are the net's.  Levenberg-Marquardt
    (:class:`_Orthogonal`) starts from the control points ``P = N / w``; where
    they already fit the points to :data:`EXACT` of their extent (the points
    lie on a NURBS at their parameters), it does not run.  ``iterations=0``
    holds the parameters (only the net and the weights move, and ``steps`` is 0).  The result is
    in the standard form of :func:`gauges` (:func:`standard_form`).
    """
    root = None if point_weights is None else np.sqrt(np.asarray(point_weights, dtype=float).ravel())
    hold = iterations is not None and int(iterations) == 0
    gauge = gauges(shape, degree)
    solver = _Orthogonal(rows, X, root, gauge[:1] if hold else gauge)
    z = np.log(w) - np.mean(np.log(w))  # the scale gauge (the first row of gauge)
    if N is None:  # weights 1: the polynomial least squares at the parameters
        B = rows(u)[0] * solver.root[:, None]
        P = np.linalg.lstsq(B, X * solver.root[:, None], rcond=None)[0]
    else:
        P = N / w[:, None]
    state = solver.state(u, z, P)
    if np.max(np.abs(state.e)) <= EXACT * solver.extent:
        u, z, P, steps = u, z, P, 0
    else:
        u, z, P, steps = solver.solve(state, ROUNDS if hold or iterations is None else int(iterations), hold)
    if hold:  # the parameters are the given ones: no orthogonal steps to report
        return u, np.exp(z - z.max()), P, 0
    u, z = standard_form(u, z, shape, degree)
    return u, np.exp(z - z.max()), P, steps


def standard_form(u, z, shape, degree):
    """``(u, z)`` moved along the reparameterization that :func:`gauges` fixes, so that its rows hold exactly.

    In a Bezier direction (``size = degree + 1``) the weights ``c^i w_i``
    at the parameters ``u' = u / (c (1 - u) + u)`` are the same shape; ``c``
    makes the end weights equal on average (the standard form of a conic).
    ``z`` are the log-weights, flat in C order; ``u`` is ``(n, len(shape))``.

    >>> u, z = standard_form(np.array([[0.0], [0.5], [1.0]]), np.log([1.0, 1.0, 4.0]), (3,), (2,))
    >>> np.exp(z - z[0]).round(6).tolist(), u[:, 0].round(6).tolist()
    ([1.0, 0.5, 1.0], [0.0, 0.666667, 1.0])
    """
    u, z = np.array(u, dtype=float), np.array(z, dtype=float).reshape(shape)
    for axis, (n, p) in enumerate(zip(shape, degree)):
        if n == p + 1 and n > 1:
            first = np.take(z, 0, axis=axis).mean()
            last = np.take(z, n - 1, axis=axis).mean()
            log_c = (first - last) / (n - 1)
            power = np.arange(n).reshape([-1 if a == axis else 1 for a in range(len(shape))])
            z = z + power * log_c
            c, x = np.exp(log_c), u[:, axis]
            u[:, axis] = np.clip(x / (c * (1 - x) + x), 0.0, 1.0)
    return u, z.ravel() - z.mean()


def gauges(shape, degree):
    """Rows ``G`` (over the log-weights, flat in C order) with ``G z = 0`` fixing what the data leave free.

    The first fixes the scale (``mean(z) = 0``).  A direction with a single
    knot span (``size = degree + 1``, a Bezier direction) has one more
    freedom when the parameters move: the Moebius reparameterization
    ``w_i -> c^i w_i`` gives the same shape.  Its row makes the end weights
    equal on average (``mean(z[0]) = mean(z[-1])`` along that direction, the
    standard form of a conic arc).  With more spans the reparameterization
    would move the knots, so there is no such freedom and no row.

    >>> gauges((3,), (2,)).round(3).tolist()
    [[0.333, 0.333, 0.333], [1.0, 0.0, -1.0]]
    """
    K = int(np.prod(shape))
    rows = [np.full(K, 1.0 / K)]
    for axis, (n, p) in enumerate(zip(shape, degree)):
        if n == p + 1 and n > 1:
            g = np.zeros(shape)
            first, last = [slice(None)] * len(shape), [slice(None)] * len(shape)
            first[axis], last[axis] = 0, n - 1
            g[tuple(first)], g[tuple(last)] = 1.0, -1.0
            rows.append(g.ravel() * (n / K))
    return np.array(rows)


class _State:
    """One point of the Levenberg-Marquardt path: the parameters, the net and what the steps need."""

    def __init__(self, u, z, P, rows, X, root, gauge):
        self.u, self.z, self.P = u, z, P
        self.B, self.dB = rows(u)
        self.w = np.exp(z)
        self.W = self.B @ self.w
        self.R = self.B * self.w / self.W[:, None]
        self.F = self.R @ P
        self.e = root[:, None] * (X - self.F)
        self.cost = float(np.sum(self.e ** 2) + np.sum((gauge @ z) ** 2))
        self._tangents = None

    def tangents(self):
        """``dS/du_m`` at the points: ``(n, d, m)`` (computed once)."""
        if self._tangents is None:
            self._tangents = self._slopes()
        return self._tangents

    def _slopes(self):
        return np.stack([((dB * self.w - self.R * (dB @ self.w)[:, None]) / self.W[:, None]) @ self.P
                         for dB in self.dB], axis=-1)


class _Orthogonal:
    """Stage 2: Levenberg-Marquardt on control points, log-weights and every point's parameters.

    The residual is the geometric one, ``x_k - S(u_k)``, with the analytic
    Jacobian: ``dS/dP_j = R_j`` (the same for every coordinate),
    ``dS/dz_j = R_j (P_j - S)`` and the surface's tangents for the
    parameters.  Each point's parameters enter only its own residual, so the
    normal equations are solved with the parameters eliminated point by point
    (the Schur complement, as in bundle adjustment): with ``E_k = T_k
    (T_k^T T_k)^-1 T_k^T`` (the damped projection onto point ``k``'s tangent
    plane) and ``Q_k = I - E_k`` the reduced system is ``sum_k J_k^T Q_k J_k``
    over the net alone, one dense system of the size of the net per step
    whatever the number of points, built from the ``(n, d, d)`` blocks
    ``Q_k`` and the Kronecker structure of ``dS/dP`` (no ``n x K d``
    Jacobian is formed).  Parameters are clipped to [0, 1]; the rows
    :func:`gauges` fix the weights' scale and, in a Bezier direction, the
    reparameterization.  It stops when a step lowers the squared distances by
    less than :data:`GAIN` of them, at :data:`ROUNDS` steps, or when they are
    zero to rounding.
    """

    def __init__(self, rows, X, root, gauge):
        self.rows, self.X, self.gauge = rows, X, gauge
        self.root = np.ones(len(X)) if root is None else root
        self.extent = max(float(np.max(np.ptp(X, axis=0))), 1e-300)

    def state(self, u, z, P):
        return _State(u, z, P, self.rows, self.X, self.root, self.gauge)

    def solve(self, state, limit, hold=False):
        """``(u, z, P, steps)`` from ``state``; ``hold``: the parameters stay where they are."""
        lam, steps = 1e-3, 0
        scale = max(float(np.sum(self.root[:, None] ** 2 * self.X ** 2)), 1e-300)
        # the points that start at an end of [0, 1] (a grid's rim, a curve's end points) stay there:
        # the data's rim is the patch's, or a larger patch of the same shape would fit them as well
        rim = np.ones(state.u.shape, dtype=bool) if hold else (state.u <= 0.0) | (state.u >= 1.0)
        held = rim
        for _ in progress(range(limit), total=limit, desc="rational: orthogonal distance"):
            if state.cost <= 1e-28 * scale:
                break
            u = state.u
            # parameters at an end of [0, 1] that the last step pushed outwards are held from the start,
            # and released where the descent direction points back into [0, 1]
            g = np.einsum("ndm,nd->nm", state.tangents(), state.e)
            held = rim | (held & (((u <= 0.0) & (g <= 0)) | ((u >= 1.0) & (g >= 0))))
            step = self._step(state, lam, held if np.any(held) else None)
            out = ~held & (((u <= 0.0) & (step[0] < 0)) | ((u >= 1.0) & (step[0] > 0)))
            if np.any(out):  # held at an end of [0, 1]: the step without them
                held = held | out
                step = self._step(state, lam, held)
            moved = u + step[0]
            trial = self.state(np.clip(moved, 0.0, 1.0), state.z + step[1], state.P + step[2])
            if trial.cost < state.cost:
                gain = (state.cost - trial.cost) / state.cost
                state, lam, steps = trial, lam / 3, steps + 1
                held = held | (moved < 0.0) | (moved > 1.0)  # clipped: held until they point back in
                if gain < GAIN:
                    break
            else:
                lam *= 4
                if lam > 1e12:
                    break
        return state.u, state.z, state.P, steps

    def _step(self, state, lam, frozen=None):
        """``(du (n, m), dz (K,), dP (K, d))``: one damped Gauss-Newton step, the parameters eliminated.

        It is solved in homogeneous coordinates ``(N_j, w_j) = (w_j P_j,
        w_j)``, where a point's row of the Jacobian is a Kronecker product,
        ``J_k = b_k^T (x) M_k`` with ``b_k = B_k / W_k`` and ``M_k = [I,
        -S_k]``: the reduced system is ``sum_k (b_k b_k^T) (x) (M_k^T Q_k
        M_k)``, one product of the ``(n, K)`` rows with ``(n, K (d + 1)^2)``
        blocks.  The step goes back to ``(P, log w)`` (``dz = dw / w``, ``dP
        = (dN - P dw) / w``), so the weights stay positive.
        """
        R, P, F, e, z, w = state.R, state.P, state.F, state.e, state.z, state.w
        n, K = R.shape
        d = P.shape[1]
        r = self.root
        T = r[:, None, None] * state.tangents()                                 # (n, d, m)
        m = T.shape[-1]
        if frozen is not None:
            T = np.where(frozen[:, None, :], 0.0, T)
        D = np.einsum("nca,ncb->nab", T, T)                                     # T^T T: (n, m, m)
        # a point where S_s or S_t vanishes (a pole, a collapsed edge) leaves its parameter free: the
        # floor is relative to the typical block, so that its step stays small instead of blowing up
        typical = float(np.mean(np.trace(D, axis1=1, axis2=2))) / m + 1e-300
        D = D + lam * D * np.eye(m) + (POINT_FLOOR * typical) * np.eye(m)
        if frozen is not None:
            D = D + frozen[:, :, None] * np.eye(m)  # a frozen parameter's block: 1, and no coupling
        Dinv = _small_inverse(D)
        TD = sum(T[:, :, b, None] * Dinv[:, None, b, :] for b in range(m))     # (n, d, m)
        Q = np.eye(d) - sum(TD[:, :, a, None] * T[:, None, :, a] for a in range(m))  # (n, d, d)
        QF, Qe = np.sum(Q * F[:, None, :], axis=-1), np.sum(Q * e[:, None, :], axis=-1)
        h = d + 1
        C = np.empty((n, h, h))                                                 # M_k^T Q_k M_k
        C[:, :d, :d], C[:, :d, d], C[:, d, :d] = Q, -QF, -QF
        C[:, d, d] = np.sum(F * QF, axis=1)
        b = (r / state.W)[:, None] * state.B
        S = (b.T @ (b[:, :, None] * C.reshape(n, 1, h * h)).reshape(n, -1)).reshape(K, K, h, h)
        # Marquardt's damping on the diagonal in (P, log w), moved to (N, w): a block per control point
        inv = np.zeros((K, h, h))                                              # d(P_j, z_j) / d(N_j, w_j)
        inv[:, :d, :d] = np.eye(d) / w[:, None, None]
        inv[:, :d, d], inv[:, d, d] = -P / w[:, None], 1.0 / w
        lift = np.linalg.inv(inv)
        own = S[np.arange(K), np.arange(K)]                                    # (K, h, h) diagonal blocks
        diag = np.einsum("jab,jac,jcb->jb", lift, own, lift)
        diag[:, d] += np.sum(self.gauge ** 2, axis=0)
        damp = lam * (diag + FLOOR * max(diag.max(), 1e-300))
        S[np.arange(K), np.arange(K)] += np.einsum("jab,jb,jbc->jac", inv.transpose(0, 2, 1), damp, inv)
        S = S.transpose(0, 2, 1, 3).reshape(K * h, K * h)
        rhs = (b.T @ np.c_[Qe, -np.sum(F * Qe, axis=1)]).ravel()
        wi = np.arange(K) * h + d                                              # the weights' rows
        G = self.gauge / w                                                     # the gauge rows on dw: G dz
        S[np.ix_(wi, wi)] += G.T @ G
        rhs[wi] -= G.T @ (self.gauge @ z)
        try:
            dg = scipy.linalg.cho_solve(scipy.linalg.cho_factor(S), rhs)
        except np.linalg.LinAlgError:  # a direction the damping does not hold: the least-norm step
            dg = np.linalg.lstsq(S, rhs, rcond=None)[0]
        dg = dg.reshape(K, h)
        dN, dw = dg[:, :d], dg[:, d]
        dz, dP = dw / w, (dN - P * dw[:, None]) / w[:, None]                  # back to (P, log w)
        moved = (state.B @ dN - F * (state.B @ dw)[:, None]) / state.W[:, None]
        du = np.sum(Dinv * np.sum(T * (e - r[:, None] * moved)[:, :, None], axis=1)[:, None, :], axis=-1)
        return du, dz, dP


def _small_inverse(D):
    """The inverses of ``(n, m, m)`` blocks, ``m <= 2`` in closed form."""
    if D.shape[-1] == 1:
        return 1.0 / D
    if D.shape[-1] == 2:
        a, b, c, e = D[:, 0, 0], D[:, 0, 1], D[:, 1, 0], D[:, 1, 1]
        det = a * e - b * c
        return np.stack([np.stack([e, -b], -1), np.stack([-c, a], -1)], -2) / det[:, None, None]
    return np.linalg.inv(D)


def fit_rational_curve(X, s, U, degree, weights=None, iterations=None):
    """``(P (M, d), w (M,), final parameters, steps)`` of a rational curve fit to ``X`` at ``s``."""
    M = len(U) - degree - 1
    family = bases.BSpline(M, degree=degree, knots=np.asarray(U), domain=(0.0, 1.0))
    family.check_coverage(s)
    design = family.design_matrix(s), np.ones((len(s), 1))
    w, N = linear_stage((M,), X.shape[1])(design, X, weights)
    w = check_weights_positive(w, (M,))

    def rows(u):
        B, dB = basis_and_slope(U, degree, u[:, 0])
        return B, [dB]

    u, w, P, steps = fit_weights_and_parameters(rows, X, s[:, None], w, N, weights, iterations,
                                                 (M,), (degree,))
    return P, w, u[:, 0], steps
