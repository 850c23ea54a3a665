"""The weight of a tensor-product penalty by generalized cross-validation (or REML).

For normal equations ``G c = h`` (``G = A^T W A``) and a penalty matrix ``P``,
the penalized coefficients are ``c(lam) = (G + lam P)^-1 h`` and the GCV score
(Craven & Wahba 1979), as in :mod:`funcnets.learn.smoothing`, is ::

    GCV(lam) = n * RSS(lam) / (n - edf(lam))^2,    edf = trace((G + lam P)^-1 G)

Every trial weight is cheap after one generalized symmetric eigenproblem
(the Demmler-Reinsch basis): with ``B = G + s P`` (positive definite as soon as
the data determine the penalty's null space, even where ``G`` alone is
singular: holes, fewer points than coefficients), ``V^T B V = I`` and
``V^T (s P) V = diag(mu)``, ``0 <= mu <= 1``, so for ``lam = L s`` ::

    edf = sum (1 - mu) / (1 + (L - 1) mu),   c = V diag(1 / (1 + (L - 1) mu)) V^T h

The same eigenvalues give the restricted (marginal) likelihood of the
Gaussian model whose prior on the coefficients has precision ``lam P / sigma^2``
(Wood 2011), ``criterion="reml"``: with ``sigma^2`` profiled out, ``r`` the
rank of ``P`` and ``K - r`` its null space, for every data column ::

    REML(lam) = (n - K + r) log(RSS + lam c^T P c) + log|G + lam P| - log|lam P|_+
              = (n - K + r) log(RSS + lam c^T P c) + sum log(1 + (L - 1) mu) - r log L + const

GCV is the default: it estimates the prediction error, and on smooth
surfaces, whose roughness is far below that of the prior's sample paths, REML
smooths too little (Wahba 1985; docs/smoothing.md has the figures).

The score is minimized over :data:`LAMBDA_GRID`
(relative to ``s = trace(G) / trace(P)``; extended upwards while its top
weight is the best), then refined by a bounded scalar search in ``log L``
between the grid neighbours of the best point.  Ties --
exact data in the penalty's null space score 0 at every weight -- go to the
largest weight, whose system is the best conditioned.  Linear
equality constraints are eliminated first (the search runs in their null
space).  Up to :data:`BANDED_ABOVE` unknowns the eigenproblem is dense; above
it (without constraints) each trial weight costs one banded Cholesky
factorization and the band of its inverse (:mod:`funcnets.learn.smoothing._selected_inverse`:
``edf = trace((G + lam P)^-1 G)`` needs only the inverse's entries inside
``G``'s band), so the search starts near the minimum -- on gridded data where a
Kronecker surrogate of the curve puts it (:mod:`funcnets.learn.smoothing._kronecker`),
else at the best of a coarser grid -- and refines the exact curve from there.
With constraints, and for REML, the search is
dense, for up to :data:`DENSE_LIMIT` unknowns.

Examples
--------
>>> import numpy as np
>>> from scipy.interpolate import BSpline
>>> from funcnets.learn.tensor import tensor_normal_equations
>>> knots = np.r_[0, 0, 0, np.linspace(0, 1, 9), 1, 1, 1]   # cubic, 11 functions
>>> rng = np.random.default_rng(0)
>>> u, v = rng.random(500), rng.random(500)
>>> z = np.sin(3 * u) * np.cos(2 * v) + 0.05 * rng.standard_normal(500)
>>> normal = tensor_normal_equations(BSpline.design_matrix(u, knots, 3), BSpline.design_matrix(v, knots, 3), z)
>>> D = np.diff(np.eye(11), 2, axis=0)
>>> P = np.kron(D.T @ D, np.eye(11)) + np.kron(np.eye(11), D.T @ D)
>>> weight, info = choose_weight(normal, P)
>>> bool(weight > 0), bool(2 < info["edf"] < 121)
(True, True)
"""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.optimize import minimize_scalar

from ..._blas import cores, one_thread
from ..._progress import counter
from ...errors import FitError, ParameterError, SingularSystemError
from .._null_space import check_constraints, dense, normal_rss, null_space, reduce_penalized
from ._kronecker import locate, refine_near
from ._selected_inverse import bandwidth, inverse_band, trace_of_product, upper_band
from ._solve import check_penalty_matrix, gcv_score, reported_gcv

