"""Streamed and Dask points to a tolerance: FITPACK's scattered rule, one pass over the points a round.

``fit_surface(points, tolerance=T)`` with streamed points (a memory-mapped
``.npy``, a function of chunks, a chunk source or a dask array:
:mod:`funcnets.surface.stream`) refines the knots as the fit of scattered
points in memory does (:mod:`funcnets.surface.tolerance`): FITPACK's ``fpsurf``
rule (:class:`~funcnets.surface.tolerance_scattered.PanelKnots`, each knot into
the span of largest residual energy, at the energy's centre), FITPACK's count
(``_how_many``), the same stopping, limits, noise refusal and metadata.  What
a round needs of the points it sums in one pass (:class:`RoundPass`): for
the round's knots, per cell ``(span in s, span in t)`` of the net, the cell's
normal-equation blocks ``G_c = sum w a a^T``, ``b_c = sum w a z`` and
``zz_c = sum w z^2`` (:class:`~funcnets.learn.tensor._normal._CellBlocks` on
the rows sorted by cell), once with the weights ``w`` and once each with
``w s`` and ``w t``.  Summed, the first blocks are the normal equations
(solved by :func:`~funcnets.learn.tensor.solve_tensor_normal`); then, with the
coefficients ``c`` of the cell's basis functions, each cell's residual energy is

    ``fp_c = zz_c - 2 c^T b_c + c^T G_c c``

exactly (no second pass for the residuals), and its first moments in s and t
(the same formula on the ``w s`` and ``w t`` blocks) put each knot at the
energy's centre ``coord / fpint`` exactly, as FITPACK does from every point's
residual.  The pass also keeps, per span of each direction, the smallest
parameter above its left end and the largest inside it: whether a knot leaves
data on both sides, as :class:`~funcnets.surface.tolerance_scattered.PanelKnots`
asks of the sorted parameters.  So a round chooses the knots that the rule in
memory chooses from the same fit (to rounding).

The values are centred by the points' mean (from the scan) before they are
summed: the B-splines sum to one, so the fit is the same, and ``zz_c`` stays
near the energy it is cancelled against.  The formula still subtracts nearly
equal numbers where the fit is close: a cell's energy is exact to about
``1e-16 zz_c``, so energies far below ``1e-12`` of the centred values' sum of
squares are rounding (a tolerance that small is refused as below the noise
for any data a double holds).

The rounds are the rule in memory's (:func:`~funcnets.surface.tolerance.refine`):

* the first pass, at the starting knots, keeps every k-th point of each
  chunk, ``k = ceil(n / NEIGHBOURHOOD)`` (values, parameters and weights):
  the noise estimate (:func:`~funcnets.surface.noise.scattered_noise`) is made
  on them, and the coarse rounds run on them
  (:func:`~funcnets.surface.tolerance._coarse_rounds` on their
  :class:`~funcnets.surface.problem.SurfaceData`, which takes every k'-th of
  them, at most :data:`~funcnets.surface.tolerance.COARSE_POINTS`; rounds
  marked ``"points"``).  The first pass's sums serve as the first round on
  all points where the coarse rounds leave the starting knots;
* once a round meets the tolerance, knots are taken away again
  (:func:`~funcnets.surface.knot_removal.remove_knots`, each priced exactly)
  from that round's normal matrix ``G``, the cell blocks summed (no pass;
  the coefficients of the centred values: a knot's price ``a^T C`` does not
  see a constant), a round marked ``"removed"``; only where the net is too
  large for removal (:func:`~funcnets.surface.knot_removal.removable`) are
  the round's knots first cut to the shortest prefix that still meets it, by
  bisection (one pass a try, rounds marked ``"trim"``), and removal then runs
  from the prefix where it has become small enough, as in memory.  Where the
  learner's final fit of the knots left misses the tolerance by rounding
  (unweighted points: its error is in the metadata), the met round's knots
  are fitted instead.

What differs from the rule in memory: the coarse rounds' points.  In memory
they are every ``ceil(n / COARSE_POINTS)``-th point; here every k'-th of the
first pass's sample, ``k' = ceil(m / COARSE_POINTS)`` of its ``m`` points: the
same points where the first pass keeps all of them (``n <= NEIGHBOURHOOD``),
nearly the same stride beyond (``k k'`` against ``ceil(n / COARSE_POINTS)``:
50 x 10 = 500 at 1e6 points, exactly), and every ``k k'``-th point overall
where the chunks' lengths are multiples of ``k`` (else every k-th of each
chunk).  The noise estimate likewise is the one in memory on the same points
where the chunks' lengths are multiples of k.

Refused by name: ``norm="max"`` (its energy is each point's excess over the
tolerance, which no cell sum gives), ``smoothing``, ``curves``,
``refine_positions`` and the ``"plane"`` parameterization (its foot points
move every round: points in memory only).  The final fit of the chosen knots is
the streamed learner's (:func:`~funcnets.surface.learner.fit_data` on the
:class:`~funcnets.surface.stream.StreamedPoints`: a pass to fit, one for the
errors), once (twice where the fit after removal misses).  Passes: the scan, the first pass (its sums
the first round's where the coarse rounds moved no knot), one a round on all points (the rounds
without ``"points"`` or ``"removed"``), two for the final fit.

Examples
--------
>>> import os, tempfile
>>> import numpy as np
>>> import funcnets as fn
>>> rng = np.random.default_rng(0)
>>> xy = rng.random((20000, 2))
>>> cloud = np.c_[xy, np.exp(-8 * (xy[:, 0] - 0.4) ** 2) * xy[:, 1]]
>>> path = os.path.join(tempfile.mkdtemp(), "cloud.npy")
>>> np.save(path, cloud)
>>> surf = fn.surface.fit_surface(np.load(path, mmap_mode="r"), params="xy", tolerance=1e-3)
>>> tol = surf.metadata["tolerance"]
>>> tol["met"], bool(surf.metadata["rms_error"] <= 1e-3)
(True, True)
"""

