"""A gridded surface to a tolerance: FITPACK's grid rule, on one separable solve a round.

:func:`funcnets.surface.tolerance.refine` runs its rounds on a grid with the
two pieces here:

:class:`GridRounds`
    The least-squares surface of given knots on the grid, by the tensor
    path's one separable solve (:func:`~funcnets.learn.tensor._grid.solve_grid`
    on one :class:`~funcnets.learn.tensor.GridFactor` per direction:
    ``C = Gs^-1 Bs^T Z Bt Gt^-1`` with ``Gs = Bs^T Bs`` and ``Gt = Bt^T Bt``,
    every product with a design matrix sparse).  A round changes the knots of
    one direction only (:class:`GridRule`), so each direction's factor is kept
    per knot vector, and so are the data solved in one direction,
    ``Z Bt Gt^-1`` (``Gs^-1 Bs^T Z``), while the t (s) knots stay: a round
    factorizes one direction and takes one solve, two where the refined
    direction switches.  The residual at the grid is formed from the same
    products.
:class:`GridRule`
    FITPACK's choice of knots on a grid (Dierckx 1993, *Curve and Surface
    Fitting with Splines*, Sec. 5.3; routine ``fpregr`` of ``regrid``, which
    scipy's ``RectBivariateSpline(s=...)`` runs): every round adds knots in one
    direction only.  Each direction keeps the number of knots it was given
    last (``nplus``) and the drop of the residual energy that round gave; the next
    count of a direction is FITPACK's ``min(2 nplus, max(nplus fpms / drop,
    nplus / 2, 1))`` (1 while it has no interior knot), and the direction with
    the smaller count gets the knots (a tie: the direction not refined last).
    The knots go where the residual energy per knot span, summed over the
    other direction, is largest (``fpint``, ``fpknot``:
    :func:`~funcnets.surface.curve_refine.fitpack_knots`).  One addition to
    FITPACK: a direction where no knot can lower the energy (the residual lies
    in the other direction's spline space, e.g. data linear in t fitted by a
    cubic in t) is passed over; FITPACK would add knots there too.

:func:`smallest_uniform`
    The uniform nets tried beside the rule (the smallest square, then the
    rectangles beside it), each by :meth:`GridRounds.energy`: the residual
    energy of a net's least-squares surface without its residual.

Each round's knots are thus FITPACK's (where no direction is passed over),
and the fit of given knots is the same least-squares spline, so the counts are
FITPACK's before :func:`~funcnets.surface.tolerance.refine` trims the last
round (``tests/test_tolerance_fitpack.py`` checks the knots against
``RectBivariateSpline``'s).

>>> import numpy as np
>>> from funcnets.surface.problem import prepare_data
>>> s = t = np.linspace(0, 1, 30)
>>> data = prepare_data(np.add.outer(s**3, t)[..., None], params=(s, t))
>>> C, R = GridRounds(data, (3, 3)).fit(np.r_[0, 0, 0, 0, 1, 1, 1, 1.0], np.r_[0, 0, 0, 0, 1, 1, 1, 1.0])
>>> C.shape, bool(np.abs(R).max() < 1e-12)          # a cubic in s, linear in t: exact
((4, 4, 1), True)
"""

import math

import numpy as np
import scipy.sparse as sp

from .._blas import one_thread
from ..bases.bspline_kernels import basis_rows
from ..learn.tensor import GridFactor
from ..learn.tensor._grid import normal_trusted, solve_grid, solve_s, solve_t, times_s, times_t
from .curve_refine import distinct_knots, fitpack_count, fitpack_knots, span_energies

__all__ = ["GridRounds", "GridRule", "smallest_uniform", "REDUCIBLE", "USEFUL", "UNIFORM_WALK"]

#: A direction whose knots could lower the residual energy by at most this fraction of it gets none.
REDUCIBLE = 1e-9
#: Once its knots could lower the energy by this fraction, a direction is not asked again.
USEFUL = 1e-3


