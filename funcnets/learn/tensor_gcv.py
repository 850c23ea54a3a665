"""The weight of a tensor-product penalty by generalized cross-validation.

For normal equations ``G c = h`` (``G = A^T W A``) and a penalty matrix ``P``,
the penalized coefficients are ``c(lam) = (G + lam P)^-1 h`` and the GCV score
(Craven & Wahba 1979), as in :mod:`funcnets.learn.penalty`, is ::

    GCV(lam) = n * RSS(lam) / (n - edf(lam))^2,    edf = trace((G + lam P)^-1 G)

Every trial weight is cheap after one generalized symmetric eigenproblem
(the Demmler-Reinsch basis): with ``B = G + s P`` (positive definite as soon as
the data determine the penalty's null space, even where ``G`` alone is
singular: holes, fewer points than coefficients), ``V^T B V = I`` and
``V^T (s P) V = diag(mu)``, ``0 <= mu <= 1``, so for ``lam = L s`` ::

    edf = sum (1 - mu) / (1 + (L - 1) mu),   c = V diag(1 / (1 + (L - 1) mu)) V^T h

The score is minimized over :data:`~funcnets.learn.penalty.LAMBDA_GRID`
(relative to ``s = trace(G) / trace(P)``), then refined by a bounded scalar
search in ``log L`` between the grid neighbours of the best point.  Ties --
exact data in the penalty's null space score 0 at every weight -- go to the
largest weight, whose system is the best conditioned.  Linear
equality constraints are eliminated first (the search runs in their null
space).  Dense: meant for up to :data:`DENSE_LIMIT` unknowns.

Examples
--------
>>> import numpy as np
>>> from scipy.interpolate import BSpline
>>> from funcnets.learn.tensor_normal import tensor_normal_equations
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

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.optimize import minimize_scalar

from ..errors import FitError, SingularSystemError
from .penalty import LAMBDA_GRID

__all__ = ["choose_weight", "DENSE_LIMIT"]

#: Most unknowns (after eliminating constraints) for which the weight is chosen by GCV.
DENSE_LIMIT = 4000


def choose_weight(normal, P, constraints=None, grid=LAMBDA_GRID):
    """``(weight, info)`` minimizing GCV for the summed normal equations ``normal``.

    Parameters
    ----------
    normal : funcnets.learn.tensor_normal.TensorNormal
    P : array_like or sparse, shape (K, K)
        Symmetric positive semidefinite penalty, natural order.
    constraints : (K, k), optional
        Equality constraints, eliminated before the search.
    grid : array_like
        Trial weights relative to ``trace(G) / trace(P)``.

    Returns
    -------
    weight : float
    info : dict
        ``weight``, ``edf``, ``gcv`` and the searched curve ``weights``,
        ``scores`` (NaN where ``n - edf <= 0.5``).
    """
    G, h, bb, P = _reduced(normal, P, constraints)
    K = G.shape[0]
    if K > DENSE_LIMIT:
        raise FitError(
            f"Choosing the smoothing weight by GCV is limited to {DENSE_LIMIT} coefficients; this "
            f"fit has {K}. Pass a fixed weight (smoothing=VALUE), or use fewer control points."
        )
    n = float(normal.n_data)
    s = np.trace(G) / max(np.trace(P), np.finfo(float).tiny)
    try:
        mu, V = sla.eigh(s * P, G + s * P, driver="gvd", check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        raise SingularSystemError(
            f"The data do not determine the null space of the penalty ({K} coefficients): no "
            "smoothing weight makes the system definite. For the thin-plate energy the data must "
            "fix a plane: at least three points not on a line. Add data or constraints."
        ) from None
    mu = np.clip(mu, 0.0, 1.0)
    u2 = np.sum((V.T @ h) ** 2, axis=1)

    def curve(L):
        L = np.atleast_1d(L)[:, None]
        den = 1.0 + (L - 1.0) * mu[None, :]
        edf = np.sum((1.0 - mu) / den, axis=1)
        rss = np.maximum(bb - 2 * (u2 / den).sum(1) + (u2 * (1.0 - mu) / den**2).sum(1), 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            score = np.where(n - edf > 0.5, n * rss / (n - edf) ** 2, np.nan)
        return score, edf

    grid = np.asarray(grid, dtype=float)
    scores, _ = curve(grid)
    if not np.any(np.isfinite(scores)):
        raise SingularSystemError(
            f"GCV is undefined for every trial weight: {int(n)} data leave no residual degrees of "
            f"freedom for {K} coefficients. Add data or use fewer control points."
        )
    # ties (exact data: RSS = 0 at every weight) go to the largest weight, the best-conditioned system
    low = np.nanmin(scores)
    best = int(np.flatnonzero(scores <= low * (1 + 1e-9) + 1e-13 * bb / n)[-1])
    lo, hi = np.log(grid[max(best - 1, 0)]), np.log(grid[min(best + 1, len(grid) - 1)])
    L = grid[best]
    if hi > lo:
        res = minimize_scalar(lambda x: np.nan_to_num(curve(np.exp(x))[0][0], nan=np.inf),
                              bounds=(lo, hi), method="bounded", options={"xatol": 1e-3})
        if res.fun < scores[best]:
            L = float(np.exp(res.x))
    score, edf = curve(L)
    extra = 0 if constraints is None else np.asarray(constraints[0]).shape[0]
    return float(L * s), {"weight": float(L * s), "edf": float(edf[0]), "gcv": float(score[0]),
                          "weights": grid * s, "scores": scores, "constraints": int(extra)}


def _reduced(normal, P, constraints):
    """Dense ``(G, h, bb, P)`` of the problem, in the null space of the constraints if any."""
    G = normal.G.toarray() if sp.issparse(normal.G) else np.asarray(normal.G)
    P = P.toarray() if sp.issparse(P) else np.asarray(P, dtype=float)
    h, bb = normal.h, float(np.sum(normal.bb))
    if constraints is None:
        return G, h, bb, P
    C, k = constraints
    C = C.toarray() if sp.issparse(C) else np.asarray(C, dtype=float)
    k = np.asarray(k, dtype=float).reshape(C.shape[0], -1)
    c0 = np.linalg.lstsq(C, k, rcond=None)[0]  # a particular solution
    Z = sla.null_space(C)
    r = h - G @ c0
    bb_r = bb - 2 * float(np.sum(c0 * h)) + float(np.sum(c0 * (G @ c0)))
    return Z.T @ G @ Z, Z.T @ r, bb_r, Z.T @ P @ Z
