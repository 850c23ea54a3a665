"""A linear-form learner's passes over streamed data: the normal equations summed over chunks.

Least squares needs the data only through sums over the samples: the normal
equations ``G = A^T W A``, ``h = A^T W b``, ``bb = b^T W b`` and, after the
solve, the error sums.  A sum over the samples is a sum over chunks of
samples, so the learner (:func:`funcnets.learn.solvers.learners.fit_form`,
with :class:`Passes` for a streamed source, as :func:`funcnets.fit` and
:func:`~funcnets.learn.solvers._fit.fit_streamed` give it) reads the data chunk by chunk, keeps one
chunk's design rows at a time and adds up per-chunk partial sums; memory is
bounded by the chunk size and the ``p x p`` normal matrix, not by ``n``.
The same per-chunk functions run on a Dask cluster
(:mod:`funcnets.learn.distributed`), where the partial sums are combined by a
tree reduction: streaming and distributed fitting are one mechanism, and a
fit of arrays in memory runs the same learner steps on its one chunk
(:class:`~funcnets.learn.solvers.learners.InMemory`: the rows kept, QR where they fit).

Sources (:func:`~funcnets.learn.sources.arrays.as_source`) -- streamed ``data``
given to :func:`funcnets.fit` or ``fit_streamed`` is one of

* a dict name -> array whose arrays are memory-mapped (``np.load(path,
  mmap_mode="r")``, ``np.memmap``) or plain numpy arrays: read ``chunk_rows``
  rows at a time;
* a list (or tuple) of chunk dicts, or a function returning a fresh iterable
  of chunk dicts on every call (each pass over the data calls it once; a
  one-shot generator cannot be read twice and is refused);
* a dict of dask arrays (:mod:`funcnets.learn.distributed`).

The passes over the data: (1) a scan -- number of samples, finiteness, shapes
and the range of every basis argument, on which the bases learn their
domains; (2) the partial normal equations, with the counts of samples per
knot span that the coverage check needs; (3) for an ill-conditioned general
system, one refinement step (``A^T W r``); (4) the errors at the data.  A
progress bar (:mod:`funcnets._progress`) shows each pass.

The result is the :class:`~funcnets.learn.FittedNetwork` that ``fn.fit``
returns on the same data in memory, with the same coefficients up to rounding
(the general path solves the normal equations by Cholesky where the in-memory
fit of a small system uses QR; a system whose condition number exceeds
:data:`~funcnets.learn.lstsq.NORMAL_LIMIT`, which the in-memory fit would
hand to QR on the whole matrix, is refused with the in-memory message).
Gauge values left to the learner (quantiles of a function's arguments) are
found exactly, by histogram passes (:func:`~funcnets.learn.sources.quantile.gauge_point`,
which places the in-memory fit's too).  Not streamed: minimax and L1 fits
(linear programs over all rows), gridded data and quantile knots; for
memory-mapped arrays those fall back to the in-memory fit.

Examples
--------
>>> import numpy as np
>>> import funcnets as fn
>>> from funcnets.bases import Polynomial
>>> from funcnets.learn.chunked import fit_streamed
>>> rng = np.random.default_rng(0)
>>> x1, x2 = rng.random((2, 5000))
>>> data = {"x_1": x1, "x_2": x2, "z": np.exp(x1) + x2**2}
>>> model = fn.models.additive(2)
>>> streamed = fit_streamed(model, data, Polynomial(6), constraints=["f_2(0)"], chunk_rows=1000)
>>> direct = fn.fit(model, data, Polynomial(6), constraints=["f_2(0)"])
>>> bool(np.allclose(streamed.coefficients("f_1"), direct.coefficients("f_1"), atol=1e-10))
True
>>> streamed.diagnostics["n_chunks"], streamed.diagnostics["solver"]
(5, 'cholesky+refined')

A list of chunk dicts (or a function returning one) is read the same way:

>>> chunks = [{k: v[i:i + 2500] for k, v in data.items()} for i in (0, 2500)]
>>> again = fit_streamed(model, chunks, Polynomial(6), constraints=["f_2(0)"])
>>> bool(np.allclose(again.coefficients("f_1"), direct.coefficients("f_1"), atol=1e-10))
True
"""

import functools
import types

import numpy as np

