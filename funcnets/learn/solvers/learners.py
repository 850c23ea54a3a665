"""The learners of linear forms, and the vocabulary every learner shares.

A learner is a rule in the sense of the simplifier's theorems
(:mod:`funcnets.simplify.base`): :meth:`Learner.matches` looks at a checked
:class:`~funcnets.learn.problem.Problem` and says whether this learner
solves it, :meth:`Learner.fit` solves it into a
:class:`~funcnets.learn.fitted.FittedNetwork`.  The one ordered tuple of
learners is :data:`funcnets.learn.registry.REGISTRY`; no learner calls the
public :func:`funcnets.fit` (one that reduces its problem to another hands
the derived problem to the learner that solves it).

The three learners here solve the model's linear form
(:mod:`funcnets.learn.linear_form`):

* :class:`TensorBlockLeastSquares`: a single tensor-product block
  ``sum_ij P_ij f_i(s) f*_j(t)`` by the structured solver
  (:meth:`~funcnets.learn.tensor_block.TensorBlock.solve`), with the general
  QR solve as its fallback when the normal equations are too ill-conditioned;
* :class:`LinearProgram`: minimax (Chebyshev) and L1 by linear programming
  (:mod:`funcnets.learn.lp`);
* :class:`GeneralLeastSquares`: constrained (optionally penalized) least
  squares on the assembled rows (:mod:`funcnets.learn.lstsq`), refined in the
  outputs' own units when an outer function was inverted
  (:mod:`funcnets.learn.nonlinear`).

The other two learners live with their models: rank-limited sums of products
(:class:`funcnets.learn.rank.RankLimited`) and variable projection for
constants that multiply unknown functions
(:class:`funcnets.learn.projection.VariableProjection`).
"""

import abc
import functools

import numpy as np

from ...errors import DataError, ParameterError
from ..fitted import FittedNetwork
from .lp import solve_lp
from .lstsq import solve_lstsq
from .nonlinear import refine
from ..smoothing._penalty import penalty_matrix
from .streamed import Passes, error_pass, summarize_errors
from ..sources.arrays import ArraySource
from .system import (FormSystem, check_enough_data, coverage_counts, covered, diagnostics, expand_grid,
                     fix_gauge, n_samples, resolve_gauge, shuffled_outputs, tensor_constraints)

__all__ = ["Learner", "TensorBlockLeastSquares", "LinearProgram", "GeneralLeastSquares",
           "REFINE_LIMIT", "fit_form", "InMemory"]

#: Largest dense Jacobian (entries) for which fit refines an inverted outer function itself.
REFINE_LIMIT = 4_000_000


class Learner(abc.ABC):
    """Base class of the registered learners.

    Subclasses set ``name``, say in :meth:`matches` which checked problems
    they solve and solve them in :meth:`fit`.  ``thin_plate`` says whether the
    learner takes a ``roughness=`` other than the default (only a tensor
    block's penalty is a thin-plate energy); ``streams`` whether the streamed
    fit (:mod:`funcnets.learn.chunked`) can learn its problems chunk by chunk
    -- a learner that cannot says why in :meth:`refuse_streamed`.
    """

    name = "learner"
    thin_plate = False
    streams = True

    @abc.abstractmethod
    def matches(self, problem):
        """Whether this learner solves ``problem`` (a :class:`~funcnets.learn.problem.Problem`)."""

    @abc.abstractmethod
    def fit(self, problem, source=None):
        """The :class:`~funcnets.learn.fitted.FittedNetwork` of ``problem``.

        ``source``: None for the problem's own arrays in memory, or the
        :class:`~funcnets.learn.sources.protocol.ChunkSource` of a streamed
        fit (then ``problem.data`` is None), which only a learner that
        ``streams`` is given.
        """

    def refuse_streamed(self, problem):
        """Raise the error that says why ``problem`` cannot be streamed (streams: nothing).

        A learner that keeps its rows names itself in :meth:`learned_as`.
        """
        if not self.streams:
            raise DataError(
                f"'{problem.name}' is learned {self.learned_as(problem)}, which needs its data in "
                "memory. Pass a dict of numpy arrays (read the chunks and concatenate them).")

    def learned_as(self, problem):
        """How this learner learns ``problem``, for the message of :meth:`refuse_streamed`."""
        return f"by {self.name}"

    def __repr__(self):
        return f"{type(self).__name__}()"


