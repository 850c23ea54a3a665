"""Compiled B-spline kernels: spans and basis values per point, tensor evaluation, normal equations.

An optional accelerator of the scattered tensor-product path.  With numba
installed (``pip install "funcnets[fast]"``, wheels for every supported
Python, nothing to build) these loops replace, point by point:

* scipy's ``BSpline.design_matrix`` (a knot span guessed from a table of
  equal bins and checked, and the ``degree + 1`` nonzero basis values by the
  Cox-de Boor recursion with the knot differences' reciprocals, into
  preallocated buffers);
* scipy's ``NdBSpline`` for :class:`~funcnets.surface.BSplineSurface` values
  at scattered points (derivatives and normals follow: they are surfaces too);
* the sort of the scattered rows into knot cells: each row's products are
  added straight into the block of its cell ``(span_s, span_t)`` of the
  normal equations (:mod:`funcnets.learn.tensor_normal`; on nets whose
  per-cell sums outgrow a core's cache, strip by strip of cells, one strip
  per knot span in s, by a counting sort of the points), and the residual
  pass (residual sum of squares, errors at the data, per-cell ``A^T r`` for
  iterative refinement) walks the rows the same way.

Without numba everything runs on numpy and scipy, with the same results to
rounding.  The environment variable ``FUNCNETS_KERNELS`` chooses:

``auto`` (default)
    the kernels when numba is installed and the problem is large enough for
    them to pay (:data:`MIN_FIT_ROWS`, :data:`MIN_EVAL_POINTS`);
``numpy``
    never the kernels (numba is not even imported);
``numba``
    the kernels whenever they apply, whatever the size; an error if numba is
    missing.

It is read at every call, so it can be changed at run time (the tests
compare both paths this way).  numba is imported on the first use, not by
``import funcnets``.  The kernels compile on their first use after an
install into numba's on-disk cache (about eight seconds for the fit and the
evaluation kernels on a 2-core machine) and load from it later (a few
tenths of a second, once per process).

Examples
--------
>>> import numpy as np
>>> from scipy.interpolate import BSpline
>>> knots = np.r_[0, 0, 0, 0, 0.5, 1, 1, 1, 1]
>>> x = np.array([0.0, 0.3, 1.0])
>>> first, values = basis_rows(x, knots, 3)
>>> first.tolist()                      # the first nonzero function of each row
[0, 0, 1]
>>> dense = BSpline.design_matrix(x, knots, 3).toarray()
>>> bool(np.allclose(dense[[0, 1, 2], [0, 0, 1]], values[:, 0]))
True
"""

import functools
import os

import numpy as np

from ..errors import ParameterError

__all__ = ["ENV_VAR", "MIN_FIT_ROWS", "MIN_EVAL_POINTS", "kernels", "SplineRows", "basis_rows",
           "evaluate_tensor"]

ENV_VAR = "FUNCNETS_KERNELS"
# Sizes from which ``auto`` uses the kernels.  Measured warm on the 2-core development machine
# (one BLAS thread, CPU time): fit_surface of 400 points, 8 x 8, 0.93 ms against 1.6 ms on the
# numpy path, 1e3 points 0.93 against 1.5 ms, 1e5 points 35 against 67 ms; evaluation of a
# 43 x 43 cubic surface at 100 points 0.062 against NdBSpline's 0.080 ms, 1e6 points 0.16
# against 0.21 s.  So the kernels pay, warm, from about 100 points, and the thresholds sit at
# that break-even.  The first use in a process also loads numba and the cached kernels (about
# a quarter of a second, once); a short-lived process with little data can set
# FUNCNETS_KERNELS=numpy to skip it.
#: Scattered rows from which a tensor fit uses the kernels (``auto``).
MIN_FIT_ROWS = 200
#: Scattered points from which surface evaluation uses the kernels (``auto``).
MIN_EVAL_POINTS = 100
_MODES = ("auto", "numpy", "numba")


def mode():
    """The value of ``FUNCNETS_KERNELS`` (``auto`` when unset), checked."""
    return _mode_of(os.environ.get(ENV_VAR, "auto"))


@functools.lru_cache(maxsize=16)
def _mode_of(raw):
    """:func:`mode` of the variable's text ``raw`` (kept: the solves ask for it on every call, the
    variable may change between them; a refused text is not kept)."""
    value = raw.strip().lower() or "auto"
    if value not in _MODES:
        raise ParameterError(
            f"The environment variable {ENV_VAR} must be one of {', '.join(_MODES)}. "
            f"Got {value!r} instead.")
    return value


def kernels(size=None, minimum=0):
    """The compiled kernels module, or None where they are off, missing or would not pay.

    Parameters
    ----------
    size : int, optional
        The number of points of the job; with ``minimum``, below it (and in
        ``auto`` mode) the answer is None.
    minimum : int
        The size from which the kernels pay (:data:`MIN_FIT_ROWS`, ...).

    Raises
    ------
    ParameterError
        ``FUNCNETS_KERNELS=numba`` but numba cannot be imported.
    """
    which = mode()
    if which == "numpy" or (which == "auto" and size is not None and size < minimum):
        return None
    module = _load()
    if module is None and which == "numba":
        raise ParameterError(
            f"{ENV_VAR}=numba asks for the compiled kernels, but numba cannot be imported. "
            "Install it (pip install \"funcnets[fast]\") or unset the variable.")
    return module


@functools.cache
def _load():
    try:
        import numba  # noqa: F401  (the kernels module imports without it, as plain Python)
    except ImportError:
        return None
    from . import _bspline_numba

    return _bspline_numba


