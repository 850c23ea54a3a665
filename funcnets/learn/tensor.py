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

One dispatch
------------
:func:`tensor_path` is the one place that decides how a tensor block is
solved, from the problem: its layout, weights, penalty and constraints
(:data:`PATHS` lists the paths); the size and the conditioning then decide
within a path (dense or banded Cholesky, Cholesky or QR).  Every solve of a
tensor block goes through it -- ``fn.fit`` and ``fit_surface``
(:meth:`~funcnets.learn.tensor_block.TensorBlock.solve`), the streamed fit
(:func:`solve_tensor_normal` on the summed chunks, refined by a pass over
them) and the size sweeps of :mod:`funcnets.surface.sweep` (which keep one
:class:`GridFactor` per direction and size and call :func:`solve_grid_factors`).
Whether the compiled kernels (:mod:`funcnets.bases.bspline_kernels`) or numpy
build the scattered normal equations is an implementation detail below it.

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

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .._validation import check_weights
from ..bases.bspline_kernels import SplineRows
from ..errors import SingularSystemError
from .lstsq import MAX_CONDITION, REFINE_ABOVE  # the solvers' one set of tolerances
from .tensor_normal import (TensorNormal, face_splitting, scattered_inputs, solve_scattered,
                            solve_tensor_normal, tensor_normal_equations)
from .tensor_result import ErrorStats, TensorSolution, as_matrix, check_values, singular_error

__all__ = ["TensorSolution", "solve_tensor_lstsq", "tensor_path", "PATHS", "ErrorStats", "TensorNormal",
           "tensor_normal_equations", "solve_tensor_normal", "grid_normal_equations", "GridFactor",
           "solve_grid_factors", "QR_ROWS_LIMIT"]

_SCATTERED = ("scattered-cholesky", "scattered-cholesky+refined", "scattered-qr", "scattered-cholesky+penalty",
              "scattered-cholesky+constraints", "scattered-cholesky+penalty+constraints")

#: The paths of :func:`tensor_path`, each with the ``method`` names its solutions report.
PATHS = {
    "grid": ("grid-cholesky", "grid-qr"),
    "grid-normal": ("grid-normal-cholesky+penalty", "grid-normal-cholesky+constraints",
                    "grid-normal-cholesky+penalty+constraints"),
    "grid-rows": _SCATTERED,
    "scattered": _SCATTERED,
}

#: Most entries ``n * M * N`` of the dense row-wise Kronecker design that the scattered path
#: factorizes by QR when the normal equations are too ill-conditioned (8 bytes each).
QR_ROWS_LIMIT = 50_000_000


def tensor_path(grid, weights=None, penalty=None, constraints=None):
    """The path that solves a tensor block: the one dispatch of the tensor solvers.

    Returns one key of :data:`PATHS`:

    ``"grid"``
        Gridded, unpenalized, unconstrained, unweighted or weighted per grid
        row and column (a pair ``(ws, wt)``): the separable solve
        ``C = Bs^+ Z Bt^+T``, by one Cholesky factorization per direction when
        ``cond(Bs) cond(Bt) <= REFINE_ABOVE`` (``"grid-cholesky"``), else by
        one thin QR per direction (``"grid-qr"``, :class:`GridFactor`).
    ``"grid-normal"``
        Gridded with a penalty or constraints: the Kronecker normal
        equations ``Gs (x) Gt`` (:func:`grid_normal_equations`), solved as the
        scattered ones are.
    ``"grid-rows"``
        Gridded with a full ``(n_s, n_t)`` array of weights (not separable):
        its rows as scattered data.
    ``"scattered"``
        The normal equations accumulated cell by cell (compiled kernels or
        numpy), dense or banded Cholesky, one step of refinement on the exact
        residual above ``REFINE_ABOVE``.  A plain (unpenalized, unconstrained)
        system too ill-conditioned for the normal equations
        (:data:`~funcnets.learn.lstsq.NORMAL_LIMIT`) is solved by pivoted QR
        of the dense row-wise Kronecker design (``"scattered-qr"``) when it has
        at most :data:`QR_ROWS_LIMIT` entries.

    >>> tensor_path(True), tensor_path(True, penalty=(None, "gcv")), tensor_path(False)
    ('grid', 'grid-normal', 'scattered')
    >>> import numpy as np
    >>> tensor_path(True, weights=np.ones((3, 4))), tensor_path(True, weights=(np.ones(3), np.ones(4)))
    ('grid-rows', 'grid')
    """
    if not grid:
        return "scattered"
    if _full_grid_weights(weights):
        return "grid-rows"
    return "grid" if penalty is None and constraints is None else "grid-normal"


