"""Structured least squares for one tensor-product block.

The learner hands the simplified tensor-product network (paper eq. 10,
``P(s, t) = sum_ij P_ij f_i(s) f*_j(t)``) to this module when the whole
linear form is a single tensor block.  The unknowns are the coefficients
``C[i, j]`` of

    values[r]  ~  sum_ij  C[i, j] * Bs[r, i] * Bt[r, j]

where ``Bs`` and ``Bt`` are the design matrices of the two one-dimensional
bases.  Two layouts of data are handled without ever forming the dense
``(n, M * N)`` matrix:

* **grid** (``grid=True``): ``Bs`` is ``(n_s, M)``, ``Bt`` is ``(n_t, N)`` and
  ``values[a, b]`` is observed at ``(s_a, t_b)``.  The design matrix is the
  Kronecker product ``Bs (x) Bt``, whose least-squares solution factorizes:
  with the thin QR decompositions ``Bs = Qs Rs`` and ``Bt = Qt Rt``,
  ``C = Rs^-1 (Qs^T Z Qt) Rt^-T`` -- two small QR factorizations and two
  triangular solves (no inverse is ever formed).  Accuracy is that of QR:
  the error grows with ``cond(Bs) * cond(Bt)``, not with its square.
* **scattered** (``grid=False``): ``Bs`` is ``(n, M)`` and ``Bt`` is ``(n, N)``
  evaluated at the same ``n`` points.  The design matrix is their row-wise
  Kronecker ("face-splitting") product; a B-spline row has only
  ``(p + 1)(q + 1)`` nonzeros, and every row in the same knot-span cell has
  the same support.  The normal equations ``G c = A^T W z`` are accumulated
  cell by cell in vectorized chunks, ``G`` is factorized by a dense or banded
  Cholesky (the unknowns are ordered so that the band is the narrower one),
  and one step of iterative refinement on the residual restores the
  accuracy lost to squaring the condition number when it matters.

Conventions
-----------
``C`` is indexed ``C[i, j]`` with ``i`` the s-basis (rows of the control net)
and ``j`` the t-basis; flattened unknowns are ``i * N + j`` (C order).  Values
may carry a trailing axis of ``d`` outputs (x, y, z of a surface); the
factorization is shared and the coefficients come back ``(M, N, d)``.
``weights`` multiply the squared residuals.  ``condition`` is the 2-norm
condition number of the (weighted) design matrix ``A`` -- exact on the grid
path and for up to 2000 unknowns on the scattered path (from LAPACK's
``pocon`` estimate of ``cond(G) = cond(A)**2``), and a power/inverse-power
estimate beyond.

Examples
--------
>>> import numpy as np
>>> from scipy.interpolate import BSpline
>>> from funcnets.learn.tensor import solve_tensor_lstsq
>>> knots = np.r_[0, 0, 0, 0, 0.5, 1, 1, 1, 1]          # cubic, 5 functions
>>> s = np.linspace(0, 1, 12); t = np.linspace(0, 1, 9)
>>> Bs = BSpline.design_matrix(s, knots, 3); Bt = BSpline.design_matrix(t, knots, 3)
>>> C = np.arange(25.0).reshape(5, 5)
>>> Z = Bs.toarray() @ C @ Bt.toarray().T               # an exact tensor spline
>>> sol = solve_tensor_lstsq(Bs, Bt, Z, grid=True)
>>> bool(np.allclose(sol.coefficients, C)), sol.rank
(True, 25)

The same surface from scattered samples:

>>> rng = np.random.default_rng(0)
>>> u, v = rng.random(400), rng.random(400)
>>> Au = BSpline.design_matrix(u, knots, 3); Av = BSpline.design_matrix(v, knots, 3)
>>> z = np.einsum("ri,ij,rj->r", Au.toarray(), C, Av.toarray())
>>> bool(np.allclose(solve_tensor_lstsq(Au, Av, z).coefficients, C))
True
"""

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..errors import DataError, SingularSystemError
from .lstsq import MAX_CONDITION, NORMAL_LIMIT, REFINE_ABOVE  # the solvers' one set of tolerances