from ...errors import DataError, FitError, ParameterError
from ..fitted import FittedNetwork
from ..form.linear_form import _resolve_bases
from ..form.step4 import free_directions, rank
from ..sources.arrays import CHUNK_ROWS, ArraySource, IterableSource, as_source, is_streamed
from ..sources.protocol import WEIGHTS, ChunkSource, chunk_weights, Range, StreamErrors, Sums, _Trailing, is_dask
from ..tensor import tensor_normal_equations
from ..tensor._block import mean_sums
from .._null_space import dense
from ...bases.bspline_kernels import SplineRows
from .problem import check_finite, check_names, check_rows, check_samples
from .lstsq import MatrixSystem, _gradient, normal_equations, solve_normal, weighted_residuals
from .system import (column_labels, coverage_counts, covered, fix_gauge, resolve_gauge, shuffled_outputs,
                     tensor_constraints)
from .system import FormSystem

__all__ = ["Passes", "ChunkJob", "solve_block", "tensor_gradient", "error_pass", "error_sums", "summarize_errors", "solve_normal",
           "is_streamed", "is_dask", "as_source", "ChunkSource", "ArraySource",
           "IterableSource", "Sums", "Range", "StreamErrors", "CHUNK_ROWS", "WEIGHTS"]


# ------------------------------------------------------------------- the passes
class Passes:
    """A linear-form learner's passes over a streamed source (what :class:`InMemory` is for held data).

    The learner (:func:`funcnets.learn.solvers.learners.fit_form`) runs the
    same steps on either: :meth:`attach` (a scan pass: checks, sizes, ranges;
    the bases learn their domains), :meth:`solve` (the normal-equations pass,
    the coverage check from its span counts, the gauge, the solve) and
    :meth:`errors` (the error pass).
    """

    def __init__(self, problem, source):
        self.problem, self.source, self.form = problem, source, problem.form
        self.job = ChunkJob(problem.form, problem.penalty, problem.numeric, problem.energy)
        self.data = None

    def attach(self):
        spec = self.form.spec
        self.scan = self.source.reduce(self.job.scan, desc=f"{spec.name}: scan")
        self.vector = _check_scan(spec, self.scan)
        self.job.attach(self.problem.bases, self.scan)
        self.n_samples = int(self.scan["n"])

    def solve(self, structured, coverage):
        job, scan = self.job, self.scan
        if structured:
            return solve_block(job, self.source, self.problem.max_condition, (scan["output_sum"], scan["weight_sum"]),
                               coverage)
        return _normal_pass(job, self.source, coverage, self._solve_normal, structured)

    def _solve_normal(self, sums):
        job, source, scan, form = self.job, self.source, self.scan, self.form
        refine = functools.partial(_refinement_pass, job, source)
        resolve_gauge(form, source, scan["ranges"])
        G, h, bb = sums["G"], sums["h"], sums["bb"]
        homogeneous = not sums["rhs_nonzero"]
        null = _root_system(sums["G_null"]) if homogeneous and "G_null" in sums else None
        self._complete_gauge(G, homogeneous)
        C, d = fix_gauge(form, *form.constraint_system(None), _root_system(G), None, homogeneous, null)
        system = job.system(scan["n"], scan["weights"]["zero"] if "weights" in scan else 0)
        return solve_normal(system, G, h, bb, C, d, job.penalty, self.problem.max_condition, refine)

    def _complete_gauge(self, G, homogeneous):
        """The general Step 4 on the summed normal matrix ``G``, before ``fix_gauge``.

        Where the constraints so far fix every direction the data leave free (a
        theorem's model), there is nothing to add, and no pass; else one more
        pass sums the normal matrices of the chunks permuted (``G_any``), which
        tell the gauge from what these data happen to leave free.
        """
        form = self.form
        if not homogeneous:
            N = free_directions(G)
            if rank(form.constraint_system(None)[0] @ N) >= N.shape[1]:
                form.complete_streamed(G, self.scan["ranges"], homogeneous)  # fixed: adds nothing
                return
        G_any = self.source.reduce(self.job.permuted_normal, desc=f"{form.spec.name}: gauge (Step 4)")
        form.complete_streamed(G, self.scan["ranges"], homogeneous, G_any)

    def errors(self, solution):
        """The training errors from one pass (and the rss where the normal equations lost it)."""
        errors, probe = error_pass(self.form, solution.coefficients, self.vector, self.source)
        if solution.rss is None:
            solution.rss = errors["rss"]
        self.diagnostics = {**probe.diagnostics, "n_chunks": int(self.scan["chunks"]), "streamed": True}
        return summarize_errors(self.form, errors)


def _check_scan(spec, scan):
    check_finite(spec, scan["nonfinite"], {k: (scan["n"], *t.shape) for k, t in scan["trailing"].items()})
    check_samples(spec, scan["n"])
    if "weights" in scan:
        scan["weights"].check("fit", "sample")
    return {name: bool(scan["trailing"][name].shape) for name in spec.outputs}