def _factor(params, knots, degree):
    """The tensor path's :class:`~funcnets.learn.tensor.GridFactor` of one direction's knots."""
    first, values = basis_rows(params, knots, degree)
    return GridFactor.from_rows(first, values, len(knots) - degree - 1)


class GridRounds:
    """The least-squares surfaces of a grid for the knot vectors of the rounds (module docstring).

    ``data`` a checked grid (:class:`~funcnets.surface.problem.SurfaceData`),
    unweighted.  :meth:`fit` returns ``(C, R)``: the control points ``(M, N, d)``
    and the residual ``Z - S`` at the grid ``(n_s, n_t, d)``, or None where
    ``cond(Bs) cond(Bt)`` is above :data:`~funcnets.learn.solution.NORMAL_LIMIT`
    (the normal equations are not trusted: the caller solves by QR).  Below
    it no step of iterative refinement is taken, unlike the tensor path's
    solves: a round needs the residual, not the coefficients, and an error
    ``dC`` in the coefficients raises the residual energy by ``|A dC|^2`` only
    (the least-squares residual is orthogonal to the design), second order
    and never below the true energy -- a round never counts a tolerance met
    that its exact fit misses.  The chosen knots are fitted once more by the
    learner (:func:`~funcnets.surface.tolerance.refine`).
    :meth:`reducible` bounds what knots in a direction can gain.
    """

    def __init__(self, data, degree):
        self.Z = data.values
        self.params, self.degree = (data.s, data.t), degree
        self._factors = ({}, {})  # per direction: knot vector (bytes) -> GridFactor
        self._products = ({}, {})  # per direction: its knots -> the data solved in that direction
        self._last = (None, None)  # the knot vectors (bytes) of the last fit
        self._sides, self._centred = ({}, {}), None  # for energy(): the centred data times each direction's design

    def direction(self, axis, knots):
        """The :class:`~funcnets.learn.tensor.GridFactor` of ``knots`` in direction ``axis`` (kept per
        knot vector)."""
        cache, key = self._factors[axis], np.asarray(knots).tobytes()
        if key not in cache:
            if len(cache) > 8:  # the rounds move forward: old knot vectors are not asked again
                cache.pop(next(iter(cache)))
            cache[key] = _factor(self.params[axis], knots, self.degree[axis])
        return cache[key]

    def _half(self, axis, knots):
        """``Gs^-1 Bs^T Z`` (axis 0) or ``Z Bt Gt^-1`` (axis 1): the data solved in one
        direction (:meth:`~funcnets.learn.tensor.GridFactor.half`), kept while that direction's knots stay."""
        cache, key = self._products[axis], np.asarray(knots).tobytes()
        if key not in cache:
            cache.clear()  # one per direction: the other direction's rounds reuse it
            H = self.direction(axis, knots).half(self.Z, axis)
            # s: kept as the transposed view of its (n_t, M, d) copy, the layout of its product with Bt
            cache[key] = np.ascontiguousarray(H.transpose(1, 0, 2)).transpose(1, 0, 2) if axis == 0 else H
        return cache[key]

    def fit(self, U, V):
        with one_thread():  # small systems, solved many times (funcnets._blas)
            return self._fit(U, V)

    def _fit(self, U, V):
        fs, ft = self.direction(0, U), self.direction(1, V)
        keys = np.asarray(U).tobytes(), np.asarray(V).tobytes()
        if keys[0] in self._products[0] or keys[1] in self._products[1]:  # a kept half: the other direction moved
            stayed = 0 if keys[0] in self._products[0] else 1
        else:  # the half of the direction just refined: FITPACK's rule mostly turns to the other one next
            stayed = 0 if keys[0] != self._last[0] else 1
        self._last = keys
        sol = solve_grid(fs, ft, self.Z, refine=False, half=(stayed, lambda: self._half(stayed, V if stayed else U)))
        return None if sol is None else (sol.coefficients, sol.residual)

    def energy(self, U, V):
        """The residual energy ``|Z - S|^2`` of the least-squares surface with knots ``U``, ``V``, without
        its residual: ``|Z'|^2 - <H, Gs^-1 H Gt^-1>`` with ``H = Bs^T Z' Bt`` and ``Z'`` the data less
        their mean (a constant lies in every clamped spline space: the same energy, with less to cancel);
        None where ``cond(Bs) cond(Bt)`` is above :data:`~funcnets.learn.solution.NORMAL_LIMIT`.

        Per direction the data's product with its design is kept (``Bs^T Z'`` per s knots, ``Bt^T Z'^T``
        per t knots, a few of each), so that a search whose nets change one direction at a time
        (:func:`smallest_uniform`) takes one small product and two banded solves per net."""
        with one_thread():
            fs, ft = self.direction(0, U), self.direction(1, V)
            if not normal_trusted(fs, ft):
                return None
            if np.asarray(V).tobytes() in self._sides[1] or np.asarray(U).tobytes() not in self._sides[0]:
                inner = _inner(ft, fs, self._side(1, V, ft))  # in the transposed grid: the same sum
            else:
                inner = _inner(fs, ft, self._side(0, U, fs))
            return max(self._centred[2] - inner, 0.0)

    def _side(self, axis, knots, factor):
        """``(Bs^T Z')^T`` (axis 0, ``(n_t, M, d)``) or ``(Bt^T Z'^T)^T`` (axis 1, ``(n_s, N, d)``), kept per
        knot vector (transposed once here: each net's product with the other design then needs none)."""
        cache, key = self._sides[axis], np.asarray(knots).tobytes()
        if key not in cache:
            if len(cache) > 3:  # the search moves on: old sizes are not asked again
                cache.pop(next(iter(cache)))
            if self._centred is None:
                Zc = self.Z - self.Z.mean(axis=(0, 1))
                self._centred = (Zc, np.ascontiguousarray(Zc.transpose(1, 0, 2)), float(np.sum(Zc * Zc)))
            cache[key] = np.ascontiguousarray(times_s(factor.BT, self._centred[axis]).transpose(1, 0, 2))
        return cache[key]

    def coefficients(self, U, V):
        """The control points ``(M, N, d)`` of the least-squares surface with knots ``U``, ``V`` without its
        residual (the normal equations, ``Gs^-1 Bs^T Z Bt Gt^-1``), or None where they are not trusted."""
        fs, ft = self.direction(0, U), self.direction(1, V)
        if not normal_trusted(fs, ft):
            return None
        with one_thread():
            return solve_t(times_t(fs.half(self.Z, 0), ft.BT), ft)

    def grams(self, U, V):
        """``(Gs, Gt)``, each direction's ``B^T B`` (sparse) for the knots ``U``, ``V``, or None where
        ``cond(Bs) cond(Bt)`` is above :data:`~funcnets.learn.solution.NORMAL_LIMIT` (the normal equations
        are not trusted): the normal matrix ``Gs (x) Gt`` that knot removal prices from
        (:func:`~funcnets.surface.knot_removal.remove_grid_knots`)."""
        fs, ft = self.direction(0, U), self.direction(1, V)
        return [sp.csr_array(f.BT @ f.B) for f in (fs, ft)] if normal_trusted(fs, ft) else None

    def reducible(self, axis, knots, R):
        """The most residual energy new knots in direction ``axis`` can remove from the residual ``R``
        ``(n_s, n_t, d)`` of the surface with ``knots`` (a pair): the part of ``R`` in the other
        direction's spline space and outside this direction's, ``|P_t R|^2 - |P_s P_t R|^2`` for s knots
        (``P`` the projections on a direction's splines at the grid), ``|P_s R|^2 - |P_s P_t R|^2`` for t."""
        with one_thread():
            return self._reducible(axis, knots, R)

    def _reducible(self, axis, knots, R):
        fs, ft = self.direction(0, knots[0]), self.direction(1, knots[1])
        if axis == 0:  # along t first
            Y = times_t(R, ft.BT)
            inside, A = np.sum(Y * solve_t(Y, ft)), times_s(fs.BT, Y)
        else:
            Y = times_s(fs.BT, R)
            inside, A = np.sum(Y * solve_s(fs, Y)), times_t(Y, ft.BT)
        return float(inside - np.sum(A * solve_t(solve_s(fs, A), ft)))