class _FormLearner(Learner):
    """A learner of the model's linear form: :func:`fit_form`, on the block's structure or not."""

    structured = False

    def fit(self, problem, source=None):
        return fit_form(problem, source, self.structured)


class TensorBlockLeastSquares(_FormLearner):
    """A single tensor-product block by least squares, never forming its ``n x (M N)`` design.

    Matches least squares on a model whose linear form is one block
    ``sum_ij P_ij f_i(s) f*_j(t)`` (:attr:`LinearForm.tensor`), on scattered
    or gridded data, with constraints on its constants and a thin-plate penalty.
    """

    name = "tensor_block"
    thin_plate = structured = True

    def matches(self, problem):
        return problem.method == "lstsq" and problem.tensor is not None

    @staticmethod
    def solve(problem, data, weights=None, design=None, constraints=None):
        """The block's least squares on ``data`` for the checked ``problem``: the step :meth:`fit` runs.

        An iteration that keeps the problem and changes its data (the
        foot-point rounds of :mod:`funcnets.surface.learner`, on new ``(s, t)``)
        calls this again instead of ``fn.fit``.  ``design``: the block's
        matrices on ``data`` when already built; ``constraints``: ``(C, d)`` on
        the constants.
        """
        form = problem.form
        return form.tensor.solve(form, data, weights, problem.grid, problem.max_condition, design,
                                 problem.penalty, constraints, problem.energy)


class LinearProgram(_FormLearner):
    """Minimax (Chebyshev) or least absolute deviations, by linear programming.

    Matches ``method="minimax"`` or ``"l1"`` on any linear form; the rows are
    assembled in memory (a linear program reads them all at once).
    """

    name = "linear_program"
    streams = False

    def matches(self, problem):
        return problem.method in ("minimax", "l1")

    def refuse_streamed(self, problem):
        raise ParameterError(
            f"The 'method' parameter of fit must be 'lstsq' for streamed data (minimax and L1 are "
            f"linear programs over all rows at once). Got {problem.method!r} instead; load the data "
            "into memory for those.")


class GeneralLeastSquares(_FormLearner):
    """Constrained, optionally penalized least squares on the rows of any linear form.

    Matches every least-squares problem (the last learner tried); an output
    learned through an inverted outer function is refined in its own units.
    """

    name = "general_least_squares"

    def matches(self, problem):
        return problem.method == "lstsq"


def fit_form(problem, source, structured):
    """Solve the problem's linear form from its source: the steps of every linear-form learner.

    ``source`` is None for the problem's own arrays in memory (one chunk:
    :class:`InMemory` keeps the rows and may solve them by QR), or a
    :class:`~funcnets.learn.sources.protocol.ChunkSource` of streamed data
    (:class:`~funcnets.learn.solvers.streamed.Passes`: one pass per step, the
    normal equations summed over the chunks).  Either way: the bases learn
    their domains, the same checks run, the gauge is fixed, the system is
    solved by the tensor block's structured solver or the general one, and
    the errors are taken at the data.
    """
    form, method, penalty = problem.form, problem.method, problem.penalty
    rows = InMemory(problem, structured) if source is None else Passes(problem, source)
    rows.attach()
    held = structured and (penalty is not None or problem.numeric is not None
                           or bool(form.constraint_relations))
    if not held:  # a penalty or constraints may determine functions that see no data
        check_enough_data(form, rows.n_samples)
    solution = rows.solve(structured, coverage=penalty is None and not held)
    errors = rows.errors(solution)
    coef = np.asarray(solution.coefficients, dtype=float)
    report = {**diagnostics(form, solution, method, rows.data), **rows.diagnostics}
    fitted = FittedNetwork(form, coef, report, rows.vector, training_errors=errors)
    if (source is None and method == "lstsq" and penalty is None and form.tensor is None
            and _refinable(form, coef, rows.data)):
        fitted = refine(fitted, rows.data, rows.weights)  # least squares in the outputs' own units
    return fitted