__all__ = ["TensorSolution", "solve_tensor_lstsq", "ErrorStats"]

_DENSE_LIMIT = 400  # unknowns up to which the scattered Gram is factorized dense (then banded)
_CHUNK = 8192  # rows per vectorized chunk when cells hold few rows


@dataclass
class TensorSolution:
    """The result of :func:`solve_tensor_lstsq`.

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
        ``"grid-qr"`` or ``"scattered-cholesky"`` (``"+refined"`` when one step of
        iterative refinement was applied).
    shape : tuple
        ``(M, N)``, the numbers of basis functions in s and t.
    errors : dict or None
        Unweighted errors at the data (see :class:`ErrorStats`) where the solve
        already formed the residual (the unweighted grid path), else None.
    """

    coefficients: np.ndarray
    rank: int
    condition: float
    n_data: int
    rss: np.ndarray
    method: str
    shape: tuple = field(default=(0, 0))
    errors: dict = None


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

    def add(self, r):
        a = np.abs(r)
        dist = np.sqrt(np.sum(r**2, axis=1))
        self.sq += float(np.sum(a**2))
        self.ab += float(np.sum(a))
        self.mx = max(self.mx, float(np.max(a, initial=0.0)))
        self.dist += float(np.sum(dist))
        self.dist_max = max(self.dist_max, float(np.max(dist, initial=0.0)))
        self.n += a.size
        self.k += r.shape[0]

    def summary(self):
        n, k = max(self.n, 1), max(self.k, 1)
        return {"rmse": float(np.sqrt(self.sq / n)), "mae": self.ab / n, "max": self.mx,
                "distance_rms": float(np.sqrt(self.sq / k)), "distance_mean": self.dist / k,
                "distance_max": self.dist_max}


def solve_tensor_lstsq(Bs, Bt, values, *, grid=False, weights=None, max_condition=None):
    """Least-squares coefficients of a tensor-product expansion.

    Minimizes ``sum_r w_r |values_r - sum_ij C_ij Bs[r, i] Bt[r, j]|^2``.

    Parameters
    ----------
    Bs, Bt : ndarray or scipy.sparse matrix
        Design matrices of the s- and t-bases.  Scattered: ``(n, M)`` and
        ``(n, N)`` at the same points.  Grid: ``(n_s, M)`` and ``(n_t, N)``.
    values : array_like
        Scattered: ``(n,)`` or ``(n, d)``.  Grid: ``(n_s, n_t)`` or
        ``(n_s, n_t, d)``, ``values[a, b]`` observed at ``(s_a, t_b)``.
    grid : bool
        Which layout ``values`` has.
    weights : array_like, optional
        Nonnegative weights of the squared residuals, shaped like ``values``
        without the output axis.  On a grid, a pair ``(ws, wt)`` of per-row and
        per-column weights keeps the fast Kronecker path; a full ``(n_s, n_t)``
        array falls back to the scattered solver.
    max_condition : float, optional
        Largest acceptable condition number of the design matrix; above it a
        :class:`~funcnets.errors.SingularSystemError` is raised.  Defaults to
        :data:`~funcnets.learn.lstsq.MAX_CONDITION`; the scattered path
        (normal equations) never accepts more than
        :data:`~funcnets.learn.lstsq.NORMAL_LIMIT` (``fn.fit`` then falls back
        to QR).

    Returns
    -------
    TensorSolution

    Raises
    ------
    DataError
        Shapes disagree, values are not finite or weights are negative.
    SingularSystemError
        Some basis functions see no data, or the system is too ill-conditioned;
        the message lists the starved basis functions and the condition number.

    Examples
    --------
    >>> import numpy as np
    >>> Bs = np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]])
    >>> sol = solve_tensor_lstsq(Bs, Bs, np.ones((3, 3)), grid=True)
    >>> np.round(sol.coefficients, 12).tolist()
    [[1.0, 1.0], [1.0, 1.0]]
    """
    Bs, Bt = _as_matrix(Bs, "Bs"), _as_matrix(Bt, "Bt")
    values = np.asarray(values, dtype=float)
    if grid:
        return _solve_grid(Bs, Bt, values, weights, max_condition)
    return _solve_scattered(Bs, Bt, values, weights, max_condition)


