"""The separable solve of gridded data: one factor per direction and one solve on two of them.

On a grid the tensor design is the Kronecker product ``Bs (x) Bt`` and the
least-squares coefficients separate, ``C = Bs^+ Z Bt^+T``.  A direction's
work depends on that direction alone, so it is held by one
:class:`GridFactor` (its sparse design, the banded Cholesky factor of
``B^T B`` with one condition estimate, :class:`BandCholesky`, and a thin QR
made only when asked for), and
:func:`solve_grid` combines two.  Every separable grid solve runs here:
:func:`~funcnets.learn.tensor.solve_tensor_lstsq`'s ``"grid"`` path, the size
sweeps of :mod:`funcnets.surface.sweep` (a factor per direction and size) and
the rounds of a fit to a tolerance (:mod:`funcnets.surface.tolerance_grid`,
a factor per knot vector); the callers keep what they reuse -- factors and
the data solved in one direction, :meth:`GridFactor.half` -- and pass it in.

:func:`solve_grid` chooses the normal equations, refined, or QR by
``cond(Bs) cond(Bt)``, as the scattered path chooses by ``cond(A)``.

>>> import numpy as np
>>> B = np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]])
>>> f = GridFactor(B)
>>> sol = solve_grid(f, f, np.ones((3, 3, 1)))
>>> np.round(sol.coefficients[..., 0], 12).tolist(), sol.method
([[1.0, 1.0], [1.0, 1.0]], 'grid-cholesky')
"""

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ...bases.bspline_kernels import kernels
from ..solution import MAX_CONDITION, NORMAL_LIMIT, REFINE_ABOVE
from ._band_solve import compiled
from ._equations import factorize, inverse_norm
from ._result import rank_condition

_PBTRF, _PBTRS, _TRTRI, _TBTRS = sla.lapack.get_lapack_funcs(("pbtrf", "pbtrs", "trtri", "tbtrs"), (np.empty(1),))

#: Rows of the blocks by which :class:`BandCholesky` solves many right-hand sides at once (one core:
#: 32 solves 247 or 600 functions for 280 to 1000 right-hand sides in 0.6 of the time 64 takes; the
#: products with the blocks' inverses, ``2 BLOCK M r`` operations, dominate).
BLOCK = 32
#: Basis functions up to which a direction's factor is dense (one core: a dense factor and solve
#: beat the band's by blocks below about 130-160 functions, for M or 400 right-hand sides).
DENSE_BASES = 128
#: The same with the compiled band solve (:func:`compiled_band_solve`; one core, a factor and one
#: solve of 344 right-hand sides: the band's 0.06-0.19 ms against the dense 0.15-0.83 ms from 32 to
#: 128 functions, even at 16).
COMPILED_DENSE_BASES = 16

__all__ = ["GridFactor", "BandCholesky", "GridSolve", "normal_trusted", "solve_grid", "times_s", "times_t", "solve_s", "solve_t"]