import functools

import numpy as np
import scipy.sparse as sp

from ..bases.bspline_kernels import MIN_FIT_ROWS, basis_rows, kernels
from ..errors import ParameterError, SingularSystemError, ToleranceError
from ..learn.chunked import WEIGHTS
from ..learn.tensor import TensorNormal, solve_tensor_normal
from ..learn.tensor._normal import _CellBlocks, _cell_indices, _scatter
from .bspline_surface import _degree_pair
from .curve_refine import distinct_knots
from .knots import insert_knot
from .learner import fit_data
from .noise import NEIGHBOURHOOD, scattered_noise
from .stream import _loaded, _needs_memory, check_streamed_fit, streamed_points
from .knot_removal import removable, remove_knots
from .problem import SurfaceData
from .tolerance import (_Measure, _cap, _check_determined, _check_noise, _coarse_rounds, _how_many, _learned_error,
                        _limit, _scattered_insert, _shortest_prefix, _start_knots, check_tolerance, fit_to_tolerance)
from .tolerance_scattered import PanelKnots

__all__ = ["to_tolerance", "fit_streamed_to_tolerance", "RoundPass", "PanelSums", "StreamedRound"]


def to_tolerance(points, params, size, degree, knots, weights, **options):
    """:func:`funcnets.surface.fit_surface` with ``tolerance=`` on streamed points: a memory-mapped grid,
    which the streamed fits do not take, read into memory and fitted there (as
    :func:`~funcnets.surface.stream.fit_surface_streamed` reads it), else :func:`fit_streamed_to_tolerance`."""
    if isinstance(points, np.memmap) and _needs_memory(points, params, knots):
        return fit_to_tolerance(np.asarray(points), _loaded(params), size, degree, knots, _loaded(weights),
                                **options)
    return fit_streamed_to_tolerance(points, params, size, degree, knots, weights, **options)


