"""Least squares with linear equality constraints, without explicit inverses.

Solves ::

    minimize  sum_r w_r |A_r a - b_r|^2  (+ lam * a^T P a)   subject to  C a = d

for one or several right-hand sides ``b`` (columns share every factorization:
the x, y, z coordinates of surface points cost one solve).

**Constraints: null-space method.**  ``a = a_p + Z y`` with ``Z`` an
orthonormal basis of the null space of ``C`` and ``a_p`` a particular
solution (:func:`null_space`, the learner's one reduction); dependent constraints are detected
(rank of ``C``), inconsistent ones raise :class:`~funcnets.errors.ConstraintError`.

**The reduced problem** is solved by

- ``"qr"``: pivoted QR of ``A Z`` (accurate to ``cond(A) * eps``), used when
  the system is small enough to hold densely (at most ``QR_LIMIT`` entries); or
- ``"cholesky"``: the normal equations accumulated over row chunks (the
  design matrix is never held whole) and solved by the one solve of
  penalized, constrained normal equations
  (:mod:`funcnets.learn.tensor._equations`, its null-space back-end: the
  tensor block's solve is its augmented one), refined once on the residual
  when ``cond(A Z) > REFINE_ABOVE``.  Beyond ``NORMAL_LIMIT`` the normal
  equations lose too many digits and the solver falls back to QR (for design
  matrices up to ``QR_FALLBACK_LIMIT`` entries; beyond, it refuses).

Rank and 2-norm condition number of ``A Z`` are reported (singular values of
the QR factor ``R``, or square roots of the eigenvalues of the normal
matrix).  A system whose condition number exceeds ``max_condition`` raises
:class:`~funcnets.errors.SingularSystemError` whose message gives the
condition number and the blocks of unknowns that the data do not determine.

Examples
--------
>>> import numpy as np
>>> from funcnets.learn.lstsq import MatrixSystem, solve_lstsq
>>> A = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
>>> b = np.array([1.0, 2.0, 3.0])
>>> sol = solve_lstsq(MatrixSystem(A, b))
>>> np.round(sol.coefficients.ravel(), 12), sol.rank
(array([1., 2.]), 2)

With the constraint ``a_0 = a_1``:

>>> sol = solve_lstsq(MatrixSystem(A, b), C=np.array([[1.0, -1.0]]), d=np.array([0.0]))
>>> np.round(sol.coefficients.ravel(), 12)
array([1.5, 1.5])
"""

import numpy as np
import scipy.sparse as sp

from ...errors import FitError
from .._null_space import dense, normal_rss, null_space
from ..solution import (CHUNK_ROWS, MAX_CONDITION, NORMAL_LIMIT, QR_FALLBACK_LIMIT, QR_LIMIT,  # noqa: F401
                        REFINE_ABOVE, Solution)
from ..smoothing._penalty import penalty_matrix
from ..smoothing._search import NormalEquations, choose_weight, weight_scale
from ..smoothing._solve import edf, gcv_score, reported_gcv
from ..tensor._equations import NullSpace, Solved, factorize, refine
from ..tensor._result import qr_lstsq, undetermined

__all__ = ["Solution", "MatrixSystem", "solve_lstsq", "solve_penalized", "solve_normal", "null_space", "normal_equations",
           "weighted_residuals", "QR_LIMIT", "QR_FALLBACK_LIMIT", "NORMAL_LIMIT", "REFINE_ABOVE", "MAX_CONDITION",
           "CHUNK_ROWS"]

class MatrixSystem:
    """A residual system ``A a = b`` held in memory (dense or scipy.sparse ``A``).

    Any object with ``n_rows``, ``n_columns``, ``labels``, ``full()`` and
    ``chunks()`` (yielding ``(rows, A_chunk, b_chunk)``) can be solved; the
    learner passes one that assembles chunks from a linear form on demand.
    """

    def __init__(self, A, b, labels=None, name="system", chunk_rows=CHUNK_ROWS):
        self.A = A if sp.issparse(A) else np.asarray(A, dtype=float)
        b = np.asarray(b, dtype=float)
        self.b = b[:, None] if b.ndim == 1 else b
        self.n_rows, self.n_columns = self.A.shape
        self.n_rhs = self.b.shape[1]
        self.labels = list(labels) if labels is not None else [f"a[{j}]" for j in range(self.n_columns)]
        self.name = name
        self.chunk_rows = chunk_rows

    def full(self):
        return self.A, self.b

    def chunks(self):
        for lo in range(0, self.n_rows, self.chunk_rows):
            rows = slice(lo, min(lo + self.chunk_rows, self.n_rows))
            yield rows, self.A[rows], self.b[rows]