def _root_system(G):
    """A ``p x p`` row system ``R`` with ``R^T R = G``: the summed normal equations as rows.

    For the solver's helpers that read a system's rows (``gauge_rows`` finds the
    free directions from ``R^T R``).
    """
    evals, evecs = np.linalg.eigh(G)
    R = np.sqrt(np.maximum(evals, 0.0))[:, None] * evecs.T
    return MatrixSystem(R, np.zeros((len(G), 1)))


def _refinement_pass(job, source, coef):
    return source.reduce(_threaded(job.gradient, coef, threads=job.tensor_path), desc=f"{job.label}: refine")


def solve_block(job, source, max_condition, mean=None, coverage=False):
    """A tensor block from one pass over ``source`` (its normal equations summed over the chunks,
    in threads), solved: the streamed ``fn.fit``'s (:class:`Passes`) and every solve of a surface
    on streamed points (:class:`funcnets.surface.learner.SurfaceLearner`).

    ``job``: the block's :class:`ChunkJob`; ``mean``: the output's summed ``(total, weight)``,
    taken out of a penalized solve as in memory (:meth:`~funcnets.learn.tensor.TensorBlock.centred`);
    ``coverage``: count the points per knot span, for :func:`~funcnets.learn.solvers.system.covered`.
    """
    form, tensor = job.form, job.form.tensor
    job.shift = None if job.penalty is None or mean is None else tensor.shift(form, *mean)
    refine = functools.partial(_refinement_pass, job, source)
    return _normal_pass(job, source, coverage, lambda sums: job.solve_tensor(sums["normal"], max_condition, refine))


def _normal_pass(job, source, coverage, solve, structured=True):
    """The normal-equations pass over ``source`` (a tensor block's in threads), then ``solve(sums)``
    after the check of the summed span counts (``coverage``: :func:`covered`)."""
    job.coverage = coverage
    sums = source.reduce(_threaded(job.normal, threads=structured), desc=f"{job.label}: normal equations")
    counts = (lambda keys: {k: c for k, c in sums["counts"].items() if k in keys}) if coverage else None
    return covered(job.form, counts, lambda: solve(sums), structured)


def _threaded(step, *args, threads=True):
    """``step(*args, chunk)`` as one pass's function; ``threads``: safe to run on the chunks in threads."""
    func = functools.partial(step, *args)
    func.threadsafe = threads  # (funcnets.learn.sources.protocol.in_order)
    return func