# --------------------------------------------------------------------------- helpers


def _as_matrix(B, name):
    if sp.issparse(B):
        B = sp.csr_array(B, dtype=float)
    else:
        B = np.asarray(B, dtype=float)
    if B.ndim != 2:
        raise DataError(f"The design matrix {name} must be 2-D. Got shape {B.shape} instead.")
    return B


def _check_values(values, n_rows, what):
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


def _check_weights(weights, shape):
    w = np.asarray(weights, dtype=float)
    if w.shape != shape:
        raise DataError(f"weights must have shape {shape}. Got shape {w.shape} instead.")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise DataError("weights must be finite and nonnegative.")
    return w


def _singular(empty, shape, condition, limit, n_data):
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
    return SingularSystemError(
        f"Cannot solve for {M} x {N} coefficients from {n_data} data: {what}. "
        "Add data points in the unsupported knot intervals, remove or move knots, "
        "use fewer basis functions or a lower degree, or shrink the fitting domain."
    )


# ------------------------------------------------------------------------------ grid


def _solve_grid(Bs, Bt, values, weights, max_condition):
    Bs = Bs.toarray() if sp.issparse(Bs) else Bs
    Bt = Bt.toarray() if sp.issparse(Bt) else Bt
    (n_s, M), (n_t, N) = Bs.shape, Bt.shape
    Z, scalar = _check_values(values, (n_s, n_t), f"Bs {Bs.shape}, Bt {Bt.shape}, grid")
    if weights is not None:
        if isinstance(weights, tuple) and len(weights) == 2:
            ws = np.sqrt(_check_weights(weights[0], (n_s,)))
            wt = np.sqrt(_check_weights(weights[1], (n_t,)))
            Bs, Bt = Bs * ws[:, None], Bt * wt[:, None]
            Z = Z * ws[:, None, None] * wt[None, :, None]
        else:
            w = _check_weights(weights, (n_s, n_t))
            rows = np.repeat(np.arange(n_s), n_t)
            cols = np.tile(np.arange(n_t), n_s)
            vals = values.reshape(n_s * n_t, *values.shape[2:])
            sol = _solve_scattered(
                sp.csr_array(Bs)[rows], sp.csr_array(Bt)[cols], vals, w.ravel(), max_condition
            )
            return sol
    limit = MAX_CONDITION if max_condition is None else float(max_condition)
    empty_s = np.flatnonzero(~np.any(Bs != 0, axis=0))
    empty_t = np.flatnonzero(~np.any(Bt != 0, axis=0))
    if len(empty_s) or len(empty_t) or n_s < M or n_t < N:
        empty = [(i, j) for i in empty_s for j in range(N)]
        empty += [(i, j) for j in empty_t for i in range(M) if i not in set(empty_s)]
        if not empty:
            raise SingularSystemError(
                f"A {n_s} x {n_t} grid cannot determine {M} x {N} coefficients: each "
                "direction needs at least as many grid lines as basis functions. "
                "Use fewer basis functions or more data."
            )
        raise _singular(sorted(empty), (M, N), np.inf, limit, n_s * n_t)
    Qs, Rs = sla.qr(Bs, mode="economic")
    Qt, Rt = sla.qr(Bt, mode="economic")
    sv_s, sv_t = sla.svdvals(Rs), sla.svdvals(Rt)
    tol_s = sv_s[0] * max(Bs.shape) * np.finfo(float).eps
    tol_t = sv_t[0] * max(Bt.shape) * np.finfo(float).eps
    rank = int(np.sum(sv_s > tol_s)) * int(np.sum(sv_t > tol_t))
    condition = (sv_s[0] / sv_s[-1]) * (sv_t[0] / sv_t[-1]) if sv_s[-1] * sv_t[-1] > 0 else np.inf
    if rank < M * N or condition > limit:
        raise _singular([], (M, N), condition, limit, n_s * n_t)
    d = Z.shape[2]
    Y = _right(Qs.T @ Z.reshape(n_s, n_t * d), Qt, d)  # Qs^T Z Qt -> (M, N * d)
    C = sla.solve_triangular(Rs, Y).reshape(M, N, d)
    C = sla.solve_triangular(Rt, C.transpose(1, 0, 2).reshape(N, M * d))
    C = np.ascontiguousarray(C.reshape(N, M, d).transpose(1, 0, 2))
    residual = Z - _right(Bs @ C.reshape(M, N * d), Bt.T, d).reshape(n_s, n_t, d)  # Z - Bs C Bt^T
    rss = np.sum(residual**2, axis=(0, 1))
    errors = None
    if weights is None:  # the residual is the error at the data: summarize it once, here
        stats = ErrorStats()
        stats.add(residual.reshape(n_s * n_t, d))
        errors = stats.summary()
    return TensorSolution(
        coefficients=C[..., 0] if scalar else C,
        rank=rank,
        condition=float(condition),
        n_data=n_s * n_t,
        rss=rss,
        method="grid-qr",
        shape=(M, N),
        errors=errors,
    )