class InMemory:
    """A linear-form learner's steps on the problem's arrays held in memory (see :func:`fit_form`)."""

    diagnostics, design = {}, None  # a tensor block's design, once built: for the solve and the errors

    def __init__(self, problem, structured):
        self.problem, self.form, self.structured = problem, problem.form, structured
        self.data, self.weights, self.grid = problem.data, problem.weights, problem.grid
        self.vector = problem.vector
        if self.grid and not structured:
            self.data, self.weights = expand_grid(self.data, self.weights, self.form.tensor.inputs,
                                                    problem.spec.outputs[0])
            self.grid = False

    def attach(self):
        form, data, tensor = self.form, self.data, self.form.tensor
        if self.structured and self.grid:
            (s, t), (fam_s, fam_t) = tensor.inputs, tensor.families
            form.attach_bases(self.problem.bases, {}, given_values={fam_s: data[s], fam_t: data[t]})
        else:
            form.attach_bases(self.problem.bases, data)
        self.n_samples = n_samples(data, self.grid)

    def solve(self, structured, coverage):
        counts = functools.partial(coverage_counts, self.form, self.data) if coverage else None
        return covered(self.form, counts, self._solve_structured if structured else self._solve_rows, structured)

    def _solve_rows(self):
        """The general solve on the assembled rows: least squares (QR, penalized) or a linear program."""
        problem, form, data, weights = self.problem, self.form, self.data, self.weights
        resolve_gauge(form, self._one_chunk())
        system = FormSystem(form, data)
        row_weights = None if weights is None else np.tile(weights, len(form.spec.outputs))
        homogeneous = form.n_columns > 0 and form.rhs_is_zero(data)  # nothing to learn: z = 2 on z = 2 fits
        C, d = fix_gauge(form, *form.constraint_system(data, weights), system, row_weights, homogeneous,
                         shuffled_outputs(form, data) if homogeneous else None)
        if problem.method != "lstsq":
            return solve_lp(*system.full(), C, d, row_weights, problem.method, form.spec.name)
        P = penalty_matrix(form.blocks, form.n_columns) if problem.penalty is not None else None
        return solve_lstsq(system, C, d, row_weights, problem.penalty, P, problem.max_condition)

    def _solve_structured(self):
        """The block's own dispatch (it falls back to QR where that can help)."""
        problem, form, data = self.problem, self.form, self.data
        self.design = form.tensor.design(form, data)
        return TensorBlockLeastSquares.solve(problem, data, self.weights, self.design,
                                             tensor_constraints(form, problem.numeric, data, self.grid))

    def errors(self, solution):
        """The errors at the data: the tensor block's own, or the error pass on the one chunk."""
        form, coef = self.form, np.asarray(solution.coefficients, dtype=float)
        if form.tensor is not None:
            return solution.errors or form.tensor.errors(form, coef, self.data, self.grid,
                                                         design=self.design)
        return summarize_errors(form, error_pass(form, coef, self.vector, self._one_chunk())[0])

    def _one_chunk(self):
        return ArraySource(self.data, chunk_rows=max(self.n_samples, 1))


def _refinable(form, coef, data):
    """An output learned through an inverted outer function, small enough for a dense Jacobian."""
    if coef.shape[1] != 1 or not any(o.transform is not None for o in form.outputs):
        return False
    return form.n_rows(data) * form.n_columns <= REFINE_LIMIT