def normal_equations(system, weights=None):
    """Accumulate ``G = A^T W A``, ``h = A^T W b`` and ``bb = diag(b^T W b)`` over row chunks."""
    p = system.n_columns
    G, h, bb = np.zeros((p, p)), 0.0, 0.0
    for rows, A, b in system.chunks():
        Aw, bw = A, b
        if weights is not None:
            w = weights[rows][:, None]
            Aw, bw = (A.multiply(w).tocsr() if sp.issparse(A) else A * w), b * w
        G += dense(Aw.T @ A)
        h, bb = h + np.asarray(Aw.T @ b), bb + np.einsum("ij,ij->j", bw, b)
    return G, h, bb


def solve_lstsq(system, C=None, d=None, weights=None, penalty=None, penalty_matrix=None,
                max_condition=MAX_CONDITION, method="auto"):
    """Solve the (weighted, constrained, optionally penalized) least-squares problem.

    Parameters
    ----------
    system : MatrixSystem or compatible
        The equations.
    C, d : arrays, optional
        Equality constraints ``C a = d`` (``d`` broadcast over right-hand sides).
    weights : (n_rows,) array, optional
        Nonnegative weights of the squared residuals.
    penalty : None, float or "gcv"
        Weight of ``a^T P a`` (``"gcv"``: chosen by generalized cross-validation).
    penalty_matrix : (p, p) array
        ``P`` (see :mod:`funcnets.learn.penalty`).
    method : "auto", "qr" or "cholesky"
        Force a path (mainly for tests); "auto" picks as described in the module docstring.
    """
    reduction = null_space(C, d, system.n_columns, _n_rhs(system))
    if weights is not None:
        weights = np.asarray(weights, dtype=float)
    qr = method == "qr" or (method == "auto" and system.n_rows * system.n_columns <= QR_LIMIT)
    if penalty is None and qr and reduction[2] < system.n_columns:  # (constraints fixing all: _summed)
        return _qr(system, reduction, weights, max_condition)
    G, h, bb = normal_equations(system, weights)
    rows = None
    if method == "auto":  # beyond NORMAL_LIMIT the normal equations lose too many digits: QR
        rows = lambda factor, Gr: _qr_fallback(system, reduction, weights, max_condition, factor, Gr)  # noqa: E731
    n_data = system.n_rows if weights is None else int(np.count_nonzero(weights))  # weight 0: not data
    data_rss = (lambda coef: _data_rss(system, coef, weights))  # noqa: E731
    sol = _summed(system, G, h, bb, reduction, penalty, penalty_matrix, max_condition, n_data,
                  lambda coef: _gradient(system, coef, weights), rows, data_rss)
    if sol.rss is None:
        sol.rss = data_rss(sol.coefficients)
    return sol


def solve_normal(system, G, h, bb, C=None, d=None, penalty=None, max_condition=MAX_CONDITION,
                 refine=None):
    """Solve summed normal equations as :func:`solve_lstsq` does (its Cholesky branch).

    ``G = A^T W A``, ``h = A^T W b``, ``bb = diag(b^T W b)`` already summed
    (over the chunks of a streamed source).  A system whose condition number
    exceeds :data:`NORMAL_LIMIT` (where the in-memory solver falls back to QR
    on the whole matrix) is refused.  ``system`` names the problem (``name``,
    ``labels``, ``n_rows``, ``n_columns``) for messages; ``refine(coef)``,
    when given, returns ``A^T W (b - A coef)`` (one more pass over the data)
    for the refinement step of an ill-conditioned system.  The returned
    Solution's ``rss`` is None where the normal equations cannot give it reliably.
    """
    reduction = null_space(C, d, G.shape[0], h.shape[1])
    P = None if penalty is None else penalty_matrix(system.blocks, system.n_columns)
    return _summed(system, G, h, bb, reduction, penalty, P, max_condition, getattr(system, "n_data_rows", None),
                   refine)