def solve_tensor_lstsq(Bs, Bt, values, *, grid=False, weights=None, max_condition=None,
                       penalty=None, constraints=None):
    """Least-squares coefficients of a tensor-product expansion.

    Minimizes ``sum_r w_r |values_r - sum_ij C_ij Bs[r, i] Bt[r, j]|^2``, by the
    path :func:`tensor_path` chooses.

    Parameters
    ----------
    Bs, Bt : ndarray, scipy.sparse matrix or SplineRows
        Design matrices of the s- and t-bases.  Scattered: ``(n, M)`` and
        ``(n, N)`` at the same points (or both
        :class:`~funcnets.bases.bspline_kernels.SplineRows`: the compiled
        kernels compute the rows from the points).  Grid: ``(n_s, M)`` and
        ``(n_t, N)``.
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
        :data:`~funcnets.learn.lstsq.MAX_CONDITION`; the normal equations are
        trusted up to :data:`~funcnets.learn.lstsq.NORMAL_LIMIT`, and a plain
        scattered system beyond is solved by QR (:func:`tensor_path`).
    penalty : (P, weight), optional
        A quadratic penalty ``weight * c^T P c`` on the coefficients in
        natural order (``c[i * N + j] = C[i, j]``), ``weight`` a number or
        ``"gcv"``; see :func:`~funcnets.learn.tensor_normal.solve_tensor_normal`.
    constraints : (K, k), optional
        Linear equality constraints ``K c = k`` met exactly.  With a penalty
        or constraints both layouts are solved through the normal equations
        (:func:`grid_normal_equations` on a grid).

    Returns
    -------
    TensorSolution
        ``method`` names the path taken (:data:`PATHS`).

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
    path = tensor_path(grid, weights, penalty, constraints)
    if path == "scattered":
        return _solve_scattered(Bs, Bt, values, weights, max_condition, penalty, constraints)
    Bs, Bt = as_matrix(Bs, "Bs"), as_matrix(Bt, "Bt")
    values = np.asarray(values, dtype=float)
    if path == "grid":
        return _solve_grid(Bs, Bt, values, weights, max_condition)
    if path == "grid-normal":
        normal = grid_normal_equations(Bs, Bt, values, weights)
        sol = solve_tensor_normal(normal, max_condition=max_condition, penalty=penalty,
                                  constraints=constraints)
        sol.method = sol.method.replace("scattered", "grid-normal", 1)
        return sol
    return _solve_scattered(*_grid_as_scattered(Bs, Bt, values, weights), max_condition, penalty, constraints)


def grid_normal_equations(Bs, Bt, values, weights=None):
    """The :class:`TensorNormal` of gridded data, ``G = Gs (x) Gt`` and ``h = vec(Bs^T Z Bt)``.

    ``values`` is ``(n_s, n_t)`` or ``(n_s, n_t, d)``; ``weights`` None or a
    pair ``(ws, wt)`` of per-row and per-column weights.

    >>> import numpy as np
    >>> B = np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]])
    >>> normal = grid_normal_equations(B, B, np.ones((3, 3)))
    >>> normal.shape, normal.n_data
    ((2, 2), 9)
    """
    Bs, Bt = as_matrix(Bs, "Bs"), as_matrix(Bt, "Bt")
    Bs = Bs.toarray() if sp.issparse(Bs) else Bs
    Bt = Bt.toarray() if sp.issparse(Bt) else Bt
    (n_s, M), (n_t, N) = Bs.shape, Bt.shape
    Z, scalar = check_values(np.asarray(values, dtype=float), (n_s, n_t),
                             f"Bs {Bs.shape}, Bt {Bt.shape}, grid")
    ws, wt = np.ones(n_s), np.ones(n_t)
    if weights is not None:
        ws = check_weights(weights[0], (n_s,), "grid_normal_equations", whole=False)
        wt = check_weights(weights[1], (n_t,), "grid_normal_equations", whole=False)
    Gs, Gt = Bs.T @ (Bs * ws[:, None]), Bt.T @ (Bt * wt[:, None])
    d = Z.shape[2]
    Zw = Z * ws[:, None, None] * wt[None, :, None]
    H = _right((Bs.T @ Zw.reshape(n_s, n_t * d)), Bt, d)  # Bs^T W Z W Bt -> (M, N * d)
    bb = np.sum(Z * Zw, axis=(0, 1))
    support = (int(np.max(np.sum(Bs != 0, axis=1), initial=1)), int(np.max(np.sum(Bt != 0, axis=1), initial=1)))
    G = sp.csr_array(sp.kron(sp.csr_array(Gs), sp.csr_array(Gt)))
    n_data = int(np.count_nonzero(ws)) * int(np.count_nonzero(wt))  # rows of weight 0 are not data
    return TensorNormal(G, H.reshape(M * N, d), bb, n_data, (M, N), support, scalar)


def _full_grid_weights(weights):
    return weights is not None and not (isinstance(weights, tuple) and len(weights) == 2)


def _grid_as_scattered(Bs, Bt, values, weights):
    """The rows of a grid with full ``(n_s, n_t)`` weights, as a scattered problem."""
    n_s, n_t = Bs.shape[0], Bt.shape[0]
    w = check_weights(weights, (n_s, n_t), "solve_tensor_lstsq", per="grid point")
    rows, cols = np.repeat(np.arange(n_s), n_t), np.tile(np.arange(n_t), n_s)
    vals = values.reshape(n_s * n_t, *values.shape[2:])
    return sp.csr_array(Bs)[rows], sp.csr_array(Bt)[cols], vals, w.ravel()


# ------------------------------------------------------------------------- scattered


def _solve_scattered(Bs, Bt, values, weights, max_condition, penalty, constraints):
    """The scattered path: normal equations, or QR where they are too ill-conditioned (plain only)."""
    try:
        return solve_scattered(Bs, Bt, values, weights, max_condition, penalty, constraints)
    except SingularSystemError as err:
        if penalty is not None or constraints is not None or getattr(err, "starved", False):
            raise
        matrices = [B.matrix() if isinstance(B, SplineRows) else B for B in (Bs, Bt)]
        if matrices[0].shape[0] * matrices[0].shape[1] * matrices[1].shape[1] > QR_ROWS_LIMIT:
            raise
        return _scattered_qr(*matrices, values, weights, max_condition)


def _scattered_qr(Bs, Bt, values, weights, max_condition):
    """Pivoted QR of the dense row-wise Kronecker design: the accuracy of QR, ``cond(A)`` not its square."""
    Bs, Bt, Z, w, scalar = scattered_inputs(Bs, Bt, values, weights)
    (n, M), N = Bs.shape, Bt.shape[1]
    A, b = face_splitting(Bs, Bt), Z
    if w is not None:
        sw = np.sqrt(w)[:, None]
        A, b = A * sw, Z * sw
    Q, R, piv = sla.qr(A, mode="economic", pivoting=True, check_finite=False)
    sv = sla.svdvals(R)
    condition = float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf
    rank = int(np.count_nonzero(sv > sv[0] * max(A.shape) * np.finfo(float).eps))
    limit = MAX_CONDITION if max_condition is None else float(max_condition)
    n_data = n if w is None else int(np.count_nonzero(w))
    if rank < M * N or condition > limit:
        raise singular_error([], (M, N), condition, limit, n_data)
    c = np.empty((M * N, b.shape[1]))
    c[piv] = sla.solve_triangular(R, Q.T @ b, check_finite=False)
    residual = b - A @ c
    errors = None
    if w is None:
        stats = ErrorStats()
        stats.add(residual)
        errors = stats.summary()
    C = c.reshape(M, N, -1)
    return TensorSolution(coefficients=C[..., 0] if scalar else C, rank=rank, condition=condition,
                          n_data=n_data, rss=np.einsum("nd,nd->d", residual, residual),
                          method="scattered-qr", shape=(M, N), errors=errors)


# ------------------------------------------------------------------------------ grid


class GridFactor:
    """One direction of a grid solve: its design matrix (dense), thin QR, rank and condition.

    The grid's least-squares solution is separable (module docstring), so a
    factor depends on one direction alone: the size sweeps of
    :mod:`funcnets.surface.sweep` keep one per direction and size and combine
    them with :func:`solve_grid_factors`, as :func:`solve_tensor_lstsq`'s
    ``"grid-qr"`` path does.

    >>> import numpy as np
    >>> f = GridFactor(np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]]))
    >>> f.rank, round(f.condition, 6)
    (2, 1.224745)
    """

    def __init__(self, B):
        self.B = B.toarray() if sp.issparse(B) else np.asarray(B, dtype=float)
        self.Q, self.R = sla.qr(self.B, mode="economic")
        sv = sla.svdvals(self.R)
        tol = sv[0] * max(self.B.shape) * np.finfo(float).eps
        self.rank = int(np.sum(sv > tol))
        self.condition = float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf

    def project(self, Z):
        """``Q^T Z`` for grid values ``Z`` (n_s, n_t, d) or (n_s, n_t * d): ``(M, n_t * d)``."""
        return self.Q.T @ Z.reshape(Z.shape[0], -1)


def solve_grid_factors(fs, ft, Z, limit=MAX_CONDITION, projected=None):
    """The grid coefficients ``(M, N, d)`` ``R_s^-1 (Q_s^T Z Q_t) R_t^-T`` from two :class:`GridFactor`.

    ``Z`` is ``(n_s, n_t, d)``; ``projected``: ``fs.project(Z)`` when already
    computed (a sweep does it once per size in s).  Returns None where the
    factors do not determine the coefficients (rank below ``M N`` or condition
    above ``limit``): the caller decides what that means.
    """
    M, N = fs.R.shape[0], ft.R.shape[0]
    if fs.rank * ft.rank < M * N or fs.condition * ft.condition > limit:
        return None
    d = Z.shape[2]
    Ys = fs.project(Z) if projected is None else projected
    Y = Ys @ ft.Q if d == 1 else _right(Ys, ft.Q, d)  # Qs^T Z Qt -> (M, N * d)
    C = sla.solve_triangular(fs.R, Y).reshape(M, N, d)
    C = sla.solve_triangular(ft.R, C.transpose(1, 0, 2).reshape(N, M * d))
    return np.ascontiguousarray(C.reshape(N, M, d).transpose(1, 0, 2))


def _solve_grid(Bs, Bt, values, weights, max_condition):
    Bs_sparse, Bt_sparse = sp.csr_array(Bs), sp.csr_array(Bt)
    (n_s, M), (n_t, N) = Bs.shape, Bt.shape
    Z, scalar = check_values(values, (n_s, n_t), f"Bs {Bs.shape}, Bt {Bt.shape}, grid")
    if weights is not None:
        ws = np.sqrt(check_weights(weights[0], (n_s,), "solve_tensor_lstsq", per="grid row"))
        wt = np.sqrt(check_weights(weights[1], (n_t,), "solve_tensor_lstsq", per="grid column"))
        Bs_sparse = sp.csr_array(sp.diags_array(ws) @ Bs_sparse)
        Bt_sparse = sp.csr_array(sp.diags_array(wt) @ Bt_sparse)
        Bs, Bt = Bs_sparse, Bt_sparse
        Z = Z * ws[:, None, None] * wt[None, :, None]
    limit = MAX_CONDITION if max_condition is None else float(max_condition)
    empty_s = np.flatnonzero(np.bincount(Bs_sparse.indices[Bs_sparse.data != 0], minlength=M) == 0)
    empty_t = np.flatnonzero(np.bincount(Bt_sparse.indices[Bt_sparse.data != 0], minlength=N) == 0)
    if len(empty_s) or len(empty_t) or n_s < M or n_t < N:
        empty = [(i, j) for i in empty_s for j in range(N)]
        empty += [(i, j) for j in empty_t for i in range(M) if i not in set(empty_s)]
        if not empty:
            raise SingularSystemError(
                f"A {n_s} x {n_t} grid cannot determine {M} x {N} coefficients: each "
                "direction needs at least as many grid lines as basis functions. "
                "Use fewer basis functions or more data."
            )
        raise singular_error(sorted(empty), (M, N), np.inf, limit, n_s * n_t)
    fast = _grid_cholesky(Bs_sparse, Bt_sparse, Z, scalar, weights is None)
    if fast is not None:
        return fast
    fs, ft = GridFactor(Bs), GridFactor(Bt)
    C = solve_grid_factors(fs, ft, Z, limit)
    if C is None:
        raise singular_error([], (M, N), fs.condition * ft.condition, limit, n_s * n_t)
    d = Z.shape[2]
    residual = Z - _right(fs.B @ C.reshape(M, N * d), ft.B.T, d).reshape(n_s, n_t, d)  # Z - Bs C Bt^T
    return _grid_solution(C, residual, scalar, fs.rank * ft.rank, fs.condition * ft.condition, "grid-qr",
                          weights is None)


def _grid_cholesky(Bs, Bt, Z, scalar, unweighted):
    """The grid solve by one small Cholesky factorization per direction, or None.

    ``C = Gs^-1 (Bs^T Z Bt) Gt^-1`` with ``Gs = Bs^T Bs``, ``Gt = Bt^T Bt``, every
    product with a design matrix sparse.  It squares each direction's condition
    number, so it is taken only when ``cond(Bs) cond(Bt) <= REFINE_ABOVE`` (the
    usual case for B-splines on well-spread grid lines); otherwise the QR path
    keeps the accuracy of QR.
    """
    (n_s, M), (n_t, N) = Bs.shape, Bt.shape
    factors, conditions = [], []
    for B in (Bs, Bt):
        G = (B.T @ B).toarray()
        try:
            factor = sla.cho_factor(G, lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            return None
        rcond, _ = sla.lapack.dpocon(factor[0], np.max(np.sum(np.abs(G), axis=0)), uplo="L")
        if not rcond > 0:
            return None
        factors.append(factor)
        conditions.append(np.sqrt(1.0 / rcond))
    condition = conditions[0] * conditions[1]
    if condition > REFINE_ABOVE:
        return None
    d = Z.shape[2]
    H = Bs.T @ Z.reshape(n_s, n_t * d)  # (M, n_t d)
    H = (Bt.T @ H.reshape(M, n_t, d).transpose(1, 0, 2).reshape(n_t, M * d))  # (N, M d)
    C = sla.cho_solve(factors[1], H, check_finite=False).reshape(N, M, d).transpose(1, 0, 2)
    C = sla.cho_solve(factors[0], np.ascontiguousarray(C).reshape(M, N * d), check_finite=False)
    C = C.reshape(M, N, d)
    left = Bs @ C.reshape(M, N * d)  # (n_s, N d)
    X = np.ascontiguousarray(left.reshape(n_s, N, d).transpose(1, 0, 2)).reshape(N, n_s * d)
    pred = Bt @ X  # (n_t, n_s d): the prediction, transposed
    # residual^T written over the prediction: one array of the data's size, no other
    residual_t = pred.reshape(n_t, n_s, d)
    np.subtract(Z.transpose(1, 0, 2), residual_t, out=residual_t)
    return _grid_solution(C, residual_t, scalar, M * N, condition, "grid-cholesky", unweighted)


def _grid_solution(C, residual, scalar, rank, condition, method, unweighted):
    """The TensorSolution of a grid solve from its ``(M, N, d)`` coefficients and residual.

    ``residual`` is ``(n_s, n_t, d)`` or its transpose ``(n_t, n_s, d)`` (only its rows
    are summarized); it is overwritten.
    """
    rows = residual.reshape(-1, residual.shape[2])
    rss = np.einsum("nd,nd->d", rows, rows)
    errors = None
    if unweighted:  # the residual is the error at the data: summarize it once, here
        stats = ErrorStats()
        stats.add(rows, overwrite=True)
        errors = stats.summary()
    return TensorSolution(
        coefficients=C[..., 0] if scalar else C,
        rank=rank,
        condition=float(condition),
        n_data=len(rows),
        rss=rss,
        method=method,
        shape=C.shape[:2],
        errors=errors,
    )


def _right(A, B, d):
    """``A`` (r, k * d) read as (r, k, d), times ``B`` (k, c) along k: (r, c * d), one 2-D product."""
    r, k = A.shape[0], B.shape[0]
    AB = A.reshape(r, k, d).transpose(0, 2, 1).reshape(r * d, k) @ B  # (r * d, c)
    return AB.reshape(r, d, -1).transpose(0, 2, 1).reshape(r, -1)