__all__ = ["choose_weight", "choose_roughness", "choose_penalty", "score_tolerance", "weight_scale",
           "NormalEquations", "CRITERIA", "DENSE_LIMIT", "BANDED_ABOVE", "LAMBDA_GRID"]

#: Trial weights, relative to trace(G) / trace(P).
LAMBDA_GRID = np.logspace(-12, 4, 81)

#: Most unknowns (after eliminating constraints) of the dense search: constraints and REML.
DENSE_LIMIT = 4000

#: Unknowns above which GCV without constraints runs on banded factorizations.
BANDED_ABOVE = 2000


#: The criteria :func:`choose_weight` minimizes.
CRITERIA = ("gcv", "reml")


@dataclass(frozen=True)
class NormalEquations:
    """Summed normal equations, all that :func:`choose_weight` reads of a problem.

    ``G = A^T W A`` (dense or sparse, ``(K, K)``), ``h = A^T W b`` (``(K, d)``),
    ``bb = diag(b^T W b)`` (``(d,)``) and ``n_data``, the number of rows with a
    positive weight (GCV's ``n``).  A tensor block's
    :class:`~funcnets.learn.tensor.TensorNormal` has the same fields, so
    the general learner and the tensor learner search their weights with the
    same code.
    """

    G: object
    h: np.ndarray
    bb: np.ndarray
    n_data: int


def choose_weight(normal, P, constraints=None, grid=LAMBDA_GRID, criterion="gcv"):
    """``(weight, info)`` minimizing GCV (or REML) for the summed normal equations ``normal``.

    The search of :func:`choose_roughness` with one candidate penalty: the
    general learner (``solve_lstsq``, ``solve_normal``) and the tensor learner
    choose the same weight on the same problem.

    Parameters
    ----------
    normal : NormalEquations or funcnets.learn.tensor.TensorNormal
    P : array_like or sparse, shape (K, K)
        Symmetric positive semidefinite penalty, natural order.
    constraints : (K, k), optional
        Equality constraints, eliminated before the search.
    grid : array_like
        Trial weights relative to ``trace(G) / trace(P)``.
    criterion : {"gcv", "reml"}
        Generalized cross-validation, or the restricted likelihood (module
        docstring).

    Returns
    -------
    weight : float
    info : dict
        ``weight``, ``edf``, ``gcv`` (the GCV score at the weight, whatever
        the criterion), ``criterion``, the searched curve ``weights``,
        ``scores`` (of the criterion; NaN where ``n - edf <= 0.5``), and
        ``reml`` with ``criterion="reml"``.
    """
    _, _, weight, info = _choose(normal, {None: P}, constraints, grid, None, criterion, "choose_weight")
    del info["roughness"], info["roughness_gcv"]
    return weight, info