def _summed(system, G, h, bb, reduction, penalty, P, max_condition, n_data, gradient, rows=None, data_rss=None):
    """The summed normal equations solved, penalized (:func:`solve_penalized`) or not (:func:`_cholesky`);
    where the constraints fix every coefficient, their solution (``data_rss(coef)``: its rss from the rows)."""
    coef, n_constraints = reduction[0], reduction[2]
    if n_constraints == G.shape[0]:
        rss = data_rss(coef) if data_rss is not None else _normal_rss(G, h, bb, coef)
        return Solution(coef, 0, 1.0, 0, n_constraints, "constraints", rss, system.n_rows)
    if penalty is not None:
        return solve_penalized(system, G, h, bb, *reduction, penalty, P, max_condition, n_data, data_rss)
    return _cholesky(system, G, h, bb, reduction, min(max_condition, NORMAL_LIMIT), gradient, rows)


def _cholesky(system, G, h, bb, reduction, limit, gradient, rows=None):
    """The null-space back-end of the one solve (:class:`~funcnets.learn.tensor._equations.NullSpace`),
    refined once above :data:`REFINE_ABOVE` (``gradient(coef)``: ``A^T W (b - A coef)``); a system beyond
    ``limit`` goes to ``rows(factor, Gr)`` (in memory: QR), else is refused."""
    problem = NullSpace(G, h, bb, reduction)
    solved = problem.solve(0.0, limit, lambda factor, Gr: _singular(
        system, Gr, problem.Z, factor.condition, factor.rank, problem.n_free), rows)
    if not isinstance(solved, Solved):
        return solved
    coef, factor, name = solved.coefficients, solved.factor, "cholesky"
    if factor.condition > REFINE_ABOVE and gradient is not None:
        coef, _ = refine(solved, G, gradient(coef))
        name = "cholesky+refined"
    return Solution(coef, factor.rank, factor.condition, problem.n_free, problem.n_constraints, name,
                    _normal_rss(G, h, bb, coef), system.n_rows)


def _qr_fallback(system, reduction, weights, max_condition, factor, Gr):
    if system.n_rows * system.n_columns > QR_FALLBACK_LIMIT:
        raise _singular(system, Gr, reduction[1], factor.condition, factor.rank, Gr.shape[0],
                        advice="(The system is too large to fall back to QR.) ")
    return _qr(system, reduction, weights, max_condition)


# -- paths ---------------------------------------------------------------------------
def _qr(system, reduction, weights, max_condition):
    a_p, Z, n_constraints = reduction
    A, b = system.full()
    A = dense(A)
    y, residual, rank, condition, R, piv = qr_lstsq(A if Z is None else A @ Z, b - A @ a_p, weights)  # the tensor's
    n_free = system.n_columns - n_constraints
    if condition > max_condition or y is None:
        raise _singular(system, R, Z, condition, rank, n_free, piv=piv)
    coef = a_p + (y if Z is None else Z @ y)
    return Solution(coef, rank, condition, n_free, n_constraints, "qr", np.einsum("ij,ij->j", residual, residual),
                    system.n_rows)


def solve_penalized(system, G, h, bb, a_p, Z, n_constraints, penalty, P, max_condition, n_data,
                    data_rss=None):
    """The penalized least-squares solve of summed normal equations, in memory or streamed.

    ``G, h, bb`` are ``A^T W A``, ``A^T W b``, ``diag(b^T W b)``; ``a_p, Z``
    the constraints' particular solution and null space (:func:`null_space`);
    ``penalty`` a weight or ``"gcv"``, searched by
    :func:`funcnets.learn.tensor_gcv.choose_weight` (the search of every
    learner) on the problem reduced to the null space by
    :func:`~funcnets.learn.tensor_gcv.reduce_penalized`; ``n_data`` the
    number of rows of positive weight (GCV's ``n``).  ``data_rss(coef)``, when
    given, recomputes the residual sum of squares from the data where the
    normal equations cannot give it reliably.  The Solution carries the
    weight, its edf ``trace((G + lam P)^-1 G)`` and the GCV score of the
    fit returned.
    """
    problem = NullSpace(G, h, bb, (a_p, Z, n_constraints), P)
    Gr, Pr = problem.G, problem.P
    _check_penalty_reaches(system, Gr, Pr, Z)
    if penalty == "gcv":
        lam, _ = choose_weight(NormalEquations(Gr, problem.h, problem.bb, n_data), Pr)
    else:
        lam = float(penalty)
    solved = problem.solve(lam, max_condition, lambda factor, A: _singular(
        system, A, Z, factor.condition, factor.rank, Gr.shape[0], advice=_PENALTY_ADVICE))
    coef, factor = solved.coefficients, solved.factor
    dof = edf(Gr, None, factor.solve)
    rss = _normal_rss(G, h, bb, coef)
    if rss is None:
        rss = data_rss(coef) if data_rss is not None else np.maximum(normal_rss(G, h, bb, coef), 0.0)
    sol = Solution(coef, factor.rank, factor.condition, Gr.shape[0], n_constraints, "penalized-cholesky", rss,
                   system.n_rows, penalty=lam, edf=float(dof))
    sol.gcv = reported_gcv(gcv_score(n_data, np.sum(rss), dof))
    return sol