class GridFactor:
    """One direction of a grid solve: its design ``B`` (sparse CSR) and ``B^T``, the Cholesky
    factor of ``B^T B`` with an estimate of ``cond(B)``, and a thin QR made when first asked for.

    Up to :data:`DENSE_BASES` basis functions (:data:`COMPILED_DENSE_BASES` where the band solve is
    compiled, :func:`compiled_band_solve`) the factor is dense (:func:`~funcnets.learn.tensor.
    _equations.factorize`: LAPACK's ``potrf`` and ``pocon``), beyond a :class:`BandCholesky`
    (a B-spline direction's ``B^T B`` is banded: the band factorization, and solves of many
    right-hand sides by blocks of dense products); ``condition`` is ``sqrt`` of the 1-norm
    estimate of ``cond(B^T B)`` (``pocon``'s algorithm on either), ``inf`` where ``B^T B``
    is not definite.  :meth:`qr` gives the QR (``Q``, ``R``, ``rank``, and the exact 2-norm
    ``cond(B)`` from ``R``), :meth:`project` ``Q^T Z``.  ``band``: the lower band of ``B^T B``
    (:func:`band_gram`) where the caller has it, :meth:`from_rows`; else the sparse product.

    >>> f = GridFactor(np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]]))
    >>> f.rank, round(f.condition, 6), round(f.qr()[3], 6)
    (2, 1.224745, 1.224745)
    """

    def __init__(self, B, band=None):
        self.B = B if isinstance(B, sp.csr_array) else sp.csr_array(B, dtype=float)
        self.BT = self.B.T  # CSC: products with it run in compiled code as CSR ones do
        dense = DENSE_BASES if compiled_band_solve() is None else COMPILED_DENSE_BASES
        if band is None:
            G = self.BT @ self.B
            self._factor = factorize(G.toarray()) if G.shape[0] <= dense else BandCholesky(G)
        elif band.shape[1] <= dense:
            self._factor = factorize(dense_of_band(band))
        else:
            self._factor = BandCholesky.of_band(band)
        self.condition = float(self._factor.condition)
        self._qr = None

    @classmethod
    def from_rows(cls, first, values, M):
        """The factor of the B-spline design whose row ``i`` holds ``values[i]`` (``(n, k)``) in the
        columns ``first[i]`` to ``first[i] + k - 1`` of ``M`` (:func:`~funcnets.bases.bspline_kernels.
        basis_rows`): ``B^T B``'s band summed from the rows (:func:`band_gram`), not by a sparse product."""
        n, k = values.shape
        columns = (first[:, None] + np.arange(k)).ravel()
        B = sp.csr_array((values.ravel(), columns, np.arange(0, n * k + 1, k)), shape=(n, M))
        return cls(B, band_gram(first, values, M))

    @property
    def shape(self):
        return self.B.shape

    def solve(self, rhs):
        """``(B^T B)^-1 rhs`` for ``rhs`` ``(M, r)`` (a definite ``B^T B``: finite ``condition``)."""
        return self._factor.solve(rhs)

    @property
    def banded(self):
        """Whether the factor is a :class:`BandCholesky` (more than :data:`DENSE_BASES` functions, or
        :data:`COMPILED_DENSE_BASES` where compiled): :meth:`forward` works then."""
        return isinstance(self._factor, BandCholesky)

    def forward(self, rhs):
        """``L^-1 rhs`` for ``rhs`` ``(M, r)`` with ``B^T B = L L^T`` (``|L^-1 h|^2 = h^T (B^T B)^-1 h``), a
        :attr:`banded` factor's (:meth:`BandCholesky.forward`: ``rhs`` is overwritten where it is
        C-contiguous)."""
        return self._factor.forward(rhs)

    def half(self, Z, axis):
        """The data solved in this direction: ``G^-1 B^T Z`` along the first axis of ``Z``
        ``(n, c, d)`` (``axis=0``: ``(M, c, d)``), or ``Z B G^-1`` along its second
        (``axis=1``: ``(r, M, d)``).  A caller that keeps one direction's knots keeps it."""
        if axis == 0:
            return solve_s(self, times_s(self.BT, Z))
        return solve_t(times_t(Z, self.BT), self)

    def qr(self):
        """``(Q, R, rank, condition)``: the thin QR of the dense ``B``, its numerical rank and exact
        2-norm condition number (made once)."""
        if self._qr is None:
            B = self.B.toarray()
            Q, R = sla.qr(B, mode="economic", check_finite=False)
            self._qr = (Q, R, *rank_condition(R, B.shape))
        return self._qr

    def project(self, Z):
        """``Q^T Z`` for grid values ``Z`` (n_s, n_t, d): ``(M, n_t * d)``."""
        return self.qr()[0].T @ Z.reshape(Z.shape[0], -1)

    @property
    def rank(self):
        """The numerical rank of ``B``: its number of columns where ``B^T B`` factorized, else QR's."""
        return self.B.shape[1] if np.isfinite(self.condition) else self.qr()[2]


