"""Normal equations of a scattered tensor-product fit: accumulated, summed, solved.

For scattered samples the design matrix ``A`` of ``sum_ij C_ij Bs[r, i] Bt[r, j]``
is the row-wise Kronecker ("face-splitting") product of ``Bs`` (n, M) and
``Bt`` (n, N).  Its normal equations ::

    G c = h,    G = A^T W A  (M N x M N, sparse, banded),    h = A^T W z

are a sum over the rows, so they can be built chunk by chunk (memory-mapped
files, chunks on a cluster) and added up: :class:`TensorNormal` is one
chunk's share (or a sum of shares), :func:`tensor_normal_equations` builds it,
and :func:`solve_tensor_normal` solves the sum once, optionally with a
quadratic penalty ``weight * c^T P c`` (smoothing) and linear equality
constraints ``K c = k`` on the coefficients (curves to interpolate).

Unknowns are in natural order, ``q = i * N + j`` (the coefficient ``C[i, j]``
of the s-function ``i`` and the t-function ``j``); the factorization reorders
them internally so that the band of ``G`` is the narrower one.

Examples
--------
>>> import numpy as np
>>> from scipy.interpolate import BSpline
>>> knots = np.r_[0, 0, 0, 0, 0.5, 1, 1, 1, 1]          # cubic, 5 functions
>>> rng = np.random.default_rng(1)
>>> u, v = rng.random(600), rng.random(600)
>>> C = rng.standard_normal((5, 5))
>>> Bs, Bt = BSpline.design_matrix(u, knots, 3), BSpline.design_matrix(v, knots, 3)
>>> z = np.einsum("ri,ij,rj->r", Bs.toarray(), C, Bt.toarray())
>>> halves = [tensor_normal_equations(Bs[:300], Bt[:300], z[:300]),
...           tensor_normal_equations(Bs[300:], Bt[300:], z[300:])]
>>> total = sum(halves)                                  # chunks add up
>>> total.n_data, total.shape
(600, (5, 5))
>>> bool(np.allclose(solve_tensor_normal(total).coefficients, C))
True
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..bases.bspline_kernels import MIN_FIT_ROWS, SplineRows, kernels
from ..errors import DataError, SingularSystemError
from .lstsq import MAX_CONDITION, NORMAL_LIMIT, REFINE_ABOVE
from .._validation import check_weights
from .tensor_result import ErrorStats, TensorSolution, as_matrix, check_values, singular_error
from .tensor_gcv import choose_roughness
from ..errors import SmoothingWeightWarning, warn

__all__ = ["TensorNormal", "tensor_normal_equations", "solve_tensor_normal"]

_DENSE_LIMIT = 400  # unknowns up to which G is factorized dense (then banded)
_CHUNK = 8192  # rows per vectorized chunk when cells hold few rows
_SMALL_ROWS = 2_000_000  # n * K up to which the face-splitting product is formed outright


@dataclass(eq=False)
class TensorNormal:
    """The normal equations of a scattered tensor fit, for one chunk of data or a sum of chunks.

    Attributes
    ----------
    G : scipy.sparse.csr_array, shape (M N, M N)
        ``A^T W A`` in natural order (``q = i * N + j``).
    h : ndarray, shape (M N, d)
        ``A^T W z``.
    bb : ndarray, shape (d,)
        ``z^T W z``, for the residual sum of squares.
    n_data : int
        Number of rows accumulated with a positive weight (GCV's ``n``: a row of
        weight 0 is not data).
    shape : (int, int)
        ``(M, N)``.
    support : (int, int)
        Widest row supports seen in ``Bs`` and ``Bt`` (``p + 1``, ``q + 1`` for
        B-splines of degrees p, q): they decide the unknowns' ordering.
    scalar : bool
        Whether the values were one column without an output axis.

    Chunks add with ``+`` (and ``sum``); ``a - b`` removes a chunk that ``a``
    contains (the training folds of cross-validation).  The object is
    picklable, so partial sums can be computed on other processes.
    """

    G: object
    h: np.ndarray
    bb: np.ndarray
    n_data: int
    shape: tuple
    support: tuple = (1, 1)
    scalar: bool = False

    @classmethod
    def zero(cls, shape, d=1, scalar=False):
        """The empty sum for ``shape`` = (M, N) and ``d`` outputs."""
        K = int(shape[0]) * int(shape[1])
        return cls(sp.csr_array((K, K)), np.zeros((K, d)), np.zeros(d), 0, tuple(shape), (1, 1), scalar)

    def _combine(self, other, sign):
        if isinstance(other, (int, float)) and other == 0:
            return self
        if not isinstance(other, TensorNormal):
            return NotImplemented
        if other.shape != self.shape or other.h.shape != self.h.shape:
            raise DataError(
                f"Cannot combine the normal equations of a {self.shape} fit with {self.h.shape[1]} "
                f"outputs and one of a {other.shape} fit with {other.h.shape[1]}: every chunk must "
                "use the same bases and the same output columns."
            )
        support = tuple(max(a, b) for a, b in zip(self.support, other.support))
        return TensorNormal(self.G + sign * other.G, self.h + sign * other.h, self.bb + sign * other.bb,
                            self.n_data + sign * other.n_data, self.shape, support,
                            self.scalar and other.scalar)

    def __add__(self, other):
        return self._combine(other, 1)

    __radd__ = __add__

    def __sub__(self, other):
        return self._combine(other, -1)


def tensor_normal_equations(Bs, Bt, values, weights=None):
    """The normal equations of one chunk of scattered rows.

    Parameters
    ----------
    Bs, Bt : ndarray, scipy.sparse matrix or SplineRows
        Design matrices ``(n, M)`` and ``(n, N)`` at the chunk's points, or
        both :class:`~funcnets.bases.bspline_kernels.SplineRows` (B-spline
        bases held as the points: the compiled kernels build the rows).
    values : array_like, shape (n,) or (n, d)
    weights : array_like, shape (n,), optional
        Nonnegative weights of the squared residuals.

    Returns
    -------
    TensorNormal
    """
    return _accumulate(*scattered_inputs(Bs, Bt, values, weights))[0]


def solve_tensor_normal(normal, *, max_condition=None, penalty=None, constraints=None, gradient=None):
    """Solve summed normal equations, optionally penalized and constrained.

    Minimizes ``|W^(1/2) (A c - z)|^2 + weight * c^T P c`` subject to
    ``K c = k``.

    Parameters
    ----------
    normal : TensorNormal
    max_condition : float, optional
        Largest acceptable condition number of the design (its square for
        ``G``); never more than :data:`~funcnets.learn.lstsq.NORMAL_LIMIT`.
    penalty : (P, weight), optional
        ``P`` a symmetric positive semidefinite ``(M N, M N)`` matrix in natural
        order (dense or sparse) and ``weight`` a nonnegative float, or
        ``"gcv"`` to choose it by generalized cross-validation
        (:func:`funcnets.learn.tensor_gcv.choose_weight`).  ``P`` may be a
        dict ``{name: matrix}`` of candidates: with ``"gcv"`` the one with the
        lowest score is used (:func:`funcnets.learn.tensor_gcv.choose_roughness`),
        and the solution's ``smoothing`` says which (``roughness``).
    constraints : (K, k), optional
        ``K`` of shape ``(m, M N)`` (natural order) and ``k`` of shape ``(m,)``
        or ``(m, d)``: the coefficients satisfy them exactly (to rounding).
        Redundant constraints are fine; inconsistent ones raise DataError.
    gradient : callable, optional
        ``gradient(c)``: ``A^T W (z - A c)`` (``(M N, d)``, natural order) for
        coefficients ``c`` (``(M N, d)``), from a pass over the data.  Given, a
        plain (unpenalized, unconstrained) solve whose condition number is
        above :data:`~funcnets.learn.lstsq.REFINE_ABOVE` takes one step of
        iterative refinement with it, as the in-memory solver does with its
        exact residuals (the streamed fit and the size sweeps pass one).

    Returns
    -------
    TensorSolution
        ``rss`` is the data part of the objective (without the penalty);
        ``smoothing`` describes the penalty when one was given.

    Raises
    ------
    SingularSystemError
        Data, penalty and constraints together do not determine every
        coefficient, or the system is too ill-conditioned.
    """
    c, solve, condition, smoothing = _solve(normal, max_condition, penalty, constraints)
    rss = _normal_rss(normal, c)
    method = _method(penalty, constraints)
    if gradient is not None and _refines(penalty, constraints, condition):
        c, rss = _refine(normal, solve, c, gradient(c), rss)
        method += "+refined"
    return _solution(normal, c, condition, rss, method, smoothing)


def solve_scattered(Bs, Bt, values, weights=None, max_condition=None, penalty=None, constraints=None):
    """In-memory scattered solve: normal equations, then exact residuals (and refinement)."""
    normal, blocks, local = _accumulate(*scattered_inputs(Bs, Bt, values, weights))
    c, solve, condition, smoothing = _solve(normal, max_condition, penalty, constraints)
    refine = _refines(penalty, constraints, condition)
    # unweighted and final: the residual pass also gives the errors at the data (no second pass)
    stats = ErrorStats() if weights is None and not refine else None
    rss, corr = blocks.residuals(c[local], refine, stats)
    method = _method(penalty, constraints)
    if refine:
        c, rss = _refine(normal, solve, c, _scatter(local, corr, c.shape[0]), rss)
        method += "+refined"
    sol = _solution(normal, c, condition, rss, method, smoothing)
    sol.errors = None if stats is None else stats.summary()
    return sol


def _refines(penalty, constraints, condition):
    """Whether a solve takes one step of iterative refinement: plain, and above REFINE_ABOVE."""
    return penalty is None and constraints is None and condition > REFINE_ABOVE


def _refine(normal, solve, c, g, rss):
    """One step of refinement ``c + G^-1 g`` (``g = A^T W r``) and its residual sum of squares."""
    dc = solve(g)
    rss = np.maximum(rss - 2 * np.sum(dc * g, axis=0) + np.sum(dc * (normal.G @ dc), axis=0), 0.0)
    return c + dc, rss


# --------------------------------------------------------------------------- accumulate


def scattered_inputs(Bs, Bt, values, weights):
    rows = isinstance(Bs, SplineRows), isinstance(Bt, SplineRows)
    if not all(rows):
        Bs, Bt = (B.matrix() if held else B for B, held in zip((Bs, Bt), rows))
        Bs, Bt = as_matrix(Bs, "Bs"), as_matrix(Bt, "Bt")
    (n, _), (n_t, _) = Bs.shape, Bt.shape
    if n_t != n:
        raise DataError(
            f"Scattered design matrices must have one row per point: Bs has {n} rows "
            f"and Bt has {n_t}. Pass grid=True for gridded data."
        )
    Z, scalar = check_values(np.asarray(values, dtype=float), (n,),
                             f"Bs {Bs.shape}, Bt {Bt.shape}, scattered")
    w = check_weights(weights, (n,), "tensor_normal_equations", per="row", whole=False)
    return Bs, Bt, Z, w, scalar


def _accumulate(Bs, Bt, Z, w, scalar):
    """(TensorNormal, cell blocks, per-cell natural indices) of scattered rows."""
    (n, M), N = Bs.shape, Bt.shape[1]
    d, K = Z.shape[1], M * N
    compiled = kernels(n, MIN_FIT_ROWS)
    if isinstance(Bs, SplineRows):
        if compiled is not None:
            rows = Bs.kernel_args() + Bt.kernel_args()
            cells = _KernelCells(compiled, "params", rows, Z, w, (M, N), (Bs.degree + 1, Bt.degree + 1))
            return cells.accumulate(scalar)
        Bs, Bt = Bs.matrix(), Bt.matrix()
    if compiled is None and K <= _DENSE_LIMIT and n * K <= _SMALL_ROWS:
        return _accumulate_dense(Bs, Bt, Z, w, scalar)
    idx_s, val_s, cons_s = _row_supports(Bs)
    idx_t, val_t, cons_t = _row_supports(Bt)
    ks, kt = idx_s.shape[1], idx_t.shape[1]
    if compiled is not None and cons_s and cons_t:
        rows = (idx_s[:, 0].copy(), val_s, idx_t[:, 0].copy(), val_t)
        return _KernelCells(compiled, "supports", rows, Z, w, (M, N), (ks, kt)).accumulate(scalar)
    if K <= _DENSE_LIMIT and n * K <= _SMALL_ROWS:
        return _accumulate_dense(Bs, Bt, Z, w, scalar)
    # support key of every row: rows with equal keys share their local index set
    if cons_s and cons_t:
        key = idx_s[:, 0] * N + idx_t[:, 0]
    else:
        key = np.unique(np.hstack([idx_s, idx_t]), axis=0, return_inverse=True)[1].ravel()
    order = np.argsort(key, kind="stable")
    _, starts = np.unique(key[order], return_index=True)
    bounds = np.r_[starts, n]
    first = order[starts]
    local = (idx_s[first, :, None] * N + idx_t[first, None, :]).reshape(len(starts), ks * kt)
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
    bb = np.einsum("rd,rd->d", Zs, Zs)
    normal = TensorNormal(G, _scatter(local, rhs_cells, K), bb, _n_weighted(n, w), (M, N), (ks, kt), scalar)
    return normal, blocks, local


def _n_weighted(n, w):
    """The rows that count as data: all ``n``, or those of positive weight."""
    return n if w is None or not len(w) else int(np.count_nonzero(w))


def _accumulate_dense(Bs, Bt, Z, w, scalar):
    """Small problems: the face-splitting product formed outright, one BLAS product (one "cell")."""
    support = (_widest_row(Bs), _widest_row(Bt))
    Bs = Bs.toarray() if sp.issparse(Bs) else np.asarray(Bs)
    Bt = Bt.toarray() if sp.issparse(Bt) else np.asarray(Bt)
    (n, M), N = Bs.shape, Bt.shape[1]
    K = M * N
    V = face_splitting(Bs, Bt)
    Zs = Z
    if w is not None:
        sw = np.sqrt(w)
        V *= sw[:, None]
        Zs = Z * sw[:, None]
    blocks = _CellBlocks(V, Zs, np.array([0, n]))
    blocks.per_cell = True
    gram, rhs = blocks.normal_equations()
    bb = np.einsum("rd,rd->d", Zs, Zs)
    normal = TensorNormal(_dense_csr(gram[0]), rhs[0], bb, _n_weighted(n, w), (M, N), support, scalar)
    return normal, blocks, np.arange(K)[None, :]


def face_splitting(Bs, Bt):
    """The dense row-wise Kronecker product of ``Bs`` (n, M) and ``Bt`` (n, N): row r is
    ``Bs[r] (x) Bt[r]``, column ``i * N + j``."""
    Bs = Bs.toarray() if sp.issparse(Bs) else np.asarray(Bs, dtype=float)
    Bt = Bt.toarray() if sp.issparse(Bt) else np.asarray(Bt, dtype=float)
    return np.repeat(Bs, Bt.shape[1], axis=1) * np.tile(Bt, (1, Bs.shape[1]))


def _widest_row(B):
    """The most nonzeros in a row of ``B`` (its row support)."""
    if sp.issparse(B):
        return int(np.max(np.diff(sp.csr_array(B).indptr), initial=1))
    return int(np.max(np.count_nonzero(B, axis=1), initial=1))


def _dense_csr(G):
    """A dense square matrix as CSR without scanning it for zeros (every entry stored)."""
    K = G.shape[0]
    return sp.csr_array((np.ascontiguousarray(G).ravel(), np.tile(np.arange(K), K),
                         np.arange(0, K * K + 1, K)), shape=(K, K))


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

    def residuals(self, c_local, with_correction, stats=None):
        """rss (d,) and, optionally, per-cell A^T r blocks for refinement.

        ``stats`` (an :class:`~funcnets.learn.tensor_result.ErrorStats`), when
        given, receives the residuals (meaningful for unweighted rows).
        """
        V, Z = self.V, self.Z
        d = Z.shape[1]
        rss = np.zeros(d)
        corr = np.zeros((self.n_cells, V.shape[1], d)) if with_correction else None
        if self.per_cell:
            R = np.empty_like(Z) if stats is not None else None  # summarized once, at the end
            for c, lo, hi in self._cells():
                r = Z[lo:hi] - V[lo:hi] @ c_local[c]
                rss += np.einsum("rd,rd->d", r, r)
                if R is not None:
                    R[lo:hi] = r
                if with_correction:
                    corr[c] = V[lo:hi].T @ r
            if R is not None:
                stats.add(R)
            return rss, corr
        for c0, c1, lo, hi in self._chunks():
            cell = np.repeat(np.arange(c1 - c0), np.diff(self.bounds[c0 : c1 + 1]))
            r = Z[lo:hi] - np.einsum("rk,rkd->rd", V[lo:hi], c_local[c0:c1][cell])
            rss += np.einsum("rd,rd->d", r, r)
            if stats is not None:
                stats.add(r)
            if with_correction:
                at = self.bounds[c0:c1] - lo
                corr[c0:c1] = np.add.reduceat(V[lo:hi, :, None] * r[:, None, :], at, axis=0)
        return rss, corr


class _KernelCells:
    """The cells ``(span_s, span_t)`` of the compiled kernels (:mod:`funcnets.bases.bspline_kernels`).

    Rows are not sorted: each row's products go straight into its cell's
    block, numbered ``first_s * (N - kt + 1) + first_t`` (every cell of the
    net, empty ones included).  ``rows`` is, for ``source="params"``, the
    kernels' view of two :class:`~funcnets.bases.bspline_kernels.SplineRows`
    (the basis values computed from the points) or, for ``"supports"``,
    ``(first_s, val_s, first_t, val_t)``: the first nonzero columns and the
    values of two design matrices.
    """

    def __init__(self, compiled, source, rows, Z, w, shape, support):
        self.compiled, self.rows, self.shape, self.support = compiled, rows, shape, support
        self.source = source
        self.Z = np.ascontiguousarray(Z, dtype=float)
        self.w = np.zeros(0) if w is None else np.ascontiguousarray(w, dtype=float)
        self.sw = np.sqrt(self.w)
        (M, N), (ks, kt) = shape, support
        self.n_cells_t = N - kt + 1
        self.n_cells = (M - ks + 1) * self.n_cells_t
        ci, cj = np.divmod(np.arange(self.n_cells), self.n_cells_t)
        a, b = np.divmod(np.arange(ks * kt), kt)
        self.local = (ci[:, None] + a) * N + (cj[:, None] + b)  # (n_cells, ks kt) natural indices

    def _call(self, name, weights, *args):
        kernel = getattr(self.compiled, f"{name}_{self.source}")
        cells_t = (self.n_cells_t,) if self.source == "supports" else ()
        return kernel(*self.rows, *cells_t, self.Z, weights, *args)

    def accumulate(self, scalar):
        """(TensorNormal, these cells, per-cell natural indices), as :func:`_accumulate`."""
        (M, N), (ks, kt) = self.shape, self.support
        kl, d, K = ks * kt, self.Z.shape[1], M * N
        mom = np.zeros((self.n_cells, self.compiled.moments_width(ks, kt)))
        rhs, bb = np.zeros((self.n_cells, kl, d)), np.zeros(d)
        self._call("accumulate", self.w, mom, rhs, bb)
        G = sp.csr_array(self.compiled.cells_to_csr(mom, M, N, ks, kt), shape=(K, K))
        n_data = _n_weighted(len(self.Z), self.w)
        normal = TensorNormal(G, _scatter(self.local, rhs, K), bb, n_data, self.shape, self.support, scalar)
        return normal, self, self.local

    def residuals(self, c_local, with_correction, stats=None):
        """As :meth:`_CellBlocks.residuals`."""
        n, d = self.Z.shape
        kl = self.support[0] * self.support[1]
        rss = np.zeros(d)
        R = np.empty((n if stats is not None else 0, d))
        corr = np.zeros((self.n_cells if with_correction else 0, kl, d))
        self._call("residuals", self.sw, np.ascontiguousarray(c_local, dtype=float), rss, R, corr)
        if stats is not None:
            stats.add(R, overwrite=True)
        return rss, corr if with_correction else None


def _scatter(local, blocks, K):
    """Sum per-cell vectors ``blocks`` (n_cells, kl, d) into a (K, d) array."""
    d = blocks.shape[2]
    out = np.zeros((K, d))
    for k in range(d):
        out[:, k] = np.bincount(local.ravel(), blocks[:, :, k].ravel(), K)
    return out


# -------------------------------------------------------------------------------- solve


def _solve(normal, max_condition, penalty, constraints):
    """(c (K, d), solve, condition, smoothing info) for the summed normal equations."""
    M, N = normal.shape
    limit = min(NORMAL_LIMIT, MAX_CONDITION if max_condition is None else float(max_condition))
    if normal.n_data <= 0:
        raise DataError(f"No data were accumulated for the {M} x {N} tensor fit.")
    if penalty is None:
        return _solve_with(normal, limit, None, constraints)
    P, weight = _check_penalty(penalty, M * N)
    candidates = P if isinstance(P, dict) else {None: P}
    if isinstance(weight, str):
        return _solve_choosing(normal, limit, candidates, constraints, penalty)
    (name, P), = candidates.items()
    smoothing = {"weight": weight} if name is None else {"weight": weight, "roughness": name}
    return _solve_with(normal, limit, (P, weight, smoothing), constraints, penalty)


def _solve_choosing(normal, limit, candidates, constraints, penalty):
    """:func:`_solve` with the weight, and the penalty among ``candidates``, chosen by GCV.

    Every candidate is solved at its weight (:func:`funcnets.learn.tensor_gcv.choose_roughness`
    with a ``solve``): one whose system is too ill-conditioned there moves to the
    first searched weight above that solves (:func:`_trusted_heavier`), and one
    that solves nowhere drops out (its null space is determined only to
    rounding: points on a conic, for the third-order energy).  The energies then
    compete with the scores of the fits they give.
    """
    solved = {}

    def solve(P, weight, info):
        try:
            out = _solve_with(normal, limit, (P, weight, info), constraints, penalty)
        except SingularSystemError as err:
            out = _trusted_heavier(normal, limit, P, info, constraints, penalty)
            if out is None:
                raise err from None
        solved[id(P)] = out
        return out[3]

    name, P, _, info = choose_roughness(normal, candidates, constraints, solve=solve)
    if name is None:  # one unnamed matrix: nothing was compared
        info.pop("roughness")
        info.pop("roughness_gcv")
    elif len(candidates) == 1:
        info.pop("roughness_gcv")
    if "gcv_weight" in info:
        warn(SmoothingWeightWarning(
            f"The smoothing weight GCV chose, {info['gcv_weight']:.3g}, leaves the system too "
            f"ill-conditioned to trust; the smallest searched weight above it that solves, "
            f"{info['weight']:.3g}, was used. The data are nearly interpolated at tiny weights "
            "(noise-free points on a curve?); pass a fixed weight to choose another."))
    return solved[id(P)]


def _trusted_heavier(normal, limit, P, info, constraints, penalty):
    """:func:`_solve_with` at the first searched weight above GCV's choice that solves, or None.

    GCV can prefer a weight whose system is too ill-conditioned to trust: data
    that the spline interpolates almost exactly (noise-free points on a curve)
    score about 0 at every tiny weight.  The score rises away from the
    minimum, so the first trusted weight above it is the best trusted one
    there.  The solve's smoothing information is ``info`` at that weight, with
    ``gcv_weight`` (GCV's choice).
    """
    weights, scores = np.asarray(info["weights"], dtype=float), np.asarray(info["scores"], dtype=float)
    for k in np.flatnonzero(weights > info["weight"]):
        trial = {key: v for key, v in info.items() if key != "edf"}
        trial.update(weight=float(weights[k]), gcv=float(scores[k]) if np.isfinite(scores[k]) else None,
                     gcv_weight=info["weight"])
        try:
            return _solve_with(normal, limit, (P, weights[k], trial), constraints, penalty)
        except SingularSystemError:
            continue
    return None


def _solve_with(normal, limit, weighted, constraints, penalty=None):
    """:func:`_solve` for a chosen ``(P, weight, smoothing info)`` (or None: no penalty)."""
    M, N = normal.shape
    K, d = M * N, normal.h.shape[1]
    A, b, smoothing = normal.G, normal.h, None
    if weighted is not None:
        P, weight, smoothing = weighted
        A = A + weight * P
    if constraints is not None:
        Kc, kc = _check_constraints(constraints, K, d)
        constraints = constraints if len(Kc) else None
    if constraints is not None:
        rho = A.diagonal().sum() / max(float(np.sum(Kc * Kc)), np.finfo(float).tiny)
        A = A + rho * sp.csr_array(Kc.T @ Kc)  # exact for every feasible c; makes A definite
        b = b + rho * (Kc.T @ kc)
    diag = A.diagonal()
    if np.any(diag <= 0):
        empty = [(int(q // N), int(q % N)) for q in np.flatnonzero(diag <= 0)]
        raise singular_error(sorted(empty), (M, N), np.inf, limit, normal.n_data)
    solve, condition = _factor(A, normal)
    if solve is None or not np.isfinite(condition) or condition > limit:
        raise _undetermined(normal, condition, limit, penalty, constraints)
    c = solve(b)
    if constraints is not None:
        c = _meet(c, solve, Kc, kc)
    if smoothing is not None and "edf" not in smoothing:
        edf = _edf(normal, A, solve, constraints)
        if edf is not None:
            smoothing["edf"] = edf
    return c, solve, condition, smoothing


#: Most unknowns for which a fixed weight's edf is reported (the band of the inverse above
#: _DENSE_LIMIT; GCV reports it at any size)
EDF_LIMIT = 2000


def _edf(normal, A, solve, constraints):
    """``trace(A^-1 G)`` of a fixed weight: dense, or from the band of ``A^-1``; None if too large."""
    K = A.shape[0]
    if constraints is not None:  # the hat matrix of the fit in the constraints' null space
        if K > _DENSE_LIMIT:
            return None
        Kc = constraints[0].toarray() if sp.issparse(constraints[0]) else np.asarray(constraints[0], dtype=float)
        Z = sla.null_space(Kc)
        G = normal.G.toarray() if sp.issparse(normal.G) else np.asarray(normal.G)
        AZ = np.asarray(A @ Z)  # A's rho K^T K term vanishes on Z
        return float(np.trace(sla.solve(Z.T @ AZ, Z.T @ (G @ Z), assume_a="pos")))
    if K <= _DENSE_LIMIT:
        return float(np.trace(solve(normal.G.toarray())))
    if K > EDF_LIMIT or constraints is not None:
        return None
    from .selected_inverse import bandwidth, inverse_band, trace_of_product, upper_band

    b = bandwidth(A)
    try:
        U = sla.cholesky_banded(upper_band(A, b), check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        return None
    return trace_of_product(inverse_band(U), upper_band(normal.G, b))


def _meet(c, solve, Kc, kc):
    """Project the minimizer onto ``Kc c = kc`` through the Schur complement (A-inner product)."""
    Y = solve(Kc.T)  # A^-1 K^T, (K, m)
    S = Kc @ Y
    mult = np.linalg.lstsq(S, Kc @ c - kc, rcond=None)[0]
    c = c - Y @ mult
    miss = np.max(np.abs(Kc @ c - kc), initial=0.0)
    scale = max(np.max(np.abs(kc), initial=0.0), np.max(np.abs(c), initial=0.0), 1.0)
    if miss > 1e-8 * scale:
        raise DataError(
            f"The {Kc.shape[0]} equality constraints are inconsistent: the best coefficients miss "
            f"them by {miss:.3g}. Check that the prescribed values agree where constraints meet "
            "(for curves: where they cross)."
        )
    return c


def _check_penalty(penalty, K):
    """``(P, weight)`` checked; ``P`` a CSR matrix, or a dict of them (candidates)."""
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
        checked = {name: _check_penalty((matrix, weight), K)[0] for name, matrix in P.items()}
        return checked, weight
    P = sp.csr_array(P, dtype=float)
    if P.shape != (K, K):
        raise DataError(f"The penalty matrix must have shape ({K}, {K}). Got {P.shape} instead.")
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


def _check_constraints(constraints, K, d):
    try:
        Kc, kc = constraints
    except (TypeError, ValueError):
        raise DataError("constraints must be a pair (K, k): a (m, M*N) matrix and (m,) or (m, d) values.") from None
    Kc = Kc.toarray() if sp.issparse(Kc) else np.asarray(Kc, dtype=float)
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
    if np.any(empty & np.any(kc != 0, axis=1)):
        raise DataError(
            f"{int(np.sum(empty & np.any(kc != 0, axis=1)))} equality constraints read 0 = (nonzero "
            "value): they involve no coefficient. Check the constraint matrix.")
    return Kc[~empty], kc[~empty]


def _undetermined(normal, condition, limit, penalty, constraints):
    if penalty is None and constraints is None:
        return singular_error([], normal.shape, condition, limit, normal.n_data)
    M, N = normal.shape
    too_heavy = _too_heavy(normal, penalty, limit) if constraints is None else None
    if too_heavy is not None:
        return SingularSystemError(
            f"The penalty weight {too_heavy[0]:.3g} makes the {M} x {N} system too ill-conditioned "
            f"to trust (condition number {condition:.3g} > {limit:.3g}), though the data and the "
            f"penalty determine it: at the weight {too_heavy[1]:.3g} it solves. Beyond the weight "
            "where the fit has become the penalty's null-space fit (a plane, for the thin-plate "
            "energy) a larger one changes nothing; use a smaller weight or 'gcv'.")
    parts = [p for p, on in (("the penalty", penalty is not None), ("the constraints", constraints is not None)) if on]
    return SingularSystemError(
        f"The data and {' and '.join(parts)} do not determine all {M} x {N} coefficients "
        f"(condition number {condition:.3g} > {limit:.3g}): some combination of coefficients is "
        "seen by neither. A roughness penalty leaves its null space to the data: for the "
        "thin-plate energy a plane (at least three points not on a line), for the third-order "
        "energy a quadratic (six points not on a conic). Add data, constraints, or use fewer "
        "basis functions."
    )


def _too_heavy(normal, penalty, limit):
    """``(weight, moderate)`` when a fixed weight, not the data, makes the system ill-conditioned."""
    P, weight = penalty
    if isinstance(weight, str):
        return None
    P = sp.csr_array(next(iter(P.values())) if isinstance(P, dict) else P, dtype=float)  # one, if fixed
    moderate = normal.G.diagonal().sum() / max(P.diagonal().sum(), np.finfo(float).tiny)
    if not weight > moderate:
        return None
    solve, condition = _factor(normal.G + moderate * P, normal)
    return (float(weight), float(moderate)) if solve is not None and condition <= limit else None


def _factor(A, normal):
    """Factorize the SPD ``A`` (natural order) with the narrower band; return (solve, condition)."""
    M, N = normal.shape
    K = M * N
    ks, kt = normal.support
    if (ks - 1) * N + kt <= (kt - 1) * M + ks:
        return _factorize(A, K)
    perm = np.arange(K).reshape(M, N).T.ravel()  # t-major position -> natural index
    solve_p, condition = _factorize(sp.csr_array(A)[perm][:, perm], K)
    if solve_p is None:
        return None, condition

    def solve(b):
        out = np.empty_like(b, dtype=float)
        out[perm] = solve_p(b[perm])
        return out

    return solve, condition


def _factorize(G, K):
    """Cholesky-factorize the SPD ``G``; return (solve, condition of A)."""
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
    bw = int(np.max(lower.row - lower.col, initial=0))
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


def _normal_rss(normal, c):
    rss = normal.bb - 2 * np.einsum("kd,kd->d", c, normal.h) + np.einsum("kd,kd->d", c, normal.G @ c)
    return np.maximum(rss, 0.0)


def _method(penalty, constraints):
    method = "scattered-cholesky"
    if penalty is not None:
        method += "+penalty"
    if constraints is not None:
        method += "+constraints"
    return method


def _solution(normal, c, condition, rss, method, smoothing):
    M, N = normal.shape
    C = c.reshape(M, N, -1)
    return TensorSolution(
        coefficients=C[..., 0] if normal.scalar else C,
        rank=M * N,
        condition=float(condition),
        n_data=int(normal.n_data),
        rss=rss,
        method=method,
        shape=(M, N),
        smoothing=smoothing,
    )