_PENALTY_ADVICE = ("A penalty cannot choose among coefficients that give the same fit (a gauge): "
                   "it only smooths what the data determine. ")


def _check_penalty_reaches(system, Gr, Pr, Z):
    """A penalized system whose free directions the penalty does not reach is an error.

    A direction that neither the data (``Gr``) nor the penalty (``Pr``) see
    is left to rounding; so is a gauge that both see only through the penalty
    weight.  Either way the fit would be arbitrary there, so it is refused.
    """
    factor = factorize(Gr + Pr * weight_scale(Gr, Pr), exact=True)
    if factor.rank < Gr.shape[0]:
        raise _singular(system, Gr + Pr, Z, factor.condition, factor.rank, Gr.shape[0], advice=_PENALTY_ADVICE)


# -- helpers -------------------------------------------------------------------------
def _n_rhs(system):
    if getattr(system, "n_rhs", None):
        return system.n_rhs
    for _, _, b in system.chunks():
        return b.shape[1]
    raise FitError(f"The system '{getattr(system, 'name', 'system')}' has no equations (no data rows).")


def _residual_pass(system, coef, weights):
    """``(rows, A, r, W r)`` of each chunk of ``system``, ``r = b - A coef``: the one pass over the
    rows of the refinement's gradient and of :func:`weighted_residuals`."""
    for rows, A, b in system.chunks():
        r = b - A @ coef
        yield rows, A, r, (r if weights is None else r * weights[rows][:, None])


def _gradient(system, coef, weights):
    """``A^T W (b - A coef)``, a pass over the rows (the refinement's right-hand side)."""
    return sum((np.asarray(A.T @ wr) for _, A, _, wr in _residual_pass(system, coef, weights)), np.zeros_like(coef))


def _normal_rss(G, h, bb, coef):
    """RSS from the normal equations, or None where cancellation makes it unreliable."""
    rss = normal_rss(G, h, bb, coef)
    return rss if np.all(rss > 1e-6 * np.maximum(bb, np.finfo(float).tiny)) else None


def weighted_residuals(system, coef, weights=None):
    """``(rows, residual, weighted rss)`` of each chunk of ``system`` for coefficients ``coef``:
    the one residual pass of the general learner's rss and of its streamed errors."""
    for rows, _, r, wr in _residual_pass(system, coef, weights):
        yield rows, r, np.einsum("ij,ij->j", r, wr)


def _data_rss(system, coef, weights):
    """The weighted residual sum of squares of ``coef``, from a pass over the rows."""
    return sum((part for *_, part in weighted_residuals(system, coef, weights)), np.zeros(coef.shape[1]))


def _singular(system, R, Z, condition, rank, n_free, piv=None, advice=""):
    """The SingularSystemError naming the blocks the data leave undetermined."""
    _, _, vt = np.linalg.svd(R)
    v = vt[-1]
    if piv is not None:
        full = np.empty_like(v)
        full[piv] = v
        v = full
    v = v if Z is None else Z @ v
    labels = getattr(system, "labels", None) or [f"a[{j}]" for j in range(len(v))]
    big = np.flatnonzero(np.abs(v) > 0.2 * np.max(np.abs(v)))
    owners = list(dict.fromkeys(labels[j].split("[")[0] for j in big))
    example = next((o for o in owners if o != "constants"), "f")  # a function the data leave free
    return undetermined(
        f"The least-squares system of '{getattr(system, 'name', 'system')}' is singular or too "
        f"ill-conditioned to trust: condition number {condition:.3g} (numerical rank {rank} of "
        f"{n_free} free coefficients). The data do not determine the coefficients of "
        f"{', '.join(owners)} (e.g. {', '.join(labels[j] for j in big[:4])})", advice, example)