def choose_roughness(normal, candidates, constraints=None, grid=LAMBDA_GRID, solve=None, criterion="gcv"):
    """``(name, P, weight, info)``: the candidate penalty with the lowest GCV score at its best weight.

    GCV estimates the prediction error of any linear smoother, so the scores of
    different penalties, each at the weight its own search picks (by
    ``criterion``), compare directly: this is the choice of ``roughness="auto"``
    (:mod:`funcnets.learn.smoothing._penalty`).  A candidate whose null space the data
    do not determine (a :class:`~funcnets.errors.SingularSystemError`) drops
    out.  Scores closer than rounding at the scale of the data
    (:func:`score_tolerance`) are equal, and equal scores go to the earlier
    candidate: exact data in every null space score about 0 with all of them.
    One candidate is :func:`choose_weight`.

    Parameters
    ----------
    normal : NormalEquations or funcnets.learn.tensor.TensorNormal
    candidates : dict
        ``{name: (K, K) penalty}`` in order of preference.
    constraints, grid, criterion
        As for :func:`choose_weight`.
    solve : callable, optional
        ``solve(P, weight, info) -> info``: the candidate's solve at its weight,
        which may move the weight (and return the information at the weight
        it used) or raise SingularSystemError (the candidate drops out).  The
        tensor solver passes one, so that the energies compete with the fits
        they can actually give.

    Returns
    -------
    name, P, weight
        The chosen candidate and its weight.
    info : dict
        Its information (:func:`choose_weight`'s, or ``solve``'s), plus
        ``roughness`` (the name) and ``roughness_gcv``: ``{name: GCV score}`` of
        every candidate (None where it dropped out).

    Raises
    ------
    ParameterError
        If ``candidates`` is not a non-empty dict.
    SingularSystemError
        If every candidate drops out (the first one's error).

    Examples
    --------
    Noisy samples of a smooth surface prefer the third-order energy:

    >>> import numpy as np
    >>> from funcnets.bases import BSpline
    >>> from funcnets.learn.smoothing import tensor_penalties, AUTO_ORDERS
    >>> from funcnets.learn.tensor import tensor_normal_equations
    >>> f = BSpline(10, domain=(0, 1))
    >>> rng = np.random.default_rng(0)
    >>> u, v = rng.random((2, 800))
    >>> z = np.sin(3 * u) * np.cos(2 * v) + 0.05 * rng.standard_normal(800)
    >>> normal = tensor_normal_equations(f.design_matrix(u), f.design_matrix(v), z)
    >>> name, P, weight, info = choose_roughness(normal, tensor_penalties(f, f, AUTO_ORDERS))
    >>> name, sorted(info["roughness_gcv"])
    ('thin-plate-3', ['thin-plate', 'thin-plate-3'])
    """
    if not isinstance(candidates, dict) or not candidates:
        raise ParameterError(
            "choose_roughness needs at least one candidate penalty, as a dict {name: matrix}. "
            f"Got {type(candidates).__name__} {candidates!r:.60} instead.")
    return _choose(normal, candidates, constraints, grid, solve, criterion, "choose_roughness")


def _choose(normal, candidates, constraints, grid, solve, criterion, caller):
    """The one search of :func:`choose_roughness` (``caller`` names the entry point in errors)."""
    if criterion not in CRITERIA:
        raise ParameterError(
            f"The 'criterion' parameter of {caller} must be 'gcv' or 'reml'. Got {criterion!r} instead.")
    tol = score_tolerance(normal)
    best, scores, errors = None, {}, []
    for P in candidates.values():
        check_penalty_matrix(P, normal.G.shape[0])
    for (name, P), result in zip(candidates.items(), _searches(normal, candidates, constraints, grid, solve,
                                                               criterion)):
        if isinstance(result, SingularSystemError):
            scores[name] = None
            errors.append(result)
            continue
        info = result[1]
        scores[name] = info["gcv"]
        if best is None or _beats(info["gcv"], best[3]["gcv"], tol):
            best = (name, P, float(info["weight"]), info)
    if best is None:
        raise errors[0]
    best[3].update(roughness=best[0], roughness_gcv=scores)
    return best


#: Unknowns from which the candidates' weight searches run side by side, one thread each.
PARALLEL_UNKNOWNS = 400


def _searches(normal, candidates, constraints, grid, solve, criterion):
    """Each candidate's weight search (:func:`_search`, then ``solve``): ``(weight, info)``, or the
    SingularSystemError that drops it out.

    ``info`` is as ``solve(P, weight, info)`` returns it where ``solve`` is
    given.  With several candidates, at least :data:`PARALLEL_UNKNOWNS`
    unknowns and more than one core, the searches and their solves run in
    threads, one a candidate (LAPACK and the compiled band of the inverse
    release the GIL), with BLAS on one thread each; every search is what it
    would be alone, so the choice is the serial one.
    """
    def search(P):
        try:
            weight, info = _search(normal, P, constraints, grid, criterion)
            return weight, (info if solve is None else solve(P, weight, info))
        except SingularSystemError as err:
            return err

    penalties = list(candidates.values())
    if len(penalties) < 2 or normal.G.shape[0] < PARALLEL_UNKNOWNS or cores() < 2:
        return map(search, penalties)  # lazily: each candidate's search after the last one's choice
    with one_thread(), ThreadPoolExecutor(min(len(penalties), cores())) as pool:
        return list(pool.map(search, penalties))


