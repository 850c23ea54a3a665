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
>>> from funcnets.learn.tensor import solve_tensor_normal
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

import functools
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..._blas import cores
from ..._validation import check_weights
from ...bases.bspline_kernels import MIN_FIT_ROWS, SplineRows, kernels
from ...errors import DataError
from .._null_space import dense
from ._equations import DENSE_LIMIT
from ._result import as_matrix, check_values

__all__ = ["TensorNormal", "tensor_normal_equations", "scattered_inputs", "face_splitting"]

_DENSE_ROWS = 400  # unknowns up to which the face-splitting product may be formed outright
_CHUNK = 8192  # rows per vectorized chunk when cells hold few rows
_SMALL_ROWS = 2_000_000  # n * K up to which the face-splitting product is formed outright
#: Rows a thread at least before the compiled kernels split the points over the cores (threads:
#: the kernels release the GIL); below it, one call, and the sums are the serial ones bit for bit.
PARALLEL_ROWS = 200_000


@dataclass(eq=False)
class TensorNormal:
    """The normal equations of a scattered tensor fit, for one chunk of data or a sum of chunks.

    Attributes
    ----------
    G : scipy.sparse.csr_array, shape (M N, M N)
        ``A^T W A`` in natural order (``q = i * N + j``); a dense array in the
        normal equations a plain :func:`~funcnets.learn.tensor.solve_scattered`
        of at most 400 unknowns sums with the compiled kernels (and keeps, with
        ``keep_normal=True``), which it factors dense.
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


def _accumulate(Bs, Bt, Z, w, scalar, dense=False):
    """(TensorNormal, cell blocks, per-cell natural indices) of scattered rows.

    ``dense``: the compiled kernels' sums give ``G`` as a dense array where it
    has at most :data:`~funcnets.learn.tensor._equations.DENSE_LIMIT` unknowns
    (the size :func:`~funcnets.learn.tensor._equations.factorize` factors
    dense: a plain solve then builds no sparse matrix); else ``G`` is CSR.
    """
    (n, M), N = Bs.shape, Bt.shape[1]
    K = M * N
    compiled = kernels(n, MIN_FIT_ROWS)
    if isinstance(Bs, SplineRows):
        if compiled is not None:
            held = Bs.held_rows, Bt.held_rows
            source, rows = ("params", Bs.kernel_args() + Bt.kernel_args()) if None in held else \
                ("supports", held[0] + held[1])  # rows held (SplineRows.hold_rows): read, not recomputed
            cells = _KernelCells(compiled, source, rows, Z, w, (M, N), (Bs.degree + 1, Bt.degree + 1))
            return cells.accumulate(scalar, dense)
        Bs, Bt = Bs.matrix(), Bt.matrix()
    if compiled is None and K <= _DENSE_ROWS and n * K <= _SMALL_ROWS:
        return _accumulate_dense(Bs, Bt, Z, w, scalar)
    idx_s, val_s, cons_s = _row_supports(Bs)
    idx_t, val_t, cons_t = _row_supports(Bt)
    ks, kt = idx_s.shape[1], idx_t.shape[1]
    if compiled is not None and cons_s and cons_t:
        rows = (idx_s[:, 0].copy(), val_s, idx_t[:, 0].copy(), val_t)
        return _KernelCells(compiled, "supports", rows, Z, w, (M, N), (ks, kt)).accumulate(scalar)
    if K <= _DENSE_ROWS and n * K <= _SMALL_ROWS:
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
    blocks = _CellBlocks(V, Zs, bounds, local)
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
    Bs, Bt = dense(Bs), dense(Bt)
    (n, M), N = Bs.shape, Bt.shape[1]
    K = M * N
    V = face_splitting(Bs, Bt)
    Zs = Z
    if w is not None:
        sw = np.sqrt(w)
        V *= sw[:, None]
        Zs = Z * sw[:, None]
    blocks = _CellBlocks(V, Zs, np.array([0, n]), np.arange(K)[None, :])
    blocks.per_cell = True
    gram, rhs = blocks.normal_equations()
    bb = np.einsum("rd,rd->d", Zs, Zs)
    normal = TensorNormal(_dense_csr(gram[0]), rhs[0], bb, _n_weighted(n, w), (M, N), support, scalar)
    return normal, blocks, blocks.local


def face_splitting(Bs, Bt):
    """The dense row-wise Kronecker product of ``Bs`` (n, M) and ``Bt`` (n, N): row r is
    ``Bs[r] (x) Bt[r]``, column ``i * N + j``."""
    Bs, Bt = dense(Bs), dense(Bt)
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

    def __init__(self, V, Z, bounds, local):
        self.V, self.Z, self.bounds, self.local = V, Z, bounds, local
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

    def residuals(self, coefficients, with_correction, stats=None):
        """rss (d,) and, optionally, per-cell A^T r blocks for refinement, for the coefficients
        (M N, d) in natural order.

        ``stats`` (an :class:`~funcnets.learn.tensor_result.ErrorStats`), when
        given, receives the residuals (meaningful for unweighted rows).
        """
        V, Z = self.V, self.Z
        c_local = coefficients[self.local]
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
        self.local = _cell_indices(M, N, ks, kt)

    def _call(self, name, weights, *args):
        kernel = getattr(self.compiled, f"{name}_{self.source}")
        cells_t = (self.n_cells_t,) if self.source == "supports" else ()
        return kernel(*self.rows, *cells_t, self.Z, weights, *args)

    def _parts(self, name, weights, args, kinds):
        """Call the kernel ``name`` on parts of the rows in threads (the kernels release the GIL).

        ``kinds`` names each of ``args``: ``"sum"`` (each part adds into its own
        zeroed copy; the copies are added up after), ``"row"`` (one row per
        point: sliced with the points; an empty array stays as it is) or
        ``"same"``.  Below :data:`PARALLEL_ROWS` rows a thread there is one
        part, and the sums are the serial ones bit for bit; otherwise they agree
        to rounding.
        """
        n = len(self.Z)
        parts = 1 if n < 2 * PARALLEL_ROWS else min(cores(), n // PARALLEL_ROWS)  # (cores(): a system call)
        if parts == 1:
            return self._call(name, weights, *args)
        bounds = np.linspace(0, n, parts + 1).astype(int)
        point = (0, 4) if self.source == "params" else (0, 1, 2, 3)  # the rows' per-point arrays
        own = [args] + [tuple(np.zeros_like(a) if k == "sum" else a for a, k in zip(args, kinds))
                        for _ in range(parts - 1)]
        kernel = getattr(self.compiled, f"{name}_{self.source}")
        cells_t = (self.n_cells_t,) if self.source == "supports" else ()

        def run(part):
            lo, hi = bounds[part], bounds[part + 1]
            rows = tuple(r[lo:hi] if i in point else r for i, r in enumerate(self.rows))
            mine = tuple(a[lo:hi] if k == "row" and len(a) else a for a, k in zip(own[part], kinds))
            kernel(*rows, *cells_t, self.Z[lo:hi], weights[lo:hi] if len(weights) else weights, *mine)

        others = [_workers().submit(run, part) for part in range(1, parts)]
        run(0)  # (this thread takes a part: no wait for a thread to start, which a busy machine makes long)
        for done in others:
            done.result()
        for extra in own[1:]:
            for total, part, kind in zip(args, extra, kinds):
                if kind == "sum":
                    total += part

    def accumulate(self, scalar, dense=False):
        """(TensorNormal, these cells, per-cell natural indices), as :func:`_accumulate` (``dense`` too)."""
        (M, N), (ks, kt) = self.shape, self.support
        kl, d, K = ks * kt, self.Z.shape[1], M * N
        mom = np.zeros((self.n_cells, self.compiled.moments_width(ks, kt)))
        rhs, bb = np.zeros((self.n_cells, kl, d)), np.zeros(d)
        self._parts("accumulate", self.w, (mom, rhs, bb), ("sum", "sum", "sum"))
        if dense and K <= DENSE_LIMIT:
            G = self.compiled.cells_to_dense(mom, M, N, ks, kt)
        else:
            G = sp.csr_array(self.compiled.cells_to_csr(mom, M, N, ks, kt), shape=(K, K))
        n_data = _n_weighted(len(self.Z), self.w)
        normal = TensorNormal(G, _scatter(self.local, rhs, K), bb, n_data, self.shape, self.support, scalar)
        return normal, self, self.local

    def residuals(self, coefficients, with_correction, stats=None):
        """As :meth:`_CellBlocks.residuals` (the kernels read the coefficients as the net ``(M, N, d)``)."""
        n, d = self.Z.shape
        kl = self.support[0] * self.support[1]
        rss = np.zeros(d)
        R = np.empty((n if stats is not None else 0, d))
        corr = np.zeros((self.n_cells if with_correction else 0, kl, d))
        C = np.ascontiguousarray(coefficients, dtype=float).reshape(*self.shape, d)
        self._parts("residuals", self.sw, (C, rss, R, corr),
                    ("same", "sum", "row", "sum"))
        if stats is not None:
            stats.add(R, overwrite=True)
        return rss, corr if with_correction else None


#: Entries of a net's cell-index table up to which it is kept for the next solve of that net (64 of
#: them at most: 32 MB; a larger net's table is made again, a small cost beside its solve).
CACHED_CELL_INDICES = 1 << 16


def _cell_indices(M, N, ks, kt):
    """(n_cells, ks kt) natural indices of every cell's unknowns (read-only; kept for small nets, which
    the tolerance rounds and knot removal solve again and again, where making them is a visible cost)."""
    if (M - ks + 1) * (N - kt + 1) * ks * kt <= CACHED_CELL_INDICES:
        return _kept_cell_indices(M, N, ks, kt)
    return _make_cell_indices(M, N, ks, kt)


@functools.lru_cache(maxsize=64)
def _kept_cell_indices(M, N, ks, kt):
    return _make_cell_indices(M, N, ks, kt)


def _make_cell_indices(M, N, ks, kt):
    ci, cj = np.divmod(np.arange((M - ks + 1) * (N - kt + 1)), N - kt + 1)
    a, b = np.divmod(np.arange(ks * kt), kt)
    local = (ci[:, None] + a) * N + (cj[:, None] + b)
    local.flags.writeable = False
    return local


_POOL = {}  # process id -> the worker threads of _KernelCells._parts (a forked child makes its own)


def _workers():
    """The threads that run the kernels' parts beside the calling thread: made once per process."""
    pool = _POOL.get(os.getpid())
    if pool is None:
        pool = _POOL[os.getpid()] = ThreadPoolExecutor(max(cores() - 1, 1), thread_name_prefix="funcnets-kernels")
    return pool


def _scatter(local, blocks, K):
    """Sum per-cell vectors ``blocks`` (n_cells, kl, d) into a (K, d) array."""
    d = blocks.shape[2]
    out = np.zeros((K, d))
    for k in range(d):
        out[:, k] = np.bincount(local.ravel(), blocks[:, :, k].ravel(), K)
    return out


