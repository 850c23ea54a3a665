"""Smoothness penalties of the general learner, and its penalized solve.

The penalized problem is ::

    minimize  |W^(1/2) (A a - b)|^2 + lam * a^T P a

with ``P`` block diagonal: for every learned function its basis'
:meth:`~funcnets.bases.Basis.penalty` (the difference penalty of P-splines
for B-splines, the integrated squared second derivative otherwise), zero for
the unknown constants.  The weight ``lam`` is either given or chosen to
minimize the GCV score (Craven & Wahba 1979) ::

    GCV(lam) = n * RSS(lam) / (n - edf(lam))^2,   edf = trace((G + lam P)^-1 G)

computed from the normal equations ``G = A^T W A`` only.  The search is the
one of the tensor learner, :func:`funcnets.learn.tensor_gcv.choose_weight`
(a grid, extended upwards while its top is best, refined between the best
point's neighbours; ties and flat tails settled the same way), so that the
general path and the tensor path choose the same weight on the same
problem; :func:`choose_penalty` is its thin wrapper for summed normal
equations given as arrays.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> A = np.vander(np.linspace(0, 1, 50), 6, increasing=True)
>>> b = np.sin(3 * np.linspace(0, 1, 50))[:, None] + 0.01 * rng.standard_normal((50, 1))
>>> P = np.diag([0, 0, 1.0, 1, 1, 1])
>>> lam, score = choose_penalty(A.T @ A, A.T @ b, (b * b).sum(0), P, 50)
>>> lam > 0 and score > 0
True
"""

import numpy as np
import scipy.linalg as sla

from .tensor_gcv import LAMBDA_GRID, NormalEquations, choose_weight

__all__ = ["penalty_matrix", "choose_penalty", "penalized_solve", "LAMBDA_GRID"]


def penalty_matrix(blocks, n_columns, order=2):
    """Block-diagonal penalty of the function blocks of a linear form (constants unpenalized)."""
    P = np.zeros((n_columns, n_columns))
    for block in blocks:
        if block.basis is not None:
            P[block.columns, block.columns] = block.basis.penalty(order)
    return P


def penalized_solve(G, h, bb, P, lam):
    """Coefficients, residual sum of squares (per column) and edf for weight ``lam``."""
    factor = sla.cho_factor(G + lam * P)
    y = sla.cho_solve(factor, h)
    rss = bb - 2 * np.einsum("ij,ij->j", y, h) + np.einsum("ij,ij->j", y, G @ y)
    edf = float(np.trace(sla.cho_solve(factor, G)))
    return y, np.maximum(rss, 0.0), edf


def choose_penalty(G, h, bb, P, n, grid=LAMBDA_GRID):
    """Return ``(lam, gcv)`` minimizing GCV, searched over ``grid * trace(G) / trace(P)`` and refined.

    The search of :func:`funcnets.learn.tensor_gcv.choose_weight`, for normal
    equations given as arrays (``n``: the number of data, rows of positive
    weight).  Raises :class:`~funcnets.errors.SingularSystemError` when no
    weight makes the penalized system definite or GCV is undefined everywhere.
    """
    lam, info = choose_weight(NormalEquations(np.asarray(G, dtype=float), np.asarray(h, dtype=float),
                                              np.asarray(bb, dtype=float), int(n)), P, grid=grid)
    return lam, info["gcv"]