def _right(A, B, d):
    """``A`` (r, k * d) read as (r, k, d), times ``B`` (k, c) along k: (r, c * d), one 2-D product."""
    r, k = A.shape[0], B.shape[0]
    AB = A.reshape(r, k, d).transpose(0, 2, 1).reshape(r * d, k) @ B  # (r * d, c)
    return AB.reshape(r, d, -1).transpose(0, 2, 1).reshape(r, -1)


# ------------------------------------------------------------------------- scattered


def _row_supports(B):
    """Per-row column indices and values of a sparse matrix, padded to equal width.

    Returns ``(idx (n, k) int64, val (n, k) float, consecutive bool)``; padded
    entries repeat the row's first column with value 0.
    """
    B = sp.csr_array(B)
    B.sum_duplicates()
    counts = np.diff(B.indptr)
    n = B.shape[0]
    k = max(int(counts.max(initial=0)), 1)
    if np.all(counts == k):
        idx = B.indices.reshape(n, k).astype(np.int64)
        val = B.data.reshape(n, k).astype(float)
    else:
        pos = np.arange(B.nnz) - np.repeat(B.indptr[:-1], counts)
        row = np.repeat(np.arange(n), counts)
        first = np.zeros(n, dtype=np.int64)
        nonempty = counts > 0
        first[nonempty] = B.indices[B.indptr[:-1][nonempty]]
        idx = np.repeat(first[:, None], k, axis=1)
        val = np.zeros((n, k))
        idx[row, pos] = B.indices
        val[row, pos] = B.data
    consecutive = bool(np.all(idx == idx[:, :1] + np.arange(k)))
    return idx, val, consecutive


