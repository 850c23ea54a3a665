"""The penalized solve, its effective degrees of freedom, and the one check of a penalty.

The penalized problem is ::

    minimize  |W^(1/2) (A a - b)|^2 + lam * a^T P a

with ``P`` block diagonal: for every learned function its basis'
:meth:`~funcnets.bases.Basis.penalty` (the difference penalty of P-splines
for B-splines, the integrated squared second derivative otherwise), zero for
the unknown constants.  The weight ``lam`` is either given or chosen to
minimize the GCV score (Craven & Wahba 1979) ::

    GCV(lam) = n * RSS(lam) / (n - edf(lam))^2,   edf = trace((G + lam P)^-1 G)

computed from the normal equations ``G = A^T W A`` only.  The search is the
one of the tensor learner, :func:`funcnets.learn.smoothing.choose_weight`
(a grid, extended upwards while its top is best, refined between the best
point's neighbours; ties and flat tails settled the same way), so that the
general path and the tensor path choose the same weight on the same
problem; :func:`~funcnets.learn.smoothing.choose_penalty` is its thin
wrapper for summed normal equations given as arrays.  :func:`penalized_solve`
is the dense solve at one weight, and :func:`edf` the one computation of
``trace((G + lam P)^-1 G)`` (dense, from the band of the inverse, or in the
null space of constraints) that the general and the tensor learners report.

Examples
--------
>>> import numpy as np
>>> A = np.vander(np.linspace(0, 1, 50), 6, increasing=True)
>>> G, P = A.T @ A, np.diag([0, 0, 1.0, 1, 1, 1])
>>> y, rss, dof = penalized_solve(G, A.T @ np.ones((50, 1)), np.array([50.0]), P, 1e-3)
>>> bool(abs(dof - edf(G, G + 1e-3 * P)) < 1e-12), bool(2 < dof < 6)
(True, True)
"""

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ...errors import DataError, ParameterError
from .._null_space import dense, normal_rss, null_space
from ._selected_inverse import bandwidth, inverse_band, trace_of_product, upper_band

__all__ = ["penalized_solve", "edf", "gcv_score", "reported_gcv", "check_penalty", "check_penalty_matrix", "EDF_LIMIT"]

#: Unknowns up to which :func:`edf` inverts densely (then from the band of the inverse).
DENSE_EDF = 400

#: Most unknowns for which :func:`edf` is computed (the band of the inverse above
#: :data:`DENSE_EDF`; the GCV search reports it at any size).
EDF_LIMIT = 2000


