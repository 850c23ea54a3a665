"""The banded Cholesky solve of many right-hand sides, as loops for numba to compile.

:class:`~funcnets.learn.tensor._grid.BandCholesky` solves ``G X = Y`` with
``G = L L^T`` for the ``r`` columns of ``Y`` at once.  Its numpy path works by
blocks of rows (a few matrix products a block); here the two substitutions
are one loop nest each, row by row, the ``k`` sub-diagonals of ``L`` applied
to whole rows of ``Y`` (contiguous: ``r`` values), so the work is the
``4 k M r`` operations of the substitutions and nothing else -- no inverted
diagonal blocks to make when the factor is made, no block copies per solve.

The module imports nothing: :func:`compiled` compiles the two substitutions of :func:`band_solve`
with the numba that :func:`funcnets.bases.bspline_kernels.kernels` loads
(``cache=True``: numba's on-disk cache, once after an install), so numba is
never imported by ``import funcnets`` and ``FUNCNETS_KERNELS`` chooses here as
it does for the B-spline kernels (``numpy``: never; ``auto``: where numba
imports).  Without it :func:`band_solve` is plain Python (the tests run it
so on small systems) and the blocks run.
"""

import functools

__all__ = ["band_solve", "band_forward", "band_backward", "compiled"]


def compiled(kernels, forward=False):
    """The compiled :func:`band_solve` (``forward``: :func:`band_forward`), with the numba of the kernels
    module ``kernels`` (made once)."""
    return _compile(kernels.numba, band_forward) if forward else _compiled_solve(kernels.numba)


@functools.cache
def _compile(numba, kernel):
    return numba.njit(cache=True, nogil=True, error_model="numpy")(kernel)


@functools.cache
def _compiled_solve(numba):
    """:func:`band_solve` of the two compiled substitutions (each compiled once, on its own)."""
    forward, backward = _compile(numba, band_forward), _compile(numba, band_backward)
    return lambda band, Y: backward(band, forward(band, Y))


def band_forward(band, Y):
    """``Y`` overwritten by ``L^-1 Y`` (the first substitution of :func:`band_solve`): for a quadratic
    form ``y^T G^-1 y = |L^-1 y|^2`` at half a solve's work."""
    k1, M = band.shape
    r = Y.shape[1]
    for i in range(M):  # L z = y, from the first row
        for o in range(1, min(k1, i + 1)):
            lik = band[o, i - o]
            for c in range(r):
                Y[i, c] -= lik * Y[i - o, c]
        inv = 1.0 / band[0, i]
        for c in range(r):
            Y[i, c] *= inv
    return Y


def band_backward(band, Y):
    """``Y`` overwritten by ``L^-T Y`` (the second substitution of :func:`band_solve`)."""
    k1, M = band.shape
    r = Y.shape[1]
    for i in range(M - 1, -1, -1):  # L^T x = z, from the last row
        for o in range(1, min(k1, M - i)):
            lki = band[o, i]
            for c in range(r):
                Y[i, c] -= lki * Y[i + o, c]
        inv = 1.0 / band[0, i]
        for c in range(r):
            Y[i, c] *= inv
    return Y


def band_solve(band, Y):
    """``Y`` overwritten by ``(L L^T)^-1 Y``: ``band`` ``(k + 1, M)`` the lower band of ``L`` in
    LAPACK's storage (``L[i, i - o] = band[o, i - o]``, what ``pbtrf`` returns), ``Y`` ``(M, r)``
    C-contiguous: :func:`band_forward`, then :func:`band_backward`."""
    return band_backward(band, band_forward(band, Y))