def _solve_scattered(Bs, Bt, values, weights, max_condition):
    (n, M), (n_t, N) = Bs.shape, Bt.shape
    if n_t != n:
        raise DataError(
            f"Scattered design matrices must have one row per point: Bs has {n} rows "
            f"and Bt has {n_t}. Pass grid=True for gridded data."
        )
    Z, scalar = _check_values(values, (n,), f"Bs {Bs.shape}, Bt {Bt.shape}, scattered")
    w = None if weights is None else _check_weights(weights, (n,))
    # normal equations square the condition: beyond NORMAL_LIMIT they are not trusted (fit falls back to QR)
    limit = min(NORMAL_LIMIT, MAX_CONDITION if max_condition is None else float(max_condition))
    d, K = Z.shape[1], M * N
    idx_s, val_s, cons_s = _row_supports(Bs)
    idx_t, val_t, cons_t = _row_supports(Bt)
    ks, kt = idx_s.shape[1], idx_t.shape[1]
    # order the unknowns so that the Gram's band is the narrower one
    s_major = (ks - 1) * N + kt <= (kt - 1) * M + ks
    stride_s, stride_t = (N, 1) if s_major else (1, M)
    # support key of every row: rows with equal keys share their local index set
    if cons_s and cons_t:
        key = idx_s[:, 0] * N + idx_t[:, 0]
    else:
        key = np.unique(np.hstack([idx_s, idx_t]), axis=0, return_inverse=True)[1].ravel()
    order = np.argsort(key, kind="stable")
    _, starts = np.unique(key[order], return_index=True)
    bounds = np.r_[starts, n]
    first = order[starts]
    local = idx_s[first, :, None] * stride_s + idx_t[first, None, :] * stride_t
    local = local.reshape(len(starts), ks * kt)
    # rows sorted by cell, scaled by sqrt(weights): V (n, ks*kt), Zs (n, d)
    V = (val_s[order, :, None] * val_t[order, None, :]).reshape(n, ks * kt)
    Zs = Z[order]
    if w is not None:
        sw = np.sqrt(w[order])
        V *= sw[:, None]
        Zs = Zs * sw[:, None]
    blocks = _CellBlocks(V, Zs, bounds)
    gram_cells, rhs_cells = blocks.normal_equations()
    rows = np.broadcast_to(local[:, :, None], gram_cells.shape).ravel()
    cols = np.broadcast_to(local[:, None, :], gram_cells.shape).ravel()
    G = sp.coo_array((gram_cells.ravel(), (rows, cols)), shape=(K, K)).tocsr()
    diag = G.diagonal()
    if np.any(diag <= 0):
        empty = [_unknown_ij(q, s_major, M, N) for q in np.flatnonzero(diag <= 0)]
        raise _singular(sorted(empty), (M, N), np.inf, limit, n)
    rhs = _scatter(local, rhs_cells, K)
    solve, condition = _factorize(G, K)
    if not np.isfinite(condition) or condition > limit:
        raise _singular([], (M, N), condition, limit, n)
    c = solve(rhs)
    refine = condition > REFINE_ABOVE
    rss, corr = blocks.residuals(c[local], refine)
    method = "scattered-cholesky"
    if refine:
        g = _scatter(local, corr, K)
        dc = solve(g)
        c = c + dc
        rss = np.maximum(rss - 2 * np.sum(dc * g, axis=0) + np.sum(dc * (G @ dc), axis=0), 0.0)
        method += "+refined"
    C = c.reshape(M, N, d) if s_major else c.reshape(N, M, d).transpose(1, 0, 2)
    return TensorSolution(
        coefficients=C[..., 0] if scalar else C,
        rank=K,
        condition=float(condition),
        n_data=n,
        rss=rss,
        method=method,
        shape=(M, N),
    )