# ------------------------------------------------------------- per-chunk work
class ChunkJob:
    """What every pass computes on one chunk; picklable, so that it runs on Dask workers too."""

    def __init__(self, form, penalty, numeric=None, energy=2, output=None, label=None):
        self.form, self.penalty, self.numeric, self.energy = form, penalty, numeric, energy
        self.shift = None  # the tensor output's mean, taken out of a penalized solve (set after the scan)
        self.coverage = False  # whether the normal-equations pass counts the data under each basis
        self.tensor_path = form.tensor is not None
        self.names = list(form.spec.inputs) + list(form.spec.outputs)
        # the chunks' column of the tensor output ("X": a surface's points), and the progress bars' name
        self.output = output or (form.tensor.output if self.tensor_path else None)
        self.label = label or form.spec.name

    # -- pass 1: scan ---------------------------------------------------------------
    def scan(self, chunk):
        spec = self.form.spec
        check_names(spec, chunk, allowed=(WEIGHTS,))
        n = check_rows(spec, chunk, " in one chunk")
        out = Sums(n=n, chunks=1, nonfinite=Sums(), trailing=Sums(), ranges=Sums())
        for name in self.names:
            out["nonfinite"][name] = int(np.sum(~np.isfinite(chunk[name])))
            out["trailing"][name] = _Trailing(name, chunk[name].shape[1:])
        if WEIGHTS in chunk:
            out["weights"] = chunk_weights(chunk, n, "fit", "sample")
        if sum(out["nonfinite"].values()) == 0:
            out["ranges"] = self._ranges(chunk)
            if self.tensor_path:  # for the output's (weighted) mean, taken out before a penalized solve
                out["output_sum"], out["weight_sum"] = mean_sums(chunk[self.form.tensor.output],
                                                                 chunk.get(WEIGHTS))
        return out

    def _ranges(self, chunk):
        form = self.form
        values = form.argument_values(chunk) if form.functions else {}
        values.update(form.given_argument_values(chunk) if form.given_keys() else {})
        return Sums({key: Range.of(v) for key, v in values.items() if np.size(v)})

    def attach(self, bases, scan):
        """Resolve the bases and learn their domains from the scanned ranges."""
        form = self.form
        learned, given = _resolve_bases(form, bases)
        ranges = scan["ranges"]
        fitted = {}
        for name, basis in {**learned, **given}.items():
            if basis.is_fitted and name in given:
                fitted[name] = basis
                continue
            if getattr(basis, "knots_spec", None) == "quantile" and not basis.is_fitted:
                raise ParameterError(
                    f"The basis of '{name}' places its knots at quantiles of the data, which a "
                    f"streamed fit does not hold; give the basis knots=array or 'uniform'. Got "
                    f"{basis!r}.")
            rng = ranges.get(name)
            fitted[name] = basis.fitted(np.zeros(0) if rng is None else np.array([rng.lo, rng.hi]))
        form.attach_bases(fitted, {}, refit=False)

    # -- pass 2: normal equations ---------------------------------------------------------
    def normal(self, chunk):
        out = Sums(counts=coverage_counts(self.form, _data(chunk)) if self.coverage else Sums())
        if self.tensor_path:
            values = chunk[self.output] if self.shift is None else self.shift.remove(chunk[self.output])
            Bs, Bt = self.form.tensor.design(self.form, chunk).scattered  # the block's TensorNormal
            out["normal"] = tensor_normal_equations(Bs, Bt, values, chunk.get(WEIGHTS))
            return out
        system, weights = _form_system(self.form, chunk)
        out["G"], out["h"], out["bb"] = normal_equations(system, weights)
        out["rhs_nonzero"] = not self.form.rhs_is_zero(_data(chunk))
        if not out["rhs_nonzero"] and any(self.form.automatic):
            # a homogeneous system's gauge is what the design with shuffled outputs leaves
            # free (funcnets.learn.gauge); shuffled within the chunk, the same on any worker
            out["G_null"], _, _ = normal_equations(shuffled_outputs(self.form, _data(chunk)), weights)
        return out

    def permuted_normal(self, chunk):
        """The normal matrix of the chunk with every input and output permuted on its own: what
        it leaves free is a gauge, not a coincidence of these data (the general Step 4,
        :mod:`funcnets.learn.form.step4`).  Rows of weight 0 are no data, as in memory: they are
        left out before the permutation (which would give their weights to other rows)."""
        data, w = _data(chunk), chunk.get(WEIGHTS)
        if w is not None:
            kept = np.flatnonzero(np.asarray(w) > 0)
            data = {name: np.asarray(v)[kept] for name, v in data.items()}
        return normal_equations(FormSystem(self.form, self.form.permuted(data)))[0]

    def system(self, n, zero_weights=0):
        """What the solver's messages need to know of the system (``n_data_rows``: the rows
        of positive weight, GCV's n)."""
        form = self.form
        outputs = len(form.spec.outputs)
        return types.SimpleNamespace(name=form.spec.name, labels=column_labels(form),
                                     n_rows=n * outputs, n_data_rows=(n - zero_weights) * outputs,
                                     n_columns=form.n_columns, blocks=form.blocks)

    def solve_tensor(self, normal, max_condition, refine):
        """Solve the summed tensor normal equations; refine once as the in-memory solver does.

        ``refine(coef)`` is a pass over the data returning ``A^T W r`` in the
        solver's natural order ``(M N, d)``.
        """
        form, tensor = self.form, self.form.tensor
        shape = {tensor.output: np.empty((0,) if normal.scalar else (0, normal.h.shape[1]))}
        return tensor.solve_normal(form, normal, max_condition, self.penalty,
                                   tensor_constraints(form, self.numeric, shape, False), self.energy, self.shift,
                                   lambda c: refine(tensor.columns(form, c)))  # a pass, if it refines

    # -- pass 3: refinement -------------------------------------------------------------
    def gradient(self, coef, chunk):
        if self.tensor_path:  # (M N, d), natural order i * N + j
            tensor = self.form.tensor
            design = tensor.design(self.form, chunk)  # built once: for the prediction and the gradient
            values = np.asarray(chunk[self.output], dtype=float)
            residual = values.reshape(len(values), -1) - tensor.predict(self.form, coef, chunk, design=design)
            Bs, Bt = design.scattered
            if isinstance(Bs, SplineRows):  # compiled rows: their kernel's sums (with the Gram) take half
                return tensor_normal_equations(Bs, Bt, residual, chunk.get(WEIGHTS)).h  # the time of matrices
            return tensor_gradient(Bs, Bt, residual, chunk.get(WEIGHTS))
        system, weights = _form_system(self.form, chunk)
        return _gradient(system, coef, weights)