def gcv_score(n, rss, edf):
    """The GCV score ``n * rss / (n - edf)^2`` (arrays broadcast), NaN where ``n - edf <= 0.5``.

    ``rss`` is the weighted residual sum of squares summed over the
    right-hand sides, ``edf`` the effective degrees of freedom and ``n`` the
    number of rows of positive weight.  Where ``n - edf <= 0.5`` the fit has
    (nearly) as many degrees of freedom as data rows: it interpolates, the
    denominator vanishes and the score says nothing, so it is not defined
    (NaN; the search never chooses such a weight, and a reported score is
    ``None``: :func:`reported_gcv`).

    >>> gcv_score(10.0, 2.0, [4.0, 9.6])
    array([0.55555556,        nan])
    """
    n, rss, edf = float(n), np.asarray(rss, dtype=float), np.asarray(edf, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(n - edf > 0.5, n * rss / (n - edf) ** 2, np.nan)


def reported_gcv(score):
    """The GCV score (of :func:`gcv_score`) a solution reports: a float, ``None`` where not defined."""
    score = float(np.asarray(score).reshape(-1)[0])
    return score if np.isfinite(score) else None


def penalized_solve(G, h, bb, P, lam):
    """Coefficients, residual sum of squares (per column) and edf for weight ``lam``."""
    factor = sla.cho_factor(G + lam * P)
    y = sla.cho_solve(factor, h)
    return y, np.maximum(normal_rss(G, h, bb, y), 0.0), edf(G, None, lambda b: sla.cho_solve(factor, b))


def edf(G, A, solve=None, constraints=None):
    """``trace(A^-1 G)``, the effective degrees of freedom of the penalized fit ``A = G + lam P``.

    Dense up to :data:`DENSE_EDF` unknowns, and at any size where ``A`` is
    None (``solve``: ``b -> A^-1 b`` when ``A`` is already factorized), then from the band of ``A^-1`` inside ``G``'s
    band (:mod:`funcnets.learn.smoothing._selected_inverse`) up to
    :data:`EDF_LIMIT`; None beyond, or where the banded ``A`` is not definite.
    With ``constraints`` ``(K, k)`` (``A``'s augmentation by a multiple of
    ``K^T K`` vanishes in their null space ``Z``), the hat matrix of the fit in
    that null space, ``trace((Z^T A Z)^-1 Z^T G Z)``, densely.
    """
    K = G.shape[0]
    if constraints is not None:
        if K > DENSE_EDF:
            return None
        C = dense(constraints[0])
        Z = null_space(C, np.zeros(len(C)), K, 1)[1]  # the learner's one reduction (the values do not matter)
        Gd = dense(G)
        return float(np.trace(sla.solve(Z.T @ np.asarray(A @ Z), Z.T @ (Gd @ Z), assume_a="pos")))
    if K <= DENSE_EDF or A is None:
        solve = solve if solve is not None else (lambda b, f=sla.cho_factor(dense(A)): sla.cho_solve(f, b))
        return float(np.trace(solve(dense(G))))
    if K > EDF_LIMIT:
        return None
    b = bandwidth(A)
    try:
        U = sla.cholesky_banded(upper_band(A, b), check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        return None
    return trace_of_product(inverse_band(U), upper_band(G, b))


def check_penalty_matrix(P, K, error=ParameterError):
    """A penalty matrix checked: shape ``(K, K)`` and finite (``error`` otherwise).

    The weight search refuses a bad matrix as a parameter; a solve given a
    ``(P, weight)`` pair (:func:`check_penalty`) as bad data.
    """
    shape = getattr(P, "shape", None)
    if shape != (K, K):
        raise error(
            f"A penalty matrix for these normal equations must have shape ({K}, {K}). Got "
            f"{shape if shape is not None else type(P).__name__} instead.")
    values = P.data if sp.issparse(P) else np.asarray(P, dtype=float)
    if not np.all(np.isfinite(values)):
        raise error("A penalty matrix must be finite; this one holds NaN or infinite entries.")
    return P


def check_penalty(penalty, K):
    """``(P, weight)`` checked; ``P`` a CSR matrix, or a dict of them (candidates for ``"gcv"``)."""
    try:
        P, weight = penalty
    except (TypeError, ValueError):
        raise DataError("penalty must be a pair (P, weight): a (K, K) matrix and a weight or 'gcv'.") from None
    if isinstance(P, dict):
        if not P:
            raise DataError("The penalty's dict of candidate matrices is empty.")
        if len(P) > 1 and not isinstance(weight, str):
            raise DataError(
                f"Several candidate penalties ({', '.join(map(str, P))}) need the weight 'gcv', "
                f"which chooses among them; a fixed weight {weight!r} needs one matrix.")
        checked = {name: check_penalty((matrix, weight), K)[0] for name, matrix in P.items()}
        return checked, weight
    P = sp.csr_array(check_penalty_matrix(P, K, DataError), dtype=float)
    if isinstance(weight, str):
        if weight != "gcv":
            raise DataError(f"The penalty weight must be a nonnegative number or 'gcv'. Got {weight!r}.")
        return P, weight
    weight = float(weight)
    if not np.isfinite(weight) or weight < 0:
        raise DataError(f"The penalty weight must be a finite nonnegative number. Got {weight!r}.")
    largest = float(abs(P).max()) if P.nnz else 0.0
    if weight * largest > np.finfo(float).max / 1e6:  # the penalized system would overflow
        raise DataError(
            f"The penalty weight {weight:.3g} is too large: weight times the penalty's entries "
            f"(up to {largest:.3g}) overflows. A weight beyond the point where the fit stops "
            "changing only worsens the system; try penalty='gcv' (fit_surface: smoothing='gcv').")
    return P, weight