def _search(normal, P, constraints, grid, criterion):
    """``(weight, info)`` of one penalty (:func:`choose_weight`'s result): the back-end's curve
    (banded, or the dense spectrum), searched."""
    grid = np.asarray(grid, dtype=float)
    spectrum = _banded(normal, P, criterion) if constraints is None else None
    if spectrum is None:
        spectrum = _spectrum(normal, P, constraints)
        grid, scores = _searched(spectrum, grid, criterion)
        L = _minimize(lambda x: spectrum.score(x, criterion), grid, scores, spectrum.exact(grid[-1]))
    else:
        with one_thread(), counter("GCV weight (factorizations)") as tick:
            spectrum.tick = tick
            grid, scores, L = _banded_search(spectrum, grid, P)
    s, (gcv, edf) = spectrum.s, spectrum.gcv(L)
    extra = normal.G.shape[0] - spectrum.K  # the rank of the constraints (0: none)
    info = {"weight": float(L * s), "edf": float(edf[0]), "gcv": reported_gcv(gcv),
            "criterion": criterion, "weights": grid * s, "scores": scores, "constraints": int(extra)}
    if criterion == "reml":
        info["reml"] = float(spectrum.score(L, "reml")[0])
    return float(L * s), info


def weight_scale(G, P):
    """``s = trace(G) / trace(P)`` (dense or sparse), the unit of the trial weights (:data:`LAMBDA_GRID`):
    at weight ``s`` the penalty weighs about as much as the data.

    >>> float(weight_scale(np.eye(3) * 4.0, np.diag([0.0, 1.0, 1.0])))
    6.0
    """
    return G.diagonal().sum() / max(P.diagonal().sum(), np.finfo(float).tiny)


def score_tolerance(normal):
    """GCV scores closer than this are equal: 1e-13 of the data's mean square, about rounding.

    The scores come from ``z^T z`` less the fitted part, so their rounding is
    a few hundred units in the last place of the (centred) data's mean square.

    >>> from types import SimpleNamespace
    >>> score_tolerance(SimpleNamespace(bb=[4.0, 0.0], n_data=2))
    2e-13
    """
    bb = float(np.sum(np.asarray(normal.bb, dtype=float)))
    return 1e-13 * max(bb, 0.0) / max(int(normal.n_data), 1)


def _beats(score, best, tol):
    """Whether a GCV score is lower than the best one beyond rounding (None: undefined, never)."""
    if score is None or not np.isfinite(score):
        return False
    if best is None or not np.isfinite(best):
        return True
    return score < best - tol and score < best * (1 - 1e-8)


def _searched(spectrum, grid, criterion, decades=4, most=6):
    """The trial weights and their scores: ``grid``, extended upwards while the best is its last.

    A penalty whose trace is large against its effect on the fit (a higher
    order energy) may want more than the grid's top weight; the grid grows by
    ``decades`` at a time (at most ``most`` times) until the score turns up or
    the penalized directions are all flattened (edf at the null space's size).
    """
    scores = spectrum.score(grid, criterion)
    if not np.any(np.isfinite(scores)):
        rank = getattr(spectrum, "rank", None)
        floor = (f" Even the heaviest weight keeps the penalty's null space, {spectrum.K - rank} "
                 "degrees of freedom (a plane: 3, a quadratic: 6), so more data than that are "
                 "needed; or pass a fixed weight.") if rank is not None else " Add data or use fewer control points."
        raise SingularSystemError(
            f"{criterion.upper()} is undefined for every trial weight: {int(spectrum.n)} data leave "
            f"no residual degrees of freedom for {spectrum.K} coefficients.{floor}")
    if spectrum.exact(grid[-1]):
        return grid, scores
    ratio = grid[-1] / grid[-2]
    for _ in range(most):
        if np.nanargmin(scores) < len(grid) - 1 or spectrum.flattened(grid[-2], grid[-1]):
            break
        more = grid[-1] * ratio ** np.arange(1, int(round(decades * np.log(10) / np.log(ratio))) + 1)
        grid, scores = np.r_[grid, more], np.r_[scores, spectrum.score(more, criterion)]
    return grid, scores


