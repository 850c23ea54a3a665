"""Minimax and L1 learning by linear programming (scipy's HiGHS).

For a residual system ``A a = b`` (optionally with ``C a = d``):

- ``"minimax"`` minimizes ``max_r w_r |A_r a - b_r|`` with the LP ::

      minimize t  subject to   A a - t <= b,   -A a - t <= -b,   C a = d,   t >= 0

- ``"l1"`` minimizes ``sum_r w_r |A_r a - b_r|`` with one slack per row ::

      minimize sum(e)  subject to   A a - e <= b,   -A a - e <= -b,   C a = d,   e >= 0

(weights multiply the rows).  The LPs are built with sparse matrices and
solved by :func:`scipy.optimize.linprog` with ``method="highs"``; several
right-hand sides are solved one after the other.

Examples
--------
>>> import numpy as np
>>> A = np.ones((3, 1)); b = np.array([0.0, 1.0, 4.0])
>>> sol = solve_lp(A, b, method="minimax")
>>> float(sol.coefficients[0, 0]), float(sol.objective[0])
(2.0, 2.0)
>>> float(solve_lp(A, b, method="l1").coefficients[0, 0])      # the median
1.0
"""

import numpy as np
import scipy.optimize
import scipy.sparse as sp

from ...errors import FitError
from .._null_space import null_space
from .lstsq import Solution

__all__ = ["solve_lp"]


def solve_lp(A, b, C=None, d=None, weights=None, method="minimax", name="system"):
    """Solve the minimax or L1 problem; returns a :class:`~funcnets.learn.lstsq.Solution`."""
    A = sp.csr_array(A) if sp.issparse(A) else sp.csr_array(np.asarray(A, dtype=float))
    b = np.asarray(b, dtype=float)
    b = b[:, None] if b.ndim == 1 else b
    n, p = A.shape
    _, _, n_constraints = null_space(C, d, p, b.shape[1])
    if weights is not None:
        w = np.asarray(weights, dtype=float)
        A = sp.csr_array(A.multiply(w[:, None]))
        b = b * w[:, None]
    if C is not None and len(C):
        d_all = np.broadcast_to(np.asarray(d, float).reshape(len(C), -1), (len(C), b.shape[1]))
    else:
        C, d_all = None, np.zeros((0, b.shape[1]))
    columns = [_solve_column(A, b[:, k], C, d_all[:, k], method, name) for k in range(b.shape[1])]
    coefs, objectives = zip(*columns)
    coef = np.column_stack(coefs)
    r = b - A @ coef
    rss = np.einsum("ij,ij->j", r, r)
    return Solution(coef, p, float("nan"), p - n_constraints, n_constraints, f"highs-{method}",
                    rss, n, objective=np.array(objectives))


def _solve_column(A, b, C, d, method, name):
    n, p = A.shape
    # minimax: one bound t on every |residual|; L1: one slack per row
    slack = -sp.csr_array(np.ones((n, 1))) if method == "minimax" else -sp.eye_array(n, format="csr")
    n_slack = slack.shape[1]
    A_ub = sp.vstack([sp.hstack([A, slack]), sp.hstack([-A, slack])], format="csr")
    b_ub = np.concatenate([b, -b])
    c = np.concatenate([np.zeros(p), np.ones(n_slack)])
    A_eq = b_eq = None
    if C is not None and len(C):
        A_eq = sp.hstack([sp.csr_array(np.asarray(C, float)), sp.csr_array((len(C), n_slack))], format="csr")
        b_eq = np.asarray(d, dtype=float)
    bounds = [(None, None)] * p + [(0, None)] * n_slack
    res = scipy.optimize.linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds,
                                 method="highs")
    if res.status != 0:
        raise FitError(
            f"The {method} linear program of '{name}' failed: {res.message} (HiGHS status "
            f"{res.status}). Check the constraints, or scale the data."
        )
    return res.x[:p], float(res.fun)
