"""The Takahashi recurrence of :mod:`funcnets.learn.smoothing._selected_inverse`, compiled (numba).

The same blocked recurrence as :func:`~funcnets.learn.smoothing._selected_inverse.inverse_band`'s
numpy path -- the rows ``I`` of a block and the ``b`` rows ``J`` after them,
``Z[I, J] = -U[I, I]^-1 U[I, J] Z[J, J]`` and
``Z[I, I] = U[I, I]^-1 (U[I, I]^-T - U[I, J] Z[J, I])`` -- as one loop nest:
the two products a block are BLAS (``np.dot``), the triangular solves are
row recurrences, ``Z[J, J]`` is carried from block to block as a dense
window (not gathered from the band again), and the whole runs without the
GIL (``nogil``), so that the
weight searches of ``roughness="auto"``'s energies, one thread each, run on
two cores side by side where the numpy path's many small calls keep them
waiting on each other.

numba is the optional ``fast`` extra; it is imported on the first call of
:func:`compiled`, never by ``import funcnets``, and the compiled function
goes to numba's on-disk cache (about 6 s once after an install; loading it,
with numba itself, about a third of a second once a process).  ``FUNCNETS_KERNELS``
(:mod:`funcnets.bases.bspline_kernels`) chooses as it does for the B-spline
kernels: ``numpy`` never compiles, ``numba`` always does (an error without
numba), ``auto`` from :data:`MIN_UNKNOWNS` unknowns when numba is installed.
Without numba :func:`band_recurrence` is plain Python (the tests run it so
on small matrices); :func:`compiled` then answers None and the numpy path
runs, with the same results to rounding.
"""

import functools

import numpy as np

from ...bases.bspline_kernels import kernels, mode

__all__ = ["MIN_UNKNOWNS", "compiled", "band_recurrence"]

#: Unknowns from which ``auto`` uses the compiled recurrence (below, the numpy path takes a few
#: milliseconds, less than loading numba in a process that has not).
MIN_UNKNOWNS = 1000


def band_recurrence(Ut, block):
    """The band of ``(U^T U)^-1``, transposed like ``Ut``, ``block`` rows at a time from the last.

    ``Ut``: the upper band Cholesky factor in LAPACK's band storage, transposed
    (``Ut[j, b + i - j] = U[i, j]``, ``(K, b + 1)``, C-contiguous: the
    transpose of what :func:`scipy.linalg.cholesky_banded` returns, without a
    copy).  Returns ``Zt``, ``(K, b + 1)``, the same way: ``Zt.T`` is the band
    of the inverse in the storage of ``U``.
    """
    K, b1 = Ut.shape
    b = b1 - 1
    Zt = np.zeros((K, b1))
    W = np.zeros((0, 0))  # Z[J, J] of the next block, from the blocks after it (window)
    end = K
    while end > 0:
        start = max(0, end - block)
        m = end - start
        nj = min(end + b, K) - end
        Uii = np.zeros((m, m))
        Uij = np.zeros((m, nj))
        for p in range(m):
            i = start + p
            for d in range(min(b1, K - i)):
                if p + d < m:
                    Uii[p, p + d] = Ut[i + d, b - d]
                else:
                    Uij[p, p + d - m] = Ut[i + d, b - d]
        Zij = np.zeros((m, nj))
        S = np.zeros((m, m))
        if nj > 0:
            Zij = np.dot(Uij, W)
            row = np.zeros(nj)
            for p in range(m - 1, -1, -1):  # Zij = -Uii^-1 (Uij W), a row at a time from the last
                row[:] = Zij[p]
                for q in range(p + 1, m):
                    u = Uii[p, q]
                    for c in range(nj):
                        row[c] += u * Zij[q, c]  # (Zij[q] is already -Y[q] of Uii Y = Uij W)
                inv = -1.0 / Uii[p, p]
                for c in range(nj):
                    Zij[p, c] = inv * row[c]
            S = np.dot(Uij, np.ascontiguousarray(Zij.T))  # S[p, q] = sum_k U[i_p, k] Z[k, i_q], k in J
        Zii = np.zeros((m, m))
        acc = np.zeros(m)
        for p in range(m - 1, -1, -1):  # Zii's rows from the last, each with its column (symmetric)
            for j in range(p, m):
                acc[j] = S[p, j]
            for q in range(p + 1, m):
                u = Uii[p, q]
                for j in range(p, m):
                    acc[j] += u * Zii[q, j]
            inv = 1.0 / Uii[p, p]
            for j in range(p + 1, m):
                Zii[p, j] = Zii[j, p] = -inv * acc[j]
            acc[p] = S[p, p]
            for q in range(p + 1, m):
                acc[p] += Uii[p, q] * Zii[q, p]
            Zii[p, p] = inv * (inv - acc[p])
        for p in range(m):
            i = start + p
            for d in range(min(b1, K - i)):
                Zt[i + d, b - d] = Zii[p, p + d] if p + d < m else Zij[p, p + d - m]
        n = min(start + b, K) - start  # the next block's window Z[J', J']: this block's rows, then W's
        Wn = np.empty((n, n))
        for x in range(n):
            if x < m:
                for y in range(min(m, n)):
                    Wn[x, y] = Zii[x, y]
                for y in range(m, n):
                    Wn[x, y] = Zij[x, y - m]
            else:
                for y in range(m):
                    Wn[x, y] = Zij[y, x - m]
                for y in range(m, n):
                    Wn[x, y] = W[x - m, y - m]
        W = Wn
        end = start
    return Zt


def compiled(K):
    """The compiled :func:`band_recurrence` for ``K`` unknowns, or None (the numpy path runs).

    Raises
    ------
    ParameterError
        ``FUNCNETS_KERNELS=numba`` but numba cannot be imported.
    """
    which = mode()
    if which == "numpy" or (which == "auto" and K < MIN_UNKNOWNS):
        return None
    function = _jit()
    if function is None and which == "numba":
        kernels()  # numba cannot be imported: the B-spline kernels' error says what to install
    return function


@functools.cache
def _jit():
    try:
        import numba
    except ImportError:
        return None
    return numba.njit(cache=True, nogil=True, error_model="numpy")(band_recurrence)