#: Scores within this relative distance of the minimum count as equal: on a flat tail (data
#: near the penalty's null space, GCV falling by 1e-10 per decade of weight) the smallest such
#: weight is taken, since a larger one changes the fit by nothing but worsens the system.
FLAT_SCORE = 1e-8


def _banded_search(curve, grid, P):
    """``(grid, scores, L)`` of the banded search: the exact curve's minimum near a first guess.

    Every trial weight is a factorization, so the search looks where the
    minimum is: on gridded data where the Kronecker surrogate's minimum is
    (:func:`~funcnets.learn.smoothing._kronecker.locate`), else at the best
    point of every fourth weight of ``grid`` (extended upwards as
    :func:`_searched` does); from there the exact curve's minimum by
    successive parabolic interpolation
    (:func:`~funcnets.learn.smoothing._kronecker.refine_near`, the weight to
    about 2e-4).  Exact data, flat tails and a start without a bracket are
    settled by :func:`_minimize` on the grid.  ``grid, scores``: the weights
    evaluated, ascending, and their scores.
    """
    def on_the_grid():
        searched, scores = _searched(curve, grid[::4], "gcv")  # every trial weight is a factorization
        return searched, scores, _minimize(lambda x: curve.gcv(x)[0], searched, scores,
                                           curve.exact(searched[-1]), curve.xatol)

    start, model = locate(curve, grid, P) or (None, None)  # found: Gs, Gt and every G + lam P are definite
    if start is None and np.isnan(curve._at(1.0)[0]):
        raise _undetermined_null_space(curve.K)
    if start is None:
        searched, scores = _searched(curve, grid[::4], "gcv")
        low = np.nanmin(scores)
        flat = np.flatnonzero(scores <= low + FLAT_SCORE * abs(low))
        if curve.exact(searched[-1]) or len(flat) > 1 or int(np.nanargmin(scores)) in (0, len(searched) - 1):
            return on_the_grid()  # (its points are cached)
        start = float(np.log(searched[int(np.nanargmin(scores))]))
    found = refine_near(lambda x: curve.gcv(np.exp(x))[0][0], start, model=model)
    if found is None:
        return on_the_grid()
    weights = np.array(sorted(curve.evaluated()))
    return weights, curve.gcv(weights)[0], float(np.exp(found[0]))


def _minimize(score, grid, scores, exact, xatol=1e-3):
    """The relative weight ``L`` minimizing ``score``: best grid point, refined between its neighbours.

    ``exact`` (the data lie in the penalty's null space: no residual at any
    weight) goes to the largest weight, where the penalty fixes every
    direction the data leave free.  Otherwise, of the weights whose scores
    are equal to the best within :data:`FLAT_SCORE`, the smallest is taken.
    """
    if exact:
        return float(grid[-1])
    low = np.nanmin(scores)
    best = int(np.flatnonzero(scores <= low + 1e-9 * abs(low))[-1])
    lo, hi = np.log(grid[max(best - 1, 0)]), np.log(grid[min(best + 1, len(grid) - 1)])
    L, value = float(grid[best]), float(scores[best])
    if hi > lo:
        worst = np.nanmax(scores) + abs(np.nanmax(scores)) + 1.0  # finite: Brent's steps stay finite
        res = minimize_scalar(lambda x: np.nan_to_num(score(np.exp(x))[0], nan=worst),
                              bounds=(lo, hi), method="bounded", options={"xatol": xatol})
        if res.fun < scores[best]:
            L, value = float(np.exp(res.x)), float(res.fun)
    flat = np.flatnonzero(scores <= value + FLAT_SCORE * abs(value))
    if len(flat) and grid[flat[0]] < L:
        L = float(grid[flat[0]])
    return L