def fit_streamed_to_tolerance(points, params, size, degree, knots, weights, *, tolerance, norm="rms",
                              max_rounds=None, smoothing=None, roughness="auto", curves=None, iterations=4,
                              refine_positions=False, chunk_rows=None, client=None):
    """:func:`funcnets.surface.fit_surface` with ``tolerance=`` on streamed points (module docstring).

    ``chunk_rows`` and ``client`` as for :func:`~funcnets.surface.stream.fit_surface_streamed`;
    ``iterations`` is not used (no foot points: ``"plane"`` is refused).
    """
    tolerance, norm, max_rounds = check_tolerance(tolerance, norm, max_rounds)
    _refuse(norm, smoothing, curves, refine_positions, params)
    degree = _degree_pair(degree, "fit_surface")
    cap = _cap(size, degree)
    data, scan, _ = streamed_points(points, params, weights, chunk_rows, client)
    if data.method == "plane":
        _refuse_plane(data.reason)
    U, V = _start_knots(knots, degree, data)
    measure = _Measure(tolerance, norm, None, scan["weight_sum"])  # (the total: the points' weight)
    rule = _Rule(data, degree, measure, cap, max_rounds, -(-scan["n"] // NEIGHBOURHOOD))
    U, V, error = rule.run(U, V)
    surf = _final_fit(data, (U, V), degree, roughness)
    if rule.rounds[-1].get("removed") and "weights" not in scan \
            and not measure.met(_learned_error(surf, measure)):  # (removal at the edge of the tolerance:
        _, _, error, (U, V) = rule.unremoved                   # the learner's fit misses it by rounding)
        surf = _final_fit(data, (U, V), degree, roughness)
    check_streamed_fit(surf, scan)
    surf.metadata["tolerance"] = {
        "value": tolerance, "norm": norm, "met": bool(measure.met(error)), "error": error,
        "noise": rule.noise, "knots": [U.tolist(), V.tolist()], "rounds": rule.rounds, "streamed": True}
    return surf


def _final_fit(data, knots, degree, roughness):
    """The learner's fit of the chosen knots (:func:`~funcnets.surface.learner.fit_data`: a pass to fit,
    one for the errors)."""
    M, N = len(knots[0]) - degree[0] - 1, len(knots[1]) - degree[1] - 1
    return fit_data(data, (M, N), degree, knots, 0, None, None, roughness)[0]


def _refuse(norm, smoothing, curves, refine_positions, params):
    """The options a streamed fit to a tolerance does not take, refused before any pass."""
    why = {"norm='max'": (norm == "max", "its energy is every point's excess over the tolerance, which "
                                         "no sum over a cell gives; use norm='rms' or 'sse'"),
           "smoothing": (smoothing is not None, "the rounds are plain least squares; drop smoothing="),
           "curves": (curves is not None, "the rounds are plain least squares; drop curves="),
           "refine_positions=True": (bool(refine_positions) is True, "it moves the knots by refits on every "
                                                                   "point; drop it")}
    for name, (refused, advice) in why.items():
        if refused:
            raise ParameterError(f"fit_surface(tolerance=...) on streamed points does not take {name}: "
                                 f"{advice}, or load the points into memory.")
    if isinstance(params, str) and params == "plane":
        _refuse_plane(None)


def _refuse_plane(reason):
    chosen = "" if reason is None else f" (chosen by default: {reason})"
    raise ParameterError(
        f"fit_surface(tolerance=...) on streamed points does not take the 'plane' parameterization{chosen}: "
        "its foot points move every round, which is done for points in memory only. Give params='xy' "
        "(a height field; --params xy from the command line) or params=(s, t), or load the points into "
        "memory.")


class _Rule:
    """FITPACK's scattered rule on one pass a round (:meth:`run`): the rounds, their records and the noise."""

    def __init__(self, data, degree, measure, cap, max_rounds, stride):
        self.data, self.degree, self.measure, self.cap, self.max_rounds = data, degree, measure, cap, max_rounds
        self.stride, self.noise, self.rounds, self.unremoved = stride, None, [], None
        self.panels = _StreamedPanels()

    def sums(self, U, V):
        """The :class:`PanelSums` of knots ``U``, ``V``: one pass (the first one also keeps the sample)."""
        sample = self.stride if self.noise is None else None
        return self.data.source.reduce(RoundPass((U, V), self.degree, self.data.mean, sample),
                                       desc=f"tolerance: round {len(self.rounds) + 1}")

    def fit(self, U, V, best, sums=None, **mark):
        """The :class:`StreamedRound` of knots ``U``, ``V`` (one pass, unless its ``sums`` are given),
        recorded as a round."""
        M, N = len(U) - self.degree[0] - 1, len(V) - self.degree[1] - 1
        _check_determined(self.data, M, N, self.rounds, best)
        sums = self.sums(U, V) if sums is None else sums
        try:
            fitted = StreamedRound(sums, (U, V), self.degree)
        except SingularSystemError as err:
            if best is None and not self.rounds:  # (the starting knots: the solve's own refusal)
                raise
            done = (f"The coarse rounds on {self.rounds[-1]['points']} points chose these knots" if best is None
                    else f"The best fit had {best[2]:.4g} with {self.rounds[-1]['size'][0]} x "
                         f"{self.rounds[-1]['size'][1]}")
            raise ToleranceError(
                f"Meeting the tolerance needs more control points than the data determine: the fit with "
                f"{M} x {N} control points fails ({err}). {done}; ask for a larger tolerance.") from None
        error = self.measure.error_of(max(fitted.fp, 0.0))
        self.rounds.append({"size": [M, N], "n_coefficients": M * N, "error": error} | mark)
        return fitted, error

    def first(self, U, V):
        """``(U, V, nplus, fpold, sums)``: the first pass at the starting knots (it keeps every k-th
        point: the noise is estimated and a tolerance below it refused), then the coarse rounds on that
        sample (:func:`~funcnets.surface.tolerance._coarse_rounds`); ``sums`` the first pass's, for the
        first round on all points where the coarse rounds left the knots as they were, else None."""
        M, N = len(U) - self.degree[0] - 1, len(V) - self.degree[1] - 1
        _check_determined(self.data, M, N, self.rounds, None)
        sums = self.sums(U, V)
        sample = _sample_data(sums.sample, self.data.method)
        self.noise = scattered_noise(sample.values, sample.s, sample.t)
        _check_noise(self.measure, self.noise)
        U2, V2, nplus, fpold = _coarse_rounds(sample, U, V, self.degree, self.measure, self.cap, True,
                                              self.max_rounds - 1, self.rounds)
        same = np.array_equal(U2, U) and np.array_equal(V2, V)
        return U2, V2, nplus, fpold, sums if same else None

    def run(self, U, V):
        """``(U, V, error)``: the knots the rule ends with and their error (the rounds recorded)."""
        U, V, nplus, fpold, sums = self.first(U, V)
        best, order, last = None, [], None
        for _ in range(self.max_rounds - len(self.rounds)):
            fitted, error = self.fit(U, V, best, sums)
            sums = None
            if best is None or error < best[2]:
                best = (fitted, None, error, (U, V))
            if self.measure.met(error):
                if len(order) > 1 and not removable(fitted.coefficients.shape[0]):
                    # the fewest of the round's knots, in their order, that still meet it (where removal,
                    # which prices every knot from this round's G, does not apply)
                    best = _shortest_prefix(len(order), lambda m: self._trim(last, order[:m], best), best)
                break
            nplus = _how_many(nplus, fitted.fp, fpold, self.measure.target)
            fpold, last = fitted.fp, (U, V)
            U, V, order, capped = _scattered_insert(self.panels, U, V, self.degree, fitted, nplus, self.cap, True)
            if not order:
                _limit(self.rounds, best[2], self.measure, self.cap, self.data.n_points, "size" if capped else "data")
                break
        else:
            _limit(self.rounds, best[2], self.measure, self.cap, self.data.n_points, "rounds")
        self.unremoved = best
        if self.measure.met(best[2]):
            best = self._removal(best)
        _, _, error, (U, V) = best
        return U, V, error

    def _removal(self, best):
        """``best`` after knot removal (:func:`~funcnets.surface.knot_removal.remove_knots`) from its
        round's normal matrix ``G`` (the cell blocks summed: no pass), recorded as a round; ``best``
        itself where no knot can go (or the net is too large to try)."""
        fitted, _, error, (U, V) = best
        M, N = len(U) - self.degree[0] - 1, len(V) - self.degree[1] - 1
        fp = self.measure.energy_of(error)
        C = fitted.coefficients.reshape(M, N, -1)  # (of the centred values: a removal's price is the same)
        U2, V2, fp2, removed = remove_knots(None, None, None, (U, V), self.degree, C, fp, self.measure.target,
                                            True, G=fitted.G)
        if not removed:
            return best
        M, N = len(U2) - self.degree[0] - 1, len(V2) - self.degree[1] - 1
        error = self.measure.error_of(fp2)
        self.rounds.append({"size": [M, N], "n_coefficients": M * N, "error": error, "removed": removed})
        return None, None, error, (U2, V2)

    def _trim(self, last, order, best):
        U, V = last
        for axis, x in order:
            U, V = (insert_knot(U, x), V) if axis == 0 else (U, insert_knot(V, x))
        fitted, error = self.fit(U, V, best, trim=True)
        return self.measure.met(error), (fitted, None, error, (U, V))


def _sample_data(rows, method):
    """The :class:`~funcnets.surface.problem.SurfaceData` of the kept rows ``[x, s, t, w]`` (weights None
    where all are 1, as points in memory without weights)."""
    X, s, t, w = rows.points[:, :-3], rows.points[:, -3], rows.points[:, -2], rows.points[:, -1]
    return SurfaceData("scattered", X, s, t, None if np.all(w == 1) else w, method)


class _StreamedPanels(PanelKnots):
    """:class:`~funcnets.surface.tolerance_scattered.PanelKnots`'s choice among the spans, on the sums of a
    :class:`StreamedRound` (passed where PanelKnots takes the energy of each point) instead of the points."""

    def __init__(self):  # (no parameters held: the round's pass summed what the choice reads)
        self.round = None

    def _spans(self, axis, knots, energy):
        self.round = energy
        return energy.spans(axis)

    def _either_side(self, axis, a, x, b, last):
        return self.round.either_side(axis, a, x)


class RoundPass:
    """What one pass sums for a round's knots: a chunk -> :class:`PanelSums` (the source adds them).

    Parameters
    ----------
    knots : (U, V)
    degree : (p, q)
    mean : ndarray (d,)
        Taken from the values before they are summed (module docstring).
    sample : int or None
        Keep every ``sample``-th point of each chunk (values, parameters and weights) for the noise
        estimate and the coarse rounds.
    """

    threadsafe = True  # (numpy on its own arrays: the chunks of a local pass run in threads)

    def __init__(self, knots, degree, mean, sample=None):
        self.knots, self.degree, self.mean, self.sample = knots, degree, np.asarray(mean, dtype=float), sample
        (U, V), (p, q) = knots, degree
        self.shape = (len(U) - p - 1, len(V) - q - 1)
        self.edges = (distinct_knots(np.asarray(U, dtype=float)), distinct_knots(np.asarray(V, dtype=float)))

    def __call__(self, chunk):
        X = np.asarray(chunk["X"], dtype=float)
        X = X[:, None] if X.ndim == 1 else X
        u, v = np.asarray(chunk["s"], dtype=float), np.asarray(chunk["t"], dtype=float)
        w = chunk.get(WEIGHTS)
        w = np.ones(len(X)) if w is None else np.asarray(w, dtype=float)
        sums = PanelSums.zero(self.shape, self.degree, X.shape[1], self.edges)
        if len(X):
            self._blocks(sums, X - self.mean, (u, v), w)
            for axis, x in enumerate((u, v)):
                sums.add_ends(axis, x)
        sums.n_data = int(np.count_nonzero(w))
        if self.sample is not None:
            sums.sample = _Rows(np.c_[X, u, v, w][:: self.sample])
        return sums

    def _blocks(self, sums, Z, params, w):
        """The cells' blocks with the weights ``w``, ``w s``, ``w t`` added to ``sums``: by the compiled
        kernel where the kernels are on (:func:`_kernel_blocks`), else by :class:`_CellBlocks` on the rows
        sorted by cell."""
        (U, V), (p, q) = self.knots, self.degree
        (fs, vs), (ft, vt) = basis_rows(params[0], U, p), basis_rows(params[1], V, q)
        cell = fs * (self.shape[1] - q) + ft
        weights = (w, w * params[0], w * params[1])
        compiled = kernels(len(cell), MIN_FIT_ROWS)
        if compiled is not None:
            return _kernel_blocks(compiled, sums, (fs, vs, ft, vt), self.shape[1] - q, Z, weights)
        order = np.argsort(cell, kind="stable")
        ids, starts = np.unique(cell[order], return_index=True)
        bounds, local = np.r_[starts, len(cell)], sums.local[ids]
        rows = (vs[order, :, None] * vt[order, None, :]).reshape(len(cell), -1)
        Z = Z[order]
        for k, weight in enumerate(weights):
            weight = weight[order]
            root = np.sqrt(weight)[:, None]
            gram, rhs = _CellBlocks(rows * root, Z * root, bounds, local).normal_equations()
            sums.gram[k, ids] += gram
            sums.rhs[k, ids] += rhs
            sums.zz[k, ids] += np.add.reduceat(weight[:, None] * Z * Z, starts, axis=0)


def _kernel_blocks(compiled, sums, rows, n_cells_t, Z, weights):
    """:meth:`RoundPass._blocks` by the compiled accumulation (``accumulate_supports``, the kernel of
    :class:`~funcnets.learn.tensor._normal._KernelCells`): each cell's Gram block as its symmetric sums,
    expanded by :func:`_moment_map`."""
    n_cells, kl, d = sums.rhs.shape[1:]
    ks, kt = rows[1].shape[1], rows[3].shape[1]
    cell = rows[0] * n_cells_t + rows[2]
    Z = np.ascontiguousarray(Z)
    for k, weight in enumerate(weights):
        weight = np.ascontiguousarray(weight)
        mom = np.zeros((n_cells, compiled.moments_width(ks, kt)))
        rhs, bb = np.zeros((n_cells, kl, d)), np.zeros(d)
        compiled.accumulate_supports(*rows, n_cells_t, Z, weight, mom, rhs, bb)
        sums.gram[k] += mom[:, _moment_map(compiled, ks, kt)]
        sums.rhs[k] += rhs
        for j in range(d):
            sums.zz[k, :, j] += np.bincount(cell, weight * Z[:, j] ** 2, n_cells)


@functools.lru_cache(maxsize=16)
def _moment_map(compiled, ks, kt):
    """``(kl, kl)``: which of a cell's symmetric sums each entry of its Gram block is -- read off the
    kernels' own expansion (``cells_to_csr``) of a one-cell net whose sums are numbered 1, 2, ..."""
    width = compiled.moments_width(ks, kt)
    data, indices, indptr = compiled.cells_to_csr(np.arange(1.0, width + 1)[None, :], ks, kt, ks, kt)
    block = sp.csr_array((data, indices, indptr), shape=(ks * kt, ks * kt)).toarray()
    return block.astype(np.intp) - 1


class PanelSums:
    """One pass's sums for a round's knots; chunks add with ``+`` (picklable: Dask adds them on workers).

    Attributes
    ----------
    gram : ndarray (3, n_cells, kl, kl)
        Per cell of the net (``first_s * (N - q) + first_t``, as the compiled
        kernels number them), ``sum w a a^T`` over its points with the weights
        ``w``, ``w s`` and ``w t`` (``a`` the ``kl = (p + 1)(q + 1)`` basis
        functions nonzero in the cell).
    rhs : ndarray (3, n_cells, kl, d)
        ``sum w a z^T`` alike (``z`` the centred values).
    zz : ndarray (3, n_cells, d)
        ``sum w z^2`` alike.
    low, high : list of two ndarrays
        Per span of each direction, the smallest parameter above its left end
        (inf: none) and the largest parameter in it (-inf: none).
    n_data : int
        Points of positive weight.
    sample : _Rows or None
        The points kept for the noise estimate and the coarse rounds (rows ``[x, s, t, w]``).
    """

    def __init__(self, gram, rhs, zz, low, high, edges, local, n_data=0, sample=None):
        self.gram, self.rhs, self.zz, self.low, self.high = gram, rhs, zz, low, high
        self.edges, self.local, self.n_data, self.sample = edges, local, n_data, sample

    @classmethod
    def zero(cls, shape, degree, d, edges):
        (M, N), (p, q) = shape, degree
        n_cells, kl = (M - p) * (N - q), (p + 1) * (q + 1)
        return cls(np.zeros((3, n_cells, kl, kl)), np.zeros((3, n_cells, kl, d)), np.zeros((3, n_cells, d)),
                   [np.full(len(e) - 1, np.inf) for e in edges], [np.full(len(e) - 1, -np.inf) for e in edges],
                   edges, _cell_indices(M, N, p + 1, q + 1))

    def add_ends(self, axis, x):
        """Take the parameters ``x`` of direction ``axis`` into the spans' ends."""
        edges = self.edges[axis]
        span = np.searchsorted(edges[1:-1], x, "right")
        above = x > edges[span]
        np.minimum.at(self.low[axis], span[above], x[above])
        np.maximum.at(self.high[axis], span, x)

    def __add__(self, other):
        sample = other.sample if self.sample is None else self.sample if other.sample is None else \
            self.sample + other.sample
        return PanelSums(self.gram + other.gram, self.rhs + other.rhs, self.zz + other.zz,
                         [np.minimum(a, b) for a, b in zip(self.low, other.low)],
                         [np.maximum(a, b) for a, b in zip(self.high, other.high)],
                         self.edges, self.local, self.n_data + other.n_data, sample)


class _Rows:
    """The rows ``[x, s, t, w]`` kept for the noise estimate and the coarse rounds (every k-th point of each
    chunk); ``+`` stacks them."""

    def __init__(self, points):
        self.points = points

    def __add__(self, other):
        return _Rows(np.vstack([self.points, other.points]))


class StreamedRound:
    """The least-squares fit of one round's knots from its :class:`PanelSums`, and its residual energies.

    ``coefficients`` ``(M N, d)`` (of the centred values), ``cells`` the
    residual energy of every cell (``fp_c = zz_c - 2 c^T b_c + c^T G_c c``)
    and its first moments in s and t (``(3, n_cells)``), ``fp`` their sum.
    Raises the solve's SingularSystemError where the cells leave the net undetermined.
    """

    def __init__(self, sums, knots, degree):
        (U, V), (p, q) = knots, degree
        M, N = len(U) - p - 1, len(V) - q - 1
        K, local, d = M * N, sums.local, sums.rhs.shape[-1]
        rows = np.broadcast_to(local[:, :, None], sums.gram[0].shape).ravel()
        cols = np.broadcast_to(local[:, None, :], sums.gram[0].shape).ravel()
        G = sp.coo_array((sums.gram[0].ravel(), (rows, cols)), shape=(K, K)).tocsr()
        normal = TensorNormal(G, _scatter(local, sums.rhs[0], K), sums.zz[0].sum(axis=0), sums.n_data, (M, N),
                              (p + 1, q + 1))
        self.coefficients = np.asarray(solve_tensor_normal(normal).coefficients, dtype=float).reshape(K, d)
        c = self.coefficients[local]  # (n_cells, kl, d)
        self.cells = (sums.zz.sum(axis=2) - 2 * np.einsum("cad,kcad->kc", c, sums.rhs)
                      + np.einsum("cad,kcab,cbd->kc", c, sums.gram, c))
        self.fp = float(self.cells[0].sum())
        self.sums, self.knots, self.degree = sums, (np.asarray(U, float), np.asarray(V, float)), degree
        self.G = G  # (knot removal reads it)

    def spans(self, axis):
        """``(edges, fpint, coord)`` of direction ``axis``: per distinct knot span the residual energy of
        the points in it and its first moment (as :meth:`PanelKnots._spans <funcnets.surface.tolerance_scattered.PanelKnots>`
        sums them over the points)."""
        knots, p, edges = self.knots[axis], self.degree[axis], self.sums.edges[axis]
        n_t = len(self.knots[1]) - self.degree[1] - 1 - self.degree[1]
        first = np.arange(self.cells.shape[1])
        first = first // n_t if axis == 0 else first % n_t
        span = np.searchsorted(edges, knots[first + p], "right") - 1  # the span of the cell's interval
        return (edges, np.bincount(span, self.cells[0], len(edges) - 1),
                np.bincount(span, self.cells[1 + axis], len(edges) - 1))

    def either_side(self, axis, a, x):
        """Whether the span starting at ``a`` has data parameters in ``(a, x)`` and past ``x``."""
        j = int(np.searchsorted(self.sums.edges[axis], a))
        return bool(self.sums.low[axis][j] < x < self.sums.high[axis][j])