class SplineRows:
    """The design matrix of a B-spline basis at points ``x``, held as the points.

    The compiled kernels compute its rows from ``x`` as they need them;
    :meth:`matrix` builds scipy's sparse design matrix for the numpy path.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Points inside the domain ``[knots[degree], knots[n_basis]]`` (checked
        by :meth:`of_basis`; the constructor trusts them).
    knots : ndarray
        The full (clamped) knot vector, ``n_basis + degree + 1`` knots.
    degree : int

    Examples
    --------
    >>> import numpy as np
    >>> rows = SplineRows(np.array([0.25, 1.0]), np.r_[0, 0, 0.5, 1, 1], 1)
    >>> rows.shape
    (2, 3)
    >>> rows.matrix().toarray().tolist()
    [[0.5, 0.5, 0.0], [0.0, 0.0, 1.0]]
    """

    def __init__(self, x, knots, degree):
        self.x = np.ascontiguousarray(x, dtype=float)
        self.knots = np.array(knots, dtype=float)  # a writable copy: one compiled signature
        self.degree = int(degree)
        self.n_basis = len(self.knots) - self.degree - 1
        self._matrix = None
        self._rows = None

    def hold_rows(self):
        """Compute every point's row once, by the kernel, and hold it: ``(first, values)`` as
        :func:`basis_rows` (or None without the kernels).  The tensor solves then read the held rows
        (``accumulate_supports``) instead of computing them from the points on each pass."""
        K = kernels()
        if K is not None and self._rows is None:
            first, values = np.empty(len(self.x), dtype=np.int64), np.empty((len(self.x), self.degree + 1))
            K.basis_rows(*self.kernel_args(), first, values)
            self._rows = first, values
        return self._rows

    @property
    def held_rows(self):
        """The rows :meth:`hold_rows` computed, or None."""
        return self._rows

    @classmethod
    def of_basis(cls, basis, x):
        """The rows of a fitted :class:`~funcnets.bases.BSpline` basis at ``x``.

        Values that are not finite raise the basis' own error, as its
        ``design_matrix`` does; values outside its domain raise a DataError
        (the kernels hold no tangent lines: rows are of values in the domain).
        """
        x = np.asarray(x, dtype=float)
        knots, degree = np.asarray(basis.knots, dtype=float), int(basis.degree)
        lo, hi = knots[degree], knots[len(knots) - degree - 1]
        if x.ndim != 1 or (x.size and not (x.min() >= lo and x.max() <= hi)):
            basis.design_matrix(x)  # raises its DataError naming what is wrong
            basis._check_range(x)
            raise AssertionError("the basis accepted values outside its domain")  # pragma: no cover
        return cls(x, knots, degree)

    @property
    def shape(self):
        return (self.x.shape[0], self.n_basis)

    def kernel_args(self):
        """``(x, knots, degree, n_basis)``, the compiled kernels' view of the rows."""
        return self.x, self.knots, self.degree, self.n_basis

    def matrix(self):
        """scipy's sparse design matrix ``(n, n_basis)`` (CSR), built once."""
        if self._matrix is None:
            from scipy.interpolate import BSpline

            self._matrix = BSpline.design_matrix(self.x, self.knots, self.degree, extrapolate=True)
        return self._matrix


def basis_rows(x, knots, degree):
    """The nonzero B-splines at each point: first index and ``degree + 1`` values.

    Row ``r`` of the design matrix is ``values[r]`` at columns
    ``first[r], ..., first[r] + degree``.  Uses the compiled kernel when
    enabled, else scipy (``BSpline.design_matrix``).

    Parameters
    ----------
    x : array_like, shape (n,)
        Points in ``[knots[degree], knots[-degree - 1]]``.
    knots : array_like
    degree : int

    Returns
    -------
    first : ndarray of int64, shape (n,)
    values : ndarray, shape (n, degree + 1)
    """
    rows = SplineRows(x, knots, degree)
    K = kernels()
    if K is None:
        B = rows.matrix().tocsr()
        k = degree + 1
        return B.indices.reshape(-1, k)[:, 0].astype(np.int64), B.data.reshape(-1, k).copy()
    first = np.empty(rows.shape[0], dtype=np.int64)
    values = np.empty((rows.shape[0], degree + 1))
    K.basis_rows(*rows.kernel_args(), first, values)
    return first, values


def evaluate_tensor(s, t, knots, degree, control_points):
    """``sum_ij P[i, j] N_i(s) N_j(t)`` at scattered points with the compiled kernel.

    Parameters
    ----------
    s, t : ndarray, shape (n,)
        Points inside the two domains (not checked here).
    knots : (U, V)
    degree : (p, q)
    control_points : ndarray, shape (M, N, d)

    Returns
    -------
    ndarray, shape (n, d)

    Raises
    ------
    ParameterError
        The kernels are switched off or numba is missing (see :func:`kernels`).
    """
    K = kernels()
    if K is None:
        raise ParameterError(f"evaluate_tensor needs the compiled kernels; {ENV_VAR} is "
                             f"{mode()!r} or numba is not installed.")
    s, t = np.ascontiguousarray(s, dtype=float), np.ascontiguousarray(t, dtype=float)
    P = np.array(control_points, dtype=float)  # small writable copies: one compiled signature
    out = np.empty((s.shape[0], P.shape[2]))
    U, V = (np.array(k, dtype=float) for k in knots)
    K.evaluate(s, t, U, int(degree[0]), V, int(degree[1]), P, out)
    return out
