"""The band of the inverse of a banded symmetric positive definite matrix (selected inversion).

The effective degrees of freedom of a penalized fit, ``trace((G + lam P)^-1 G)``,
need only the entries of the inverse inside the band of ``G``: for ``A = U^T U``
(``U`` the banded upper Cholesky factor) the entries ``Z = A^-1`` within the band
follow row by row from the last one (the recurrence of Takahashi, Fagan and
Chen, 1973, for the sparse inverse) ::

    Z[i, j] = -(1 / U[i, i]) sum_{i < k <= i + b} U[i, k] Z[k, j]      (i < j <= i + b)
    Z[i, i] = (1 / U[i, i]) (1 / U[i, i] - sum_{i < k <= i + b} U[i, k] Z[k, i])

Taken a block of rows at a time, the recurrence is a few dense products per
block, so the band of the inverse costs ``O(K b^2)``, the same order as the
factorization, where the dense inverse costs ``O(K^3)``.  :mod:`funcnets.learn.smoothing` uses it to choose a
smoothing weight for tensor fits too large for its dense eigenproblem.

Storage is LAPACK's upper band form, as :func:`scipy.linalg.cholesky_banded`
takes it: ``ab[b + i - j, j] = A[i, j]`` for ``i <= j <= i + b``.

Examples
--------
>>> import numpy as np
>>> import scipy.linalg as sla
>>> A = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 2.0]])
>>> U = sla.cholesky_banded(upper_band(A, 1))
>>> Z = inverse_band(U)
>>> bool(np.allclose(Z[1], np.diagonal(np.linalg.inv(A))))
True
>>> bool(np.isclose(trace_of_product(Z, upper_band(A, 1)), 3.0))   # trace(A^-1 A)
True
"""

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ._takahashi import compiled

__all__ = ["bandwidth", "upper_band", "inverse_band", "trace_of_product"]


#: Rows a block of the compiled recurrence (its products are BLAS, its triangular solves loops: on the
#: 80 x 80 DEM's band, 243, blocks of 32 to 48 rows are the fastest, 128 takes 1.6x as long).
COMPILED_BLOCK = 48


def bandwidth(A):
    """The largest ``|i - j|`` over the nonzeros of ``A`` (dense or sparse)."""
    if sp.issparse(A):
        coo = sp.coo_array(A)
        return int(np.max(np.abs(coo.row - coo.col), initial=0))
    i, j = np.nonzero(np.asarray(A))
    return int(np.max(np.abs(i - j), initial=0))


def upper_band(A, b):
    """``A`` (dense or sparse, symmetric) in upper band storage of bandwidth ``b``: ``(b + 1, K)``."""
    K = A.shape[0]
    ab = np.zeros((b + 1, K))
    if sp.issparse(A):
        A = sp.dia_array(sp.triu(sp.csr_array(A)))
        for offset, row in zip(A.offsets, A.data):
            if 0 <= offset <= b:
                ab[b - offset, offset:] = row[offset:K]
        return ab
    A = np.asarray(A, dtype=float)
    for k in range(min(b, K - 1) + 1):
        ab[b - k, k:] = np.diagonal(A, k)
    return ab


def inverse_band(U, block=None):
    """The band of ``(U^T U)^-1`` in the storage of ``U``, the upper band Cholesky factor.

    The rows are taken ``block`` at a time from the last (default: the bandwidth,
    between 16 and 128), so that each step is a few dense products: for the rows
    ``I`` and the ``b`` rows ``J`` after them, ``Z[I, J] = -U[I, I]^-1 U[I, J] Z[J, J]``
    and ``Z[I, I] = U[I, I]^-1 (U[I, I]^-T - U[I, J] Z[J, I])``.

    With numba (the ``fast`` extra) and from
    :data:`~funcnets.learn.smoothing._takahashi.MIN_UNKNOWNS` unknowns the
    same recurrence runs compiled and without the GIL
    (:mod:`funcnets.learn.smoothing._takahashi`, ``block`` default
    :data:`COMPILED_BLOCK`), with the same results to rounding.
    """
    b1, K = U.shape
    b = b1 - 1
    kernel = compiled(K)
    if kernel is not None:
        return kernel(np.asfortranarray(U, dtype=float).T, COMPILED_BLOCK if block is None else int(block)).T
    return _numpy_recurrence(U, int(np.clip(b, 16, 128)) if block is None else int(block))


def _numpy_recurrence(U, block):
    """:func:`inverse_band` on numpy and LAPACK: a block's rows in dense ``(m, m + b + 1)`` arrays.

    Row ``p`` of a block holds the columns ``p .. p + b`` of its band, so the
    band's rows go in and out of the dense arrays through a skewed view
    (:func:`_skewed`), without index arrays.
    """
    b1, K = U.shape
    b = b1 - 1
    RU = np.zeros((K, b1))  # RU[k, d] = U[k, k + d] (0 past K)
    for d in range(b1):
        RU[:K - d, d] = U[b - d, d:]
    R = np.zeros((K, b1))  # R[k, d] = Z[k, k + d]
    end = K
    while end > 0:
        start = max(0, end - block)
        m, nj = end - start, min(end + b, K) - end
        dense = np.zeros((m, m + b1))
        _skewed(dense, b1)[:] = RU[start:end]
        Uii, Uij = dense[:, :m], dense[:, m:m + nj]
        Zij = np.zeros((m, nj))
        if nj:
            upper = np.zeros((nj, nj + b1))
            _skewed(upper, b1)[:] = R[end:end + nj]
            Zjj = upper[:, :nj] + np.triu(upper[:, :nj], 1).T
            Zij = -sla.solve_triangular(Uii, Uij @ Zjj, check_finite=False)
        inv_t = sla.solve_triangular(Uii, np.eye(m), trans="T", check_finite=False)
        Zii = sla.solve_triangular(Uii, inv_t - Uij @ Zij.T, check_finite=False)
        out = np.zeros((m, m + b1))
        out[:, :m], out[:, m:m + nj] = Zii, Zij
        R[start:end] = _skewed(out, b1)
        end = start
    Z = np.zeros_like(U)
    for d in range(b1):
        Z[b - d, d:] = R[:K - d, d]
    return Z


def _skewed(dense, width):
    """The view ``V[p, d] = dense[p, p + d]`` (``d < width``) of a C-contiguous 2-D array, writable."""
    step = dense.strides[1]
    return np.lib.stride_tricks.as_strided(dense, shape=(dense.shape[0], width), strides=(dense.strides[0] + step, step))


def trace_of_product(Z, B):
    """``trace(Z B)`` for symmetric ``Z`` and ``B`` in the same upper band storage."""
    b = Z.shape[0] - 1  # (no temporaries; fastest where Z and B share their memory layout)
    return float(np.dot(Z[b], B[b]) + 2.0 * np.einsum("ij,ij->", Z[:b], B[:b]))