#: Nets each way from the smallest uniform square that :func:`smallest_uniform` walks at most.
UNIFORM_WALK = 6
#: The power of the knot spacing the error of a uniform net is first taken to fall as (a cubic
#: spline's on smooth data: 4; on a DEM about 2), for the first guess below a net that meets.
SPACING_POWER = 2.0


def smallest_uniform(error, tolerance, bound, low, high, walk=UNIFORM_WALK):
    """``(M, N)``, the fewest coefficients below ``bound`` among the uniform nets whose ``error(M, N)``
    is at most ``tolerance`` (sizes from ``low`` to ``high``, pairs), or None where no net it tries has
    fewer than ``bound``.  ``error`` returns None for a net it cannot fit (it does not meet).

    A fit to a tolerance on a grid (:func:`~funcnets.surface.tolerance.refine`)
    compares FITPACK's knots with uniform nets: on data with detail everywhere
    (a DEM) uniform knots need fewer coefficients than FITPACK's rule, which
    adds knots where the residual is largest and so leaves the other spans
    finer than they need be.  The search takes the error to fall as either
    size grows (uniform spaces of growing size are not nested, so this holds
    closely, not exactly): first the smallest square ``m x m`` that meets, up
    to ``walk`` beyond ``sqrt(bound)`` (:func:`_smallest_square`), then the
    staircase of rectangles beside it,
    ``walk`` sizes of ``M`` each way, for each ``M`` the smallest ``N`` that
    beats the best so far, if any: the largest ``N`` that would is tried
    first (one try where none does), then ``N`` down from it where ``M``
    grows, up from the last ``M``'s where it shrinks.  Each net is fitted
    once (the caller records it as a round).
    """
    tried = {}

    def meets(M, N):
        if (M, N) not in tried:
            e = error(M, N)
            tried[M, N] = math.inf if e is None else e
        return tried[M, N] <= tolerance

    top, first = min(high[0], high[1], math.isqrt(max(bound - 1, 0)) + walk), max(low)
    if top < first or not meets(top, top):
        return None
    m = _smallest_square(lambda m: (meets(m, m), tried[m, m]), tolerance, first, top)
    best, N = (m * m, m, m) if m * m < bound else (bound, None, None), m
    for M in range(m + 1, min(high[0], m + walk) + 1):  # wider, lower: N from the largest that would beat the best
        N = min(N, -(-best[0] // M) - 1)
        if N < low[1] or not meets(M, N):
            continue
        while N > low[1] and meets(M, N - 1):
            N -= 1
        best = min(best, (M * N, M, N))
    N = m
    for M in range(m - 1, max(low[0], m - walk) - 1, -1):  # narrower, taller: N up from the last one's
        top = min(high[1], -(-best[0] // M) - 1)
        if top < N or not meets(M, top):
            N = max(N, top + 1)
            continue
        while N < top and not meets(M, N):
            N += 1
        best = (M * N, M, N)
    return None if best[1] is None else best[1:]


def _smallest_square(meets, tolerance, first, top):
    """The smallest ``m`` from ``first`` to ``top`` with ``meets(m) = (met, error)`` met (``top`` meets).

    The next try is where the line through the last two tries, in ``log m``
    and ``log error``, crosses the tolerance (the secant: a spline's error
    falls about as a power of its knot spacing; after the first try alone,
    :data:`SPACING_POWER` is taken), rounded down and kept inside the bracket
    (the largest ``m`` known to fail, the smallest known to meet); by
    bisection where the bracket (both ends known) did not halve in two tries.
    """
    fails, met = first - 1, top
    last, widths = [(top, meets(top)[1])], []  # widths: of the bracket once both ends are known
    while met - fails > 1:
        (m1, e1), (m0, e0) = last[-1], last[-2] if len(last) > 1 else (None, None)
        if m0 is not None and m0 != m1 and 0 < e1 < math.inf and 0 < e0 < math.inf and e0 != e1:
            slope = math.log(e1 / e0) / math.log(m1 / m0)
        else:
            slope = -SPACING_POWER
        guess = math.floor(m1 * math.exp(math.log(tolerance / e1) / slope)) if 0 < e1 < math.inf and slope < 0 \
            else (fails + met) // 2
        if len(widths) > 2 and widths[-1] > widths[-3] / 2:
            guess = (fails + met) // 2
        m = min(max(guess, fails + 1), met - 1)
        ok, error = meets(m)
        fails, met = (fails, m) if ok else (m, met)
        last.append((m, error))
        if fails >= first:
            widths.append(met - fails)
    return met


def _inner(fa, fb, S):
    """``<H, Ga^-1 H Gb^-1>`` for ``H = Ba^T Z' Bb``, from ``S = (Ba^T Z')^T`` ``(n_b, M, d)``: with banded
    factors ``G = L L^T``, ``|Lb^-1 H^T La^-T|^2``, one substitution per direction instead of two."""
    HT = times_s(fb.BT, S)  # H^T (N, M, d), contiguous
    N, M, d = HT.shape
    if not (fa.banded and fb.banded):
        H = HT.transpose(1, 0, 2)
        return float(np.sum(H * solve_t(solve_s(fa, H), fb)))
    Y = fb.forward(HT.reshape(N, M * d))
    X = fa.forward(np.ascontiguousarray(Y.reshape(N, M, d).transpose(1, 0, 2)).reshape(M, N * d))
    return float(np.sum(X * X))


class GridRule:
    """FITPACK's knots on a grid (``fpregr``): a round's knots in one direction, as many as its
    last gain says (module docstring).  :meth:`insert` is called once a round."""

    def __init__(self, target):
        self.target = target  # FITPACK's s: the energy the tolerance allows
        self.nplus, self.drop, self.last, self.fpold = [0, 0], [0.0, 0.0], None, None
        self.useful = [False, False]  # per direction: shown able to lower the energy (by the caller)

    def insert(self, knots, fp, energy, params, distinct, room, open_):
        """``(axis, new knots in their order)`` of this round, or ``(None, [])`` where none can go in.

        ``knots`` the pair of knot vectors, ``fp`` the energy, ``energy`` the energy per grid point
        ``(n_s, n_t)``, ``params`` the grid's parameters and ``distinct`` their distinct values, per
        direction; ``room[axis]`` how many knots a direction may still take, ``open_(axis)`` whether
        a knot there can lower the energy at all (a callable, asked only for the direction tried).
        """
        if self.last is not None:
            self.drop[self.last] = self.fpold - fp
        self.fpold = fp
        counts = [fitpack_count(self.nplus[a], fp, self.drop[a], self.target) for a in (0, 1)]
        if counts[0] != counts[1]:
            order = (0, 1) if counts[0] < counts[1] else (1, 0)
        else:
            order = (1, 0) if self.last == 0 else (0, 1)
        for axis in order:
            if room[axis] <= 0 or not open_(axis):
                continue
            edges, sort = distinct_knots(knots[axis]), np.argsort(params[axis], kind="stable")
            per_line = energy.sum(axis=1 - axis)[sort]
            new = fitpack_knots(edges, distinct[axis], span_energies(params[axis][sort], per_line, edges),
                                counts[axis], room[axis])
            if new:
                self.last, self.nplus[axis] = axis, counts[axis]
                return axis, new
        return None, []