class _CellBlocks:
    """Rows sorted by support cell; per-cell normal equations and residuals.

    Well-populated cells use one BLAS product per cell; when cells hold few
    rows each, chunks of rows are reduced with ``np.add.reduceat`` instead.
    """

    def __init__(self, V, Z, bounds):
        self.V, self.Z, self.bounds = V, Z, bounds
        self.n_cells = len(bounds) - 1
        self.per_cell = len(V) >= 48 * self.n_cells

    def _cells(self):
        b = self.bounds
        return ((c, b[c], b[c + 1]) for c in range(self.n_cells))

    def _chunks(self):
        """Yield (first cell, last cell + 1, row lo, row hi) covering whole cells."""
        b, c0 = self.bounds, 0
        while c0 < self.n_cells:
            c1 = int(np.searchsorted(b, b[c0] + _CHUNK, side="right")) - 1
            c1 = min(max(c1, c0 + 1), self.n_cells)
            yield c0, c1, b[c0], b[c1]
            c0 = c1

    def normal_equations(self):
        V, Z = self.V, self.Z
        kl, d = V.shape[1], Z.shape[1]
        gram = np.empty((self.n_cells, kl, kl))
        rhs = np.empty((self.n_cells, kl, d))
        if self.per_cell:
            for c, lo, hi in self._cells():
                gram[c] = V[lo:hi].T @ V[lo:hi]
                rhs[c] = V[lo:hi].T @ Z[lo:hi]
            return gram, rhs
        for c0, c1, lo, hi in self._chunks():
            at = self.bounds[c0:c1] - lo
            Vc = V[lo:hi]
            gram[c0:c1] = np.add.reduceat(Vc[:, :, None] * Vc[:, None, :], at, axis=0)
            rhs[c0:c1] = np.add.reduceat(Vc[:, :, None] * Z[lo:hi, None, :], at, axis=0)
        return gram, rhs

    def residuals(self, c_local, with_correction):
        """rss (d,) and, optionally, per-cell A^T r blocks for refinement."""
        V, Z = self.V, self.Z
        d = Z.shape[1]
        rss = np.zeros(d)
        corr = np.zeros((self.n_cells, V.shape[1], d)) if with_correction else None
        if self.per_cell:
            for c, lo, hi in self._cells():
                r = Z[lo:hi] - V[lo:hi] @ c_local[c]
                rss += np.einsum("rd,rd->d", r, r)
                if with_correction:
                    corr[c] = V[lo:hi].T @ r
            return rss, corr
        for c0, c1, lo, hi in self._chunks():
            cell = np.repeat(np.arange(c1 - c0), np.diff(self.bounds[c0 : c1 + 1]))
            r = Z[lo:hi] - np.einsum("rk,rkd->rd", V[lo:hi], c_local[c0:c1][cell])
            rss += np.einsum("rd,rd->d", r, r)
            if with_correction:
                at = self.bounds[c0:c1] - lo
                corr[c0:c1] = np.add.reduceat(V[lo:hi, :, None] * r[:, None, :], at, axis=0)
        return rss, corr


def _scatter(local, blocks, K):
    """Sum per-cell vectors ``blocks`` (n_cells, kl, d) into a (K, d) array."""
    d = blocks.shape[2]
    out = np.zeros((K, d))
    for k in range(d):
        out[:, k] = np.bincount(local.ravel(), blocks[:, :, k].ravel(), K)
    return out


def _unknown_ij(q, s_major, M, N):
    return (int(q // N), int(q % N)) if s_major else (int(q % M), int(q // M))


def _factorize(G, K):
    """Cholesky-factorize the SPD Gram ``G``; return (solve, condition of A)."""
    if K <= _DENSE_LIMIT:
        Gd = G.toarray()
        try:
            factor = sla.cho_factor(Gd, lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            return None, np.inf
        anorm = np.max(np.sum(np.abs(Gd), axis=0))
        rcond, _ = sla.lapack.dpocon(factor[0], anorm, uplo="L")
        condition = np.sqrt(1.0 / rcond) if rcond > 0 else np.inf
        return (lambda b: sla.cho_solve(factor, b, check_finite=False)), condition
    lower = sp.tril(G, format="coo")
    bw = int(np.max(lower.row - lower.col))
    ab = np.zeros((bw + 1, K))
    ab[lower.row - lower.col, lower.col] = lower.data
    try:
        cb = sla.cholesky_banded(ab, lower=True, check_finite=False)
    except np.linalg.LinAlgError:
        return None, np.inf

    def solve(b):
        return sla.cho_solve_banded((cb, True), b, check_finite=False)

    return solve, _condition_estimate(G, solve, K)


def _condition_estimate(G, solve, K, iterations=12):
    """Power / inverse-power estimate of sqrt(cond(G)) = cond(A) (a lower bound)."""
    rng = np.random.default_rng(0)
    x = rng.standard_normal(K)
    y = x.copy()
    big = small = 1.0
    for _ in range(iterations):
        x = G @ x
        big = np.linalg.norm(x)
        x /= big
        y = solve(y)
        small = np.linalg.norm(y)
        y /= small
    return float(np.sqrt(big * small))