class _Curve:
    """What the back-ends of the search share: GCV from ``(rss, edf)``, the test for exact data."""

    def gcv(self, L):
        """``(GCV score, edf)`` at the relative weights ``L``."""
        rss, edf = self._rss_edf(L)
        return gcv_score(self.n, rss, edf), edf

    def score(self, L, criterion):
        return self.gcv(L)[0] if criterion == "gcv" else self.reml(L)

    def exact(self, L):
        """Whether the data lie in the penalty's null space (no residual even at weight ``L``)."""
        return bool(self.rss(L)[0] <= 1e-20 * max(float(np.sum(self.bb)), 1e-300))


class _Spectrum(_Curve):
    """The Demmler-Reinsch spectrum of ``(s P, G + s P)`` and the curves it gives."""

    xatol = 1e-3  # of the refinement in log L

    def __init__(self, mu, u, bb, n, s):
        self.mu, self.u, self.bb, self.n, self.s = mu, u, bb, float(n), s
        self.u2 = np.sum(u**2, axis=1)
        self.rank = int(np.sum(mu > 1e-9))
        self.K = len(mu)

    def flattened(self, below, L):
        """Whether every penalized direction is flattened at ``L`` (edf at the null space's size)."""
        return bool(self.gcv(L)[1][0] < self.K - self.rank + 1e-3)

    def _den(self, L):
        return 1.0 + (np.atleast_1d(np.asarray(L, dtype=float))[:, None] - 1.0) * self.mu[None, :]

    def rss(self, L):
        """The residual sum of squares (all columns) at the relative weights ``L``."""
        den = self._den(L)
        return np.maximum(np.sum(self.bb) - 2 * (self.u2 / den).sum(1)
                          + (self.u2 * (1.0 - self.mu) / den**2).sum(1), 0.0)

    def _rss_edf(self, L):
        return self.rss(L), np.sum((1.0 - self.mu) / self._den(L), axis=1)

    def reml(self, L):
        """The restricted likelihood score (module docstring) at the relative weights ``L``."""
        den, dof = self._den(L), self.n - (len(self.mu) - self.rank)
        fit = self.bb[None, :] - np.einsum("kd,lk->ld", self.u**2, 1.0 / den)  # RSS + penalty, per column
        fit = np.maximum(fit, 1e-300)
        logdet = np.sum(np.log(den), axis=1) - self.rank * np.log(np.atleast_1d(L))
        with np.errstate(invalid="ignore"):
            return np.where(dof > 0.5, dof * np.sum(np.log(fit), axis=1) + self.u.shape[1] * logdet, np.nan)


class _BandedCurve(_Curve):
    """GCV of ``G + L s P`` from one banded factorization per trial weight (cached)."""

    xatol = 1e-2  # a weight to 1 %: the curve is flat at its minimum, and each point costs

    def __init__(self, G, P, h, bb, n, s, shape=None):
        b = max(bandwidth(G), bandwidth(P))
        self.G, self.h, self.bb, self.n, self.s = G, np.asarray(h, dtype=float), bb, float(n), s
        # Fortran order: LAPACK's and the compiled band of the inverse's, so nothing is copied per weight
        self.Gb, self.Pb = np.asfortranarray(upper_band(G, b)), np.asfortranarray(upper_band(s * P, b))
        self.K, self.shape = G.shape[0], shape  # shape: (M, N) of a tensor block, or None
        self._points = {}
        self.tick = lambda: None  # called once per factorization (a progress bar's step)

    def evaluated(self):
        """The relative weights factorized so far."""
        return list(self._points)

    def _at(self, L):
        """``(rss summed over the columns, edf)`` at the relative weight ``L``; NaN if not definite."""
        key = float(L)
        if key not in self._points:
            self.tick()
            try:
                U = sla.cholesky_banded(self.Gb + key * self.Pb, overwrite_ab=True, check_finite=False)
            except (np.linalg.LinAlgError, ValueError):
                self._points[key] = (np.nan, np.nan)
                return self._points[key]
            c = sla.cho_solve_banded((U, False), self.h, check_finite=False)
            rss = np.sum(normal_rss(self.G, self.h, self.bb, c))
            self._points[key] = (max(float(rss), 0.0), trace_of_product(inverse_band(U), self.Gb))
        return self._points[key]

    def rss(self, L):
        return self._rss_edf(L)[0]

    def _rss_edf(self, L):
        return tuple(np.array(v) for v in zip(*(self._at(x) for x in np.atleast_1d(L))))

    def flattened(self, below, L):
        """Whether raising the weight from ``below`` to ``L`` no longer changes the edf."""
        return bool(abs(self.gcv(below)[1][0] - self.gcv(L)[1][0]) < 1e-3)


