"""The one reduction of linear equality constraints, for every learner.

Constraints ``C c = d`` on the coefficients are met by writing
``c = c0 + Z y``: ``c0`` a particular solution and ``Z`` an orthonormal
basis of the null space of ``C`` (:func:`null_space`, pivoted QR of
``C^T``), so that dependent constraints count once (the rank of ``C``) and
constraints that cannot all hold are refused (:func:`inconsistent`, one
message wherever they are found).  Summed normal equations, penalized or not,
are then written in ``y`` (:func:`reduce_penalized`).

A leaf of the learner, below :mod:`funcnets.learn.smoothing` and
:mod:`funcnets.learn.tensor`, so that the smoothing search, the tensor block's
solve and the general solvers (least squares, LP, variable projection, the
nonlinear core) share it.  :mod:`funcnets.learn.tensor._equations`,
:mod:`funcnets.learn.solvers.lstsq` (``null_space``) and
:mod:`funcnets.learn.smoothing` (``reduce_penalized``) export them too.  Two more
leaves every learner shares live here: :func:`normal_rss`, the residual sum of
squares from normal equations, and :func:`dense`, the one dense conversion.

>>> import numpy as np
>>> c0, Z, rank = null_space(np.array([[1.0, 1.0], [2.0, 2.0]]), np.array([2.0, 4.0]), 2, 1)
>>> np.round(c0.ravel(), 12), Z.shape, rank   # the second constraint is the first, doubled
(array([1., 1.]), (2, 1), 1)
"""

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..errors import ConstraintError, DataError

__all__ = ["check_constraints", "null_space", "reduce_penalized", "inconsistent", "normal_rss", "dense"]


def null_space(C, d, n_columns, n_rhs):
    """Particular solution ``(p, n_rhs)``, null-space basis ``Z (p, q)`` and rank of ``C``.

    ``C`` is None or empty for no constraints: ``(zeros, None, 0)``.  Raises
    :class:`~funcnets.errors.ConstraintError` (:func:`inconsistent`) where the
    closest solution misses ``C c = d`` beyond rounding.

    >>> import numpy as np
    >>> a_p, Z, rank = null_space(np.array([[1.0, 1.0]]), np.array([2.0]), 2, 1)
    >>> np.round(a_p.ravel(), 12), Z.shape, rank
    (array([1., 1.]), (2, 1), 1)
    """
    if C is None or len(C) == 0:
        return np.zeros((n_columns, n_rhs)), None, 0
    C = np.asarray(C, dtype=float)
    d = np.asarray(d, dtype=float).reshape(len(C), -1)
    d = np.broadcast_to(d, (len(C), n_rhs))
    Q, R, piv = sla.qr(C.T, pivoting=True)
    diag = np.abs(np.diag(R))
    tol = max(C.shape) * np.finfo(float).eps * (diag[0] if diag.size else 0.0)
    rank = int(np.count_nonzero(diag > tol))
    w = sla.solve_triangular(R[:rank, :rank], d[piv[:rank]], trans="T", lower=False)
    a_p = Q[:, :rank] @ w
    mismatch = np.max(np.abs(C @ a_p - d), initial=0.0)
    if mismatch > 1e-8 * max(1.0, np.max(np.abs(d), initial=0.0)):
        raise inconsistent(len(C), mismatch)
    return a_p, Q[:, rank:], rank


def inconsistent(n, miss):
    """The refusal of ``n`` equality constraints that cannot all hold (the closest coefficients miss
    them by ``miss``): a :class:`~funcnets.errors.ConstraintError`, by every learner the same."""
    return ConstraintError(
        f"The {n} equality constraints are inconsistent: they cannot all hold (the closest "
        f"coefficients miss them by {miss:.3g}). Remove a constraint or change the prescribed "
        "values (gauge values; for curves, check that they agree where they cross).")


def reduce_penalized(G, h, bb, P, c0, Z):
    """Normal equations in the null space: ``(Gr, hr, bbr, Pr, c0)`` of ``c = c0 + Z y``.

    ``G = A^T W A``, ``h = A^T W b`` (one column per right-hand side),
    ``bb = diag(b^T W b)``; ``c0, Z`` from :func:`null_space` (``Z`` None: no
    constraints, all returned as given).  ``bbr`` is the residual sum of
    squares of ``c0``, so that ``(Gr, hr, bbr)`` are the normal equations of
    ``y``.  With a penalty ``P`` (``Pr = Z^T P Z``; None: no penalty),
    substituting ``c = c0 + Z y`` in ``|W^(1/2)(A c - b)|^2 + lam c^T P c``
    costs ``lam (Z^T P c0)`` in ``y``'s normal equations, a right-hand side
    that moves with the weight; the particular solution is therefore first
    taken P-orthogonal to the null space (``Z^T P c0 = 0``, which keeps
    ``C c0 = d``), so that the reduced problem ``(Gr + lam Pr) y = hr`` *is*
    the penalized fit at every weight, and GCV searches and scores the fit it
    returns.  The returned ``c0`` is that particular solution.
    """
    if Z is None:
        return G, h, bb, P, c0
    if P is not None:
        PZ = P @ Z
        c0 = c0 - Z @ np.linalg.lstsq(Z.T @ PZ, PZ.T @ c0, rcond=None)[0]
    bb_r = bb - 2 * np.sum(c0 * h, axis=0) + np.sum(c0 * (G @ c0), axis=0)
    return Z.T @ G @ Z, Z.T @ (h - G @ c0), bb_r, None if P is None else Z.T @ P @ Z, c0


def check_constraints(constraints, K, d):
    """``(K, k)`` checked (shapes, finite, no ``0 = nonzero`` row) without its empty rows."""
    try:
        Kc, kc = constraints
    except (TypeError, ValueError):
        raise DataError("constraints must be a pair (K, k): a (m, M*N) matrix and (m,) or (m, d) values.") from None
    Kc = dense(Kc)
    kc = np.asarray(kc, dtype=float)
    kc = kc[:, None] if kc.ndim == 1 else kc
    if Kc.ndim != 2 or Kc.shape[1] != K or kc.shape != (Kc.shape[0], d):
        raise DataError(
            f"constraints must be K of shape (m, {K}) and k of shape (m,) or (m, {d}). "
            f"Got {Kc.shape} and {kc.shape}."
        )
    if not (np.all(np.isfinite(Kc)) and np.all(np.isfinite(kc))):
        raise DataError("The equality constraints contain non-finite numbers.")
    empty = ~np.any(Kc != 0, axis=1)
    false = empty & np.any(kc != 0, axis=1)
    if np.any(false):
        raise DataError(
            f"{int(np.sum(false))} equality constraints read 0 = (nonzero "
            "value): they involve no coefficient. Check the constraint matrix.")
    return Kc[~empty], kc[~empty]


def normal_rss(G, h, bb, c):
    """``|W^1/2 (b - A c)|^2`` per right-hand side from the normal equations ``G = A^T W A``,
    ``h = A^T W b``, ``bb = diag(b^T W b)`` (dense or sparse ``G``); cancellation loses digits
    where the fit is close, and each caller says what it then trusts."""
    return bb - 2 * np.einsum("kd,kd->d", c, h) + np.einsum("kd,kd->d", c, G @ c)


def dense(M):
    """A matrix (dense, sparse or array-like) as a dense float array: the learner's one conversion."""
    return M.toarray() if sp.issparse(M) else np.asarray(M, dtype=float)
