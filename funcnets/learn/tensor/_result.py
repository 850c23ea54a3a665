"""What the least-squares solvers share: their result, error sums, input checks and errors, and the
one pivoted-QR solve.

Used by the modules of :mod:`funcnets.learn.tensor`: the solves
(``_solve``), the accumulation of normal equations (``_normal``) and the
block (``_block``); the general solver (:mod:`funcnets.learn.solvers.lstsq`)
solves its dense systems by the same :func:`qr_lstsq` and sums its errors by
the same :class:`ErrorStats`.
"""

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ...errors import DataError, SingularSystemError
from .._null_space import normal_rss  # noqa: F401 (exported here too)

__all__ = ["TensorSolution", "ErrorStats", "as_matrix", "check_values", "singular_error", "undetermined", "qr_lstsq",
           "rank_condition", "normal_rss"]


@dataclass
class TensorSolution:
    """The result of :func:`~funcnets.learn.tensor.solve_tensor_lstsq` and
    :func:`~funcnets.learn.tensor.solve_tensor_normal`.

    Attributes
    ----------
    coefficients : ndarray
        ``(M, N)`` for scalar values, ``(M, N, d)`` for ``d`` outputs.
    rank : int
        Numerical rank of the design matrix (``M * N`` when the solve succeeds).
    condition : float
        2-norm condition number of the weighted design matrix (see module notes).
    n_data : int
        Number of observations (``n`` scattered points or ``n_s * n_t`` grid nodes).
    rss : ndarray
        Weighted residual sum of squares, one entry per output (shape ``(d,)``;
        ``(1,)`` for scalar values).
    method : str
        The path taken (:data:`funcnets.learn.tensor.PATHS`):
        ``"grid-cholesky"`` (well-conditioned grids), ``"grid-qr"``,
        ``"grid-normal-cholesky"`` (grids with a penalty or constraints),
        ``"scattered-cholesky"`` (both Cholesky paths ``"+refined"`` when
        one step of iterative refinement was applied) or ``"scattered-qr"``; with
        ``"+penalty"`` and ``"+constraints"`` where they apply.
    shape : tuple
        ``(M, N)``, the numbers of basis functions in s and t.
    errors : dict or None
        Unweighted errors at the data (see :class:`ErrorStats`) where the solve
        already formed the residual (the unweighted grid path), else None.
    smoothing : dict or None
        For a penalized solve: ``weight`` (the penalty weight used), ``edf``
        (effective degrees of freedom, ``trace((G + weight P)^-1 G)``, where
        computed), ``gcv`` (the GCV score) and, when the weight was chosen by
        GCV, ``weights`` and ``scores`` (the curve that was searched).
    """

    coefficients: np.ndarray
    rank: int
    condition: float
    n_data: int
    rss: np.ndarray
    method: str
    shape: tuple = field(default=(0, 0))
    errors: dict = None
    smoothing: dict = None


class ErrorStats:
    """Running sums of residuals ``(n, d)``: per coordinate and per sample (Euclidean).

    >>> stats = ErrorStats()
    >>> stats.add(np.array([[3.0, 4.0], [0.0, 0.0]]))
    >>> {k: round(v, 6) for k, v in stats.summary().items()}
    {'rmse': 2.5, 'mae': 1.75, 'max': 4.0, 'distance_rms': 3.535534, 'distance_mean': 2.5, 'distance_max': 5.0}
    """

    def __init__(self):
        self.sq = self.ab = self.mx = self.dist = self.dist_max = 0.0
        self.n = self.k = 0

    @classmethod
    def of(cls, residual, overwrite=False):
        """The sums of one residual array: ``(n,)`` or ``(n, d, ...)`` (then ``d ...`` coordinates);
        ``overwrite`` as in :meth:`add`."""
        r = np.asarray(residual, dtype=float)
        stats = cls()
        stats.add(r.reshape(-1, 1) if r.ndim < 2 else r.reshape(len(r), -1), overwrite)
        return stats

    def add(self, r, overwrite=False):
        """Add residuals ``r`` (n, d).  ``overwrite=True`` lets the summary reuse ``r``'s memory.

        One coordinate (``d = 1``) needs no temporary array of the residuals' size beyond
        ``|r|`` (and none with ``overwrite``): on large grids the allocation of such
        temporaries, not the arithmetic, is what the summary costs.
        """
        r = np.asarray(r, dtype=float)
        if r.shape[1] == 1:  # one coordinate: |r| is the distance
            flat = r.reshape(-1)
            sq = float(np.dot(flat, flat))
            a = np.abs(flat, out=flat if overwrite else None)
            ab = float(np.sum(a))
            mx = float(np.max(a, initial=0.0))
            self.sq += sq
            self.ab += ab
            self.dist += ab
            self.mx = max(self.mx, mx)
            self.dist_max = max(self.dist_max, mx)
        else:
            sq_rows = np.einsum("nd,nd->n", r, r)  # squared distance of each sample
            dist = np.sqrt(sq_rows, out=sq_rows if overwrite else None)
            self.sq += float(np.einsum("nd,nd->", r, r))
            a = np.abs(r, out=r if overwrite else None)
            self.ab += float(np.sum(a))
            self.mx = max(self.mx, float(np.max(a, initial=0.0)))
            self.dist += float(np.sum(dist))
            self.dist_max = max(self.dist_max, float(np.max(dist, initial=0.0)))
        self.n += r.size
        self.k += r.shape[0]

    def summary(self):
        n, k = max(self.n, 1), max(self.k, 1)
        return {"rmse": float(np.sqrt(self.sq / n)), "mae": self.ab / n, "max": self.mx,
                "distance_rms": float(np.sqrt(self.sq / k)), "distance_mean": self.dist / k,
                "distance_max": self.dist_max}

    def basic(self):
        """``{"rmse", "mae", "max"}`` over every coordinate (:func:`funcnets.learn.fitted.error_summary`)."""
        return {k: v for k, v in self.summary().items() if k in ("rmse", "mae", "max")}