def _banded(normal, P, criterion):
    """The banded GCV curve of a large unconstrained problem, or None (the dense spectrum)."""
    K = normal.G.shape[0]
    if K <= BANDED_ABOVE:
        return None
    if criterion != "gcv":
        if K <= DENSE_LIMIT:
            return None
        raise FitError(
            f"Choosing the smoothing weight by {criterion.upper()} is limited to {DENSE_LIMIT} "
            f"coefficients; this fit has {K}. Use criterion 'gcv', pass a fixed weight, or use "
            "fewer control points.")
    G, P = sp.csr_array(normal.G), sp.csr_array(P, dtype=float)
    s = weight_scale(G, P)
    return _BandedCurve(G, P, normal.h, np.asarray(normal.bb, dtype=float).ravel(), normal.n_data, s,
                        getattr(normal, "shape", None))


def _undetermined_null_space(K):
    return SingularSystemError(
        f"The data do not determine the null space of the penalty ({K} coefficients): no "
        "smoothing weight makes the system definite. For the thin-plate energy the data must "
        "fix a plane (at least three points not on a line), for the third-order energy a "
        "quadratic (six points not on a conic). Add data or constraints.")


def _spectrum(normal, P, constraints):
    m = 0 if constraints is None else np.shape(constraints[0])[0]
    K = normal.G.shape[0] - m  # at least this many are left free: checked before densifying
    if K <= DENSE_LIMIT:
        G, h, bb, P = _reduced(normal, P, constraints)
        K = G.shape[0]
    if K > DENSE_LIMIT:
        raise FitError(
            f"Choosing the smoothing weight with equality constraints is limited to {DENSE_LIMIT} "
            f"coefficients; this fit has {K} after eliminating them. Pass a fixed weight "
            "(smoothing=VALUE), or use fewer control points."
        )
    s = weight_scale(G, P)
    try:
        mu, V = sla.eigh(s * P, G + s * P, driver="gvd", check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        raise _undetermined_null_space(K) from None
    return _Spectrum(np.clip(mu, 0.0, 1.0), V.T @ h, bb, normal.n_data, s)


def _reduced(normal, P, constraints):
    """Dense ``(G, h, bb, P)`` of the problem, in the null space of the constraints if any."""
    G, P = dense(normal.G), dense(P)
    h, bb = normal.h, np.asarray(normal.bb, dtype=float).ravel()
    if constraints is None:
        return G, h, bb, P
    # the learner's one reduction: dependent constraints count once, inconsistent ones are refused
    c0, Z, _ = null_space(*check_constraints(constraints, *h.shape), *h.shape)
    return reduce_penalized(G, h, bb, P, c0, Z)[:4]


def choose_penalty(G, h, bb, P, n, grid=LAMBDA_GRID):
    """Return ``(lam, gcv)`` minimizing GCV, searched over ``grid * trace(G) / trace(P)`` and refined.

    The search of :func:`choose_weight`, for normal equations given as arrays
    (``n``: the number of data, rows of positive weight).  Raises
    :class:`~funcnets.errors.SingularSystemError` when no weight makes the
    penalized system definite or GCV is undefined everywhere.

    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> A = np.vander(np.linspace(0, 1, 50), 6, increasing=True)
    >>> b = np.sin(3 * np.linspace(0, 1, 50))[:, None] + 0.01 * rng.standard_normal((50, 1))
    >>> P = np.diag([0, 0, 1.0, 1, 1, 1])
    >>> lam, score = choose_penalty(A.T @ A, A.T @ b, (b * b).sum(0), P, 50)
    >>> lam > 0 and score > 0
    True
    """
    lam, info = choose_weight(NormalEquations(np.asarray(G, dtype=float), np.asarray(h, dtype=float),
                                              np.asarray(bb, dtype=float), int(n)), P, grid=grid)
    return lam, info["gcv"]