class BandCholesky:
    """The Cholesky factor ``L`` of a symmetric positive definite banded ``G`` (sparse), and
    ``condition``: ``sqrt`` of an estimate of its 1-norm condition number (``inf`` where ``G`` is
    not definite; ``nan`` with ``estimate=False``, for a caller that needs the factor alone and reads
    ``definite``).

    LAPACK's ``pbtrf`` factorizes the band (``k`` sub-diagonals: ``M k^2`` operations).  Its
    ``pbtrs`` solves one right-hand side at a time, so :meth:`solve` takes many at once: compiled
    (:func:`compiled_band_solve`: the two substitutions row by row, ``4 k M r`` operations; 280
    functions and 247 right-hand sides in 0.08 ms against the blocks' 0.45), else by blocks of
    :data:`BLOCK` rows: each diagonal block of ``L`` is inverted once (``trtri``), and a pass
    is one product with it and one with the ``k`` columns left of it per block -- ``2 BLOCK M r``
    operations in a few matrix products, not the ``M^2 r`` of a dense solve.  The condition is
    Hager and Higham's estimate of ``||G^-1||_1`` (:func:`~funcnets.learn.tensor._equations.
    inverse_norm`, LAPACK's ``pocon`` algorithm) on ``pbtrs``, times ``||G||_1``.

    >>> G = sp.csr_array(np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 2.0]]))
    >>> f = BandCholesky(G)
    >>> bool(np.allclose(f.solve(np.eye(3)), np.linalg.inv(G.toarray())))
    True
    """

    def __init__(self, G, estimate=True):
        self._from_band(lower_band(G), estimate)

    @classmethod
    def of_band(cls, ab, estimate=True):
        """The factor of the matrix whose lower band (LAPACK's: ``ab[o, j] = G[j + o, j]``) is ``ab``."""
        self = cls.__new__(cls)
        self._from_band(np.array(ab, dtype=float, order="F"), estimate)  # (pbtrf overwrites its copy)
        return self

    def _from_band(self, ab, estimate=True):
        k, M = ab.shape[0] - 1, ab.shape[1]
        norm = np.abs(ab).sum(axis=0)  # ||G||_1 (symmetric): column sums, below and above the diagonal
        for o in range(1, k + 1):
            norm[o:] += np.abs(ab[o, :M - o])
        band, info = _PBTRF(ab, lower=1, overwrite_ab=1)
        self.condition, self._blocks, self.definite = np.inf, None, info == 0
        if info != 0:
            return
        self._band, self.k = band, k
        if not estimate:  # (a caller that needs the factor only: ``definite``, the condition left at nan)
            self.condition = np.nan
            return
        kernel = compiled_band_solve()  # (the estimate's 5 or 6 solves of one right-hand side: less call overhead)
        solve = ((lambda b: kernel(band, np.array(b, dtype=float).reshape(M, 1))[:, 0]) if kernel is not None
                 else (lambda b: _PBTRS(band, b, lower=1)[0]))
        inverse = inverse_norm(solve, M)
        if np.isfinite(inverse) and inverse > 0:
            self.condition = float(np.sqrt(float(norm.max()) * inverse))

    @staticmethod
    def _split(band, k, M):
        """``[(j0, j1, inverse of L[j0:j1, j0:j1], L[j0:j1, j0 - k:j0])]`` from the band, per block."""
        n = -(-M // BLOCK)
        W = np.zeros((n, BLOCK, k + BLOCK))  # block b: L[j0:j0 + BLOCK, j0 - k:j0 + BLOCK], j0 = b BLOCK
        rows = np.arange(n * BLOCK).reshape(n, BLOCK)
        for o in range(k + 1):  # L[i, i - o] = band[o, i - o]
            b, r = np.nonzero((rows - o >= 0) & (rows < M))
            W[b, r, r - o + k] = band[o, rows[b, r] - o]
        blocks = []
        for b in range(n):
            j0, j1 = b * BLOCK, min((b + 1) * BLOCK, M)
            inv, _ = _TRTRI(W[b, :j1 - j0, k:k + j1 - j0], lower=1)
            blocks.append((j0, j1, inv, W[b, :j1 - j0, :k]))  # (trtri keeps the zero upper triangle)
        return blocks

    def forward(self, rhs):
        """``L^-1 rhs`` for ``rhs`` ``(M, r)``: the compiled first substitution
        (:func:`~funcnets.learn.tensor._band_solve.band_forward`, in place where ``rhs`` is C-contiguous),
        else LAPACK's ``tbtrs`` (on a copy)."""
        K = kernels()
        if K is not None:
            return compiled(K, forward=True)(self._band, np.require(rhs, dtype=float, requirements="C"))
        return _TBTRS(self._band, np.array(rhs, dtype=float, order="F"), uplo="L")[0]

    def solve(self, rhs):
        """``G^-1 rhs`` for ``rhs`` ``(M, r)``: ``L^-T L^-1 rhs``, by the compiled substitutions
        (:func:`compiled_band_solve`) or by blocks (made on the first solve without them)."""
        Y = np.array(rhs, dtype=float, order="C")
        compiled = compiled_band_solve()
        if compiled is not None:
            return compiled(self._band, Y)
        if self._blocks is None:
            self._blocks = self._split(self._band, self.k, self._band.shape[1])
        k, blocks = self.k, self._blocks
        for j0, j1, inv, left in blocks:  # L y = rhs
            if j0 and k:
                Y[j0:j1] -= left @ Y[j0 - k:j0]
            Y[j0:j1] = inv @ Y[j0:j1]
        for n in range(len(blocks) - 1, -1, -1):  # L^T x = y
            j0, j1, inv, _ = blocks[n]
            if n + 1 < len(blocks) and k:
                Y[j1 - k:j1] -= blocks[n + 1][3].T @ Y[j1:blocks[n + 1][1]]
            Y[j0:j1] = inv.T @ Y[j0:j1]
        return Y


def compiled_band_solve():
    """The compiled substitutions of :meth:`BandCholesky.solve` (:func:`~funcnets.learn.tensor.
    _band_solve.band_solve`), or None where the compiled kernels are off or numba is missing
    (:func:`~funcnets.bases.bspline_kernels.kernels`, which chooses for the B-spline kernels that
    build the same designs: ``FUNCNETS_KERNELS``); the results agree to rounding."""
    K = kernels()
    return None if K is None else compiled(K)


def lower_band(G):
    """LAPACK's lower band ``ab`` (``ab[o, j] = G[j + o, j]``, ``o`` up to the widest offset stored) of a
    symmetric sparse ``G``; duplicate entries add up."""
    G = G if isinstance(G, sp.csr_array) else sp.csr_array(G)
    M = G.shape[0]
    rows = np.repeat(np.arange(M), np.diff(G.indptr))
    offset = rows - G.indices
    lower = offset >= 0
    ab = np.zeros((int(np.max(offset, initial=0)) + 1, M), order="F")
    np.add.at(ab, (offset[lower], G.indices[lower]), G.data[lower])
    return ab


def band_gram(first, values, M, weighted=None):
    """The lower band ``ab`` (``(k, M)``, LAPACK's) of ``B^T B`` (or ``B^T W B``) from a spline design's rows.

    ``first`` ``(n,)`` and ``values`` ``(n, k)``: each row's first column and
    its nonzero values (:func:`~funcnets.bases.bspline_kernels.basis_rows`);
    ``weighted`` the rows times their weights (None: unweighted).
    ``ab[o, j] = sum_i w_i B[i, j + o] B[i, j]`` is one weighted count: row ``i``
    adds ``w_i values[i, a] values[i, a + o]`` at ``j = first[i] + a``.  The terms of
    an entry are added in the order of the rows where ``first`` does not
    decrease (sorted parameters), as the sparse product ``B^T B`` adds them.
    The one band of a spline's Gram matrix: :meth:`GridFactor.from_rows` and
    the curve rounds (:class:`~funcnets.surface.curve_refine.BandedCurveFit`).

    >>> first, values = np.array([0, 0, 0]), np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]])
    >>> band_gram(first, values, 2).tolist()            # [[G00, G11], [G10, 0]]
    [[1.25, 1.25], [0.25, 0.0]]
    """
    k = values.shape[1]
    left = values if weighted is None else weighted
    o, a = _band_pairs(k)
    where = (o * M + a + first[:, None]).ravel()  # row by row: each entry's terms in the order of the rows
    ab = np.bincount(where, (left[:, a] * values[:, a + o]).ravel(), minlength=k * M).reshape(k, M)
    return np.asfortranarray(ab)


@functools.lru_cache(maxsize=None)
def _band_pairs(k):
    """``(o, a)``: the offsets and first columns of the ``k (k + 1) / 2`` products of a row's values."""
    pairs = [(o, a) for o in range(k) for a in range(k - o)]
    return np.array([o for o, _ in pairs]), np.array([a for _, a in pairs])


def dense_of_band(ab):
    """The symmetric dense matrix of the lower band ``ab``."""
    M = ab.shape[1]
    G = np.zeros((M, M))
    for o in range(ab.shape[0]):
        j = np.arange(M - o)
        G[j + o, j] = G[j, j + o] = ab[o, :M - o]
    return G


@dataclass
class GridSolve:
    """A separable solve: ``coefficients`` ``(M, N, d)``, ``residual`` ``Z - Bs C Bt^T``
    ``(n_s, n_t, d)`` (the array given as ``out``, else a transposed view), its ``rank``,
    ``condition`` (of ``Bs (x) Bt``) and ``method``."""

    coefficients: np.ndarray
    residual: np.ndarray
    rank: int
    condition: float
    method: str


def normal_trusted(fs, ft):
    """Whether the normal equations of the grid with the factors ``fs``, ``ft`` are trusted,
    ``cond(Bs) cond(Bt) <= NORMAL_LIMIT`` (as :func:`solve_grid` decides for them)."""
    return fs.condition * ft.condition <= NORMAL_LIMIT


def solve_grid(fs, ft, Z, limit=MAX_CONDITION, refine=True, half=None, out=None, qr=False):
    """The least-squares coefficients of the grid values ``Z`` ``(n_s, n_t, d)`` from the factors
    ``fs`` and ``ft`` of its two directions (module docstring): a :class:`GridSolve`, or None.

    ``refine=True`` (a fit): above ``REFINE_ABOVE`` one refinement step, above
    ``NORMAL_LIMIT`` or ``limit`` QR; None where QR finds the design's rank below ``M N`` or
    its condition above ``limit``.  ``refine=False`` (a round of knots, which needs the residual and
    not the last digits of the coefficients: an error ``dC`` only raises the residual
    energy, by ``|A dC|^2``): the normal equations alone up to ``NORMAL_LIMIT`` and None
    beyond.  ``half``: ``(0, get)`` or ``(1, get)``, ``get()`` the data solved in a
    direction whose factor the caller keeps (``fs.half(Z, 0)`` or ``ft.half(Z, 1)``),
    asked for only where the normal equations are used.  ``out``: an array ``(n_s, n_t, d)``
    the residual is written into (a caller that solves many sizes keeps one: a fresh array
    of the data's size a solve costs more in page faults than the arithmetic on it).
    ``qr=True``: by QR whatever the condition (``half``: ``(0, get)``, ``get()`` is
    ``fs.project(Z)``), the size sweeps' tables.
    """
    condition = fs.condition * ft.condition
    if not qr and normal_trusted(fs, ft) and (condition <= limit or not refine):  # (inf: a factor failed)
        C = _normal(fs, ft, Z, half)
        residual = _residual(fs, C, ft, Z, out)
        C = np.ascontiguousarray(C)  # (after the residual: its product takes C's transpose)
        method = "grid-cholesky"
        if refine and condition > REFINE_ABOVE:
            C = C + _normal(fs, ft, residual, None)
            residual = _residual(fs, C, ft, Z, out)
            method += "+refined"
        return GridSolve(C, residual, fs.shape[1] * ft.shape[1], condition, method)
    if not refine:
        return None
    (Qs, Rs, rank_s, cond_s), (Qt, Rt, rank_t, cond_t) = fs.qr(), ft.qr()
    M, N = Rs.shape[0], Rt.shape[0]
    if rank_s * rank_t < M * N or cond_s * cond_t > limit:
        return None
    d = Z.shape[2]
    Ys = fs.project(Z) if half is None else half[1]()  # Qs^T Z (M, n_t d)
    Y = Ys @ Qt if d == 1 else _right(Ys, Qt, d)  # Qs^T Z Qt (M, N d)
    C = sla.solve_triangular(Rs, Y).reshape(M, N, d)
    C = sla.solve_triangular(Rt, np.ascontiguousarray(C.transpose(1, 0, 2)).reshape(N, M * d))
    C = np.ascontiguousarray(C.reshape(N, M, d).transpose(1, 0, 2))
    return GridSolve(C, _residual(fs, C, ft, Z, out), M * N, cond_s * cond_t, "grid-qr")


def _normal(fs, ft, Z, half):
    """``Gs^-1 Bs^T Z Bt Gt^-1`` (M, N, d), from the kept half where given (else both products
    with the designs first: the solves then have ``M`` and ``N`` right-hand sides per output);
    solved along t last, a transposed view of the ``(N, M, d)`` solution (not copied)."""
    if half is None:
        return solve_s(fs, solve_t(times_t(times_s(fs.BT, Z), ft.BT), ft))
    if half[0] == 1:
        return solve_s(fs, times_s(fs.BT, half[1]()))
    return solve_t(times_t(half[1](), ft.BT), ft, contiguous=False)


def _residual(fs, C, ft, Z, out=None):
    """``Z - Bs (C Bt^T)`` at the grid (n_s, n_t, d): into ``out`` where given, else over the product
    (one array of the data's size, in the data's order: the product with ``Bs`` comes last, so the
    copy between the two is of ``C Bt^T`` (M, n_t, d), not of an array of the data's size, and the
    subtraction and the energies summed from it run on contiguous memory)."""
    P = times_s(fs.B, np.ascontiguousarray(times_t(C, ft.B)))
    return np.subtract(Z, P, out=P if out is None else out)


def _right(A, B, d):
    """``A`` (r, k * d) read as (r, k, d), times ``B`` (k, c) along k: (r, c * d), one 2-D product."""
    r, k = A.shape[0], B.shape[0]
    AB = A.reshape(r, k, d).transpose(0, 2, 1).reshape(r * d, k) @ B  # (r * d, c)
    return AB.reshape(r, d, -1).transpose(0, 2, 1).reshape(r, -1)


def times_s(A, X):
    """``A @ X`` along the first axis of ``X`` ``(r, c, d)``: ``(A.shape[0], c, d)``."""
    r, c, d = X.shape
    return (A @ X.reshape(r, c * d)).reshape(-1, c, d)


def times_t(X, A):
    """``X`` ``(r, c, d)`` times ``A^T`` along its second axis, ``A`` ``(c', c)``: ``(r, c', d)``."""
    r, c, d = X.shape
    out = A @ np.ascontiguousarray(X.transpose(1, 0, 2)).reshape(c, r * d)
    return out.reshape(-1, r, d).transpose(1, 0, 2)


def solve_s(f, H):
    """``G^-1 H`` along the first axis of ``H`` ``(M, c, d)``."""
    M, c, d = H.shape
    return f.solve(np.ascontiguousarray(H).reshape(M, c * d)).reshape(M, c, d)


def solve_t(H, f, contiguous=True):
    """``H G^-1`` along the second axis of ``H`` ``(r, N, d)`` (``G`` symmetric); not ``contiguous``:
    a transposed view of the ``(N, r, d)`` solution."""
    r, N, d = H.shape
    out = f.solve(np.ascontiguousarray(H.transpose(1, 0, 2)).reshape(N, r * d)).reshape(N, r, d).transpose(1, 0, 2)
    return np.ascontiguousarray(out) if contiguous else out