def tensor_gradient(Bs, Bt, residual, weights=None):
    """``A^T W r`` ``(M N, d)``, natural order ``i * N + j``, of a chunk's tensor rows: row ``r`` of
    ``A`` is ``Bs[r] (x) Bt[r]`` (``Bs (n, M)`` sparse or dense, ``Bt (n, N)``), ``residual (n, d)``,
    ``weights (n,)`` or None.

    The refinement pass of a tensor block (:meth:`ChunkJob.gradient`) and of the
    size sweep (:mod:`funcnets.surface.sweep`), from the design matrices alone:
    no learner's form, no Gram matrix.  (Where a chunk's rows are the compiled
    kernels' :class:`~funcnets.bases.bspline_kernels.SplineRows`, the streamed
    pass keeps their accumulation: building scipy's matrices for this product
    costs twice as much, 40 ms against 17 ms on 65536 rows.)
    """
    r = np.asarray(residual, dtype=float)
    if weights is not None:
        r = r * np.asarray(weights, dtype=float)[:, None]
    M, Bt = Bs.shape[1], dense(Bt)
    return np.stack([np.asarray(Bs.T @ (Bt * r[:, [k]])) for k in range(r.shape[1])], axis=-1).reshape(
        M * Bt.shape[1], -1)


def error_pass(form, coef, vector, source, output=None, label=None):
    """The error pass over ``source`` (arrays in memory: one chunk): the summed :func:`error_sums`
    and the network of coefficients ``coef`` that predicted them (an implicit output's errors);
    ``output``, ``label``: as :class:`ChunkJob`'s (a surface's points: ``"X"``)."""
    probe = FittedNetwork(form, coef, {}, vector)
    sums = functools.partial(error_sums, form, probe, output=output)
    sums.threadsafe = form.tensor is not None  # a tensor block's, in threads (protocol.in_order)
    return source.reduce(sums, desc=f"{label or form.spec.name}: errors"), probe


def error_sums(form, fitted, chunk, output=None):
    """The error pass's partial sums on one chunk: residuals, weighted rss, predictions.

    One chunk in memory gives the in-memory fit its training errors
    (:func:`summarize_errors`), as the chunks of a streamed source do.
    """
    coef = fitted._coef
    if form.tensor is not None:  # the block's own errors (its solve always gives the rss)
        data = chunk if output is None else {**chunk, form.tensor.output: chunk[output]}
        return Sums(tensor=form.tensor.errors(form, coef, data, False, stats=StreamErrors()))
    n = len(chunk[form.spec.inputs[0]])
    out = Sums(rss=0.0, residual=Sums())
    system, weights = _form_system(form, chunk)
    for rows, r, rss in weighted_residuals(system, coef, weights):
        name = form.outputs[rows.start // n].name
        out["residual"] = out["residual"] + Sums({name: StreamErrors.of(r.ravel()[:, None])})
        out["rss"] = out["rss"] + rss
    if not all(o.explicit for o in form.outputs):
        out["prediction"] = _prediction_errors(fitted, chunk)
    return out


def summarize_errors(form, errors):
    """The training errors from the summed :func:`error_sums`: output -> ``{"rmse", "mae", "max"}``."""
    if "tensor" in errors:
        return {form.tensor.output: errors["tensor"].summary()}
    prediction = errors.get("prediction")
    if prediction is not None and "failed" not in prediction:
        return {name: stats.basic() for name, stats in prediction.items()}
    residual = {name: stats.basic() for name, stats in errors["residual"].items()}
    if prediction is not None:  # an implicit output whose function could not be inverted
        residual = {name: {**stats, "residual": True} for name, stats in residual.items()}
    return residual


def _prediction_errors(fitted, chunk):
    try:
        pred = fitted.predict(**{k: chunk[k] for k in fitted.input_names})
    except (FitError, DataError):
        return Sums(failed=1)
    pred = pred if isinstance(pred, dict) else {fitted.output_names[0]: pred}
    return Sums({name: StreamErrors.of(np.ravel(chunk[name] - p)[:, None]) for name, p in pred.items()})


def _form_system(form, chunk):
    """The chunk's rows of the general system and their weights (one a sample and output)."""
    w = chunk.get(WEIGHTS)
    return FormSystem(form, _data(chunk)), None if w is None else np.tile(w, len(form.spec.outputs))


def _data(chunk):
    return {k: v for k, v in chunk.items() if k != WEIGHTS}