def as_matrix(B, name):
    """``B`` as a CSR array or a float ndarray, checked 2-D."""
    if isinstance(B, sp.csr_array) and B.dtype == float:
        pass  # as it is: a conversion costs a tenth of a small grid's solve
    elif sp.issparse(B):
        B = sp.csr_array(B, dtype=float)
    else:
        B = np.asarray(B, dtype=float)
    if B.ndim != 2:
        raise DataError(f"The design matrix {name} must be 2-D. Got shape {B.shape} instead.")
    return B


def check_values(values, n_rows, what):
    """Return (values as (rows..., d), scalar flag) after shape/finiteness checks."""
    lead = values.shape[: len(n_rows)]
    if values.ndim not in (len(n_rows), len(n_rows) + 1) or lead != n_rows:
        raise DataError(
            f"values must have shape {n_rows} or {n_rows + ('d',)} to match the design "
            f"matrices ({what}). Got shape {values.shape} instead."
        )
    if not np.all(np.isfinite(values)):
        raise DataError(
            f"values contain {int(np.sum(~np.isfinite(values)))} non-finite entries. "
            "Remove or fill them before fitting."
        )
    scalar = values.ndim == len(n_rows)
    return (values[..., None] if scalar else values), scalar


def undetermined(what, advice="", gauge=None):
    """The one :class:`~funcnets.errors.SingularSystemError` of the solvers, general and tensor.

    ``what`` says what the data leave undetermined; ``advice`` (a sentence or
    more, ending in a space) what is special to this system; ``gauge``, a
    function of a model whose gauge may be free, for the advice to fix it.

    >>> str(undetermined("Cannot solve for 2 coefficients"))[:60]
    'Cannot solve for 2 coefficients. Add data where they are mis'
    """
    fix = "" if gauge is None else (
        f"Fix the gauge with constraints (e.g. {gauge}(x0) = 1; fn.simplify(net).constraints lists the "
        "network's uniqueness constraints). ")
    return SingularSystemError(
        f"{what}. {advice}{fix}Add data where they are missing (in the unsupported knot intervals), "
        "use fewer basis functions (remove or move knots, lower the degree, or shrink the fitting "
        "domain); or smooth (fn.fit(..., penalty='gcv'), fit_surface(..., smoothing='gcv')), which "
        "determines the coefficients that see no data once the gauge is fixed.")


def singular_error(empty, shape, condition, limit, n_data):
    """The SingularSystemError of an M x N tensor system: starved functions ``empty`` or a bad condition."""
    M, N = shape
    if len(empty):
        listed = ", ".join(f"({i}, {j})" for i, j in empty[:8])
        more = f" and {len(empty) - 8} more" if len(empty) > 8 else ""
        what = (
            f"{len(empty)} of the {M * N} tensor basis functions (i, j) have no data "
            f"under their support: {listed}{more}"
        )
    else:
        what = (
            f"the {M} x {N} tensor system is too ill-conditioned to trust "
            f"(condition number {condition:.3g} > {limit:.3g})"
        )
    error = undetermined(f"Cannot solve for {M} x {N} coefficients from {n_data} data: {what}")
    error.starved = bool(len(empty))  # no other solver can help: the data do not reach them
    return error


def qr_lstsq(A, b, weights=None):
    """``min |W^(1/2) (A y - b)|`` by pivoted QR, the accuracy of QR (``cond(A)``, not its square).

    Returns ``(y, residual, rank, condition, R, piv)``: ``y`` ``(p, d)`` and the
    (weighted) residual ``W^(1/2) (b - A y)`` are None where ``R`` is exactly
    singular (the caller refuses the system by its condition number, naming
    what ``R`` and ``piv`` show).

    >>> y, residual, rank, condition, _, _ = qr_lstsq(np.array([[1.0, 0.0], [0.0, 2.0], [0.0, 0.0]]),
    ...                                               np.array([[1.0], [2.0], [3.0]]))
    >>> y.ravel().tolist(), residual.ravel().tolist(), rank, condition
    ([1.0, 1.0], [0.0, 0.0, 3.0], 2, 2.0)
    """
    if weights is not None:
        sw = np.sqrt(weights)[:, None]
        A, b = A * sw, b * sw
    Q, R, piv = sla.qr(A, mode="economic", pivoting=True, check_finite=False)
    rank, condition = rank_condition(R, A.shape)
    if not np.isfinite(condition):
        return None, None, rank, condition, R, piv
    y = np.empty((A.shape[1], b.shape[1]))
    y[piv] = sla.solve_triangular(R, Q.T @ b, check_finite=False)
    return y, b - A @ y, rank, condition, R, piv


def rank_condition(R, shape):
    """The numerical rank and the 2-norm condition number of a QR factorization's ``R`` (of an ``A`` of ``shape``)."""
    sv = sla.svdvals(R)
    rank = int(np.count_nonzero(sv > sv[0] * max(shape) * np.finfo(float).eps))
    return rank, (float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf)

