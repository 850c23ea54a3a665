"""The one solve of a tensor block: the dispatch (:func:`tensor_path`) and every path under it.

The package docstring (:mod:`funcnets.learn.tensor`) describes the paths and
their conventions.

>>> tensor_path(False), tensor_path(True)
('scattered', 'grid')
"""

import warnings

import numpy as np
import scipy.sparse as sp

from ..._validation import check_weights
from ...bases.bspline_kernels import SplineRows
from ...errors import DataError, SingularSystemError, SmoothingWeightWarning, warn
from .._null_space import dense, normal_rss
from ..solution import MAX_CONDITION, NORMAL_LIMIT, REFINE_ABOVE  # the solvers' one set of tolerances
from ..smoothing import check_penalty, choose_roughness, edf, weight_scale
from ._equations import DENSE_LIMIT as _DENSE_LIMIT, Augmented, Solved, factorize, refine  # noqa: F401 (its old home)
from ._grid import GridFactor, solve_grid, times_s, times_t
from ._normal import TensorNormal, _KernelCells, _accumulate, _scatter, face_splitting, scattered_inputs
from ._result import ErrorStats, TensorSolution, as_matrix, check_values, qr_lstsq, singular_error, undetermined

__all__ = ["solve_tensor_lstsq", "tensor_path", "PATHS", "solve_tensor_normal", "solve_scattered",
           "grid_normal_equations", "GridFactor", "solve_grid_factors", "QR_ROWS_LIMIT"]

_SCATTERED = ("scattered-cholesky", "scattered-cholesky+refined", "scattered-qr", "scattered-cholesky+penalty",
              "scattered-cholesky+constraints", "scattered-cholesky+penalty+constraints")

#: The paths of :func:`tensor_path`, each with the ``method`` names its solutions report.
PATHS = {
    "grid": ("grid-cholesky", "grid-cholesky+refined", "grid-qr"),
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
        ``C = Bs^+ Z Bt^+T`` on one :class:`GridFactor` per direction
        (:mod:`~funcnets.learn.tensor._grid`): by the Cholesky factor of
        each ``B^T B`` when ``cond(Bs) cond(Bt) <= REFINE_ABOVE``
        (``"grid-cholesky"``), with one step of refinement on the exact
        residual up to ``NORMAL_LIMIT`` (``"grid-cholesky+refined"``, as the
        scattered path), else by one thin QR per direction (``"grid-qr"``).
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
        ``"gcv"``; see :func:`solve_tensor_normal`.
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
        return solve_scattered(Bs, Bt, values, weights, max_condition, penalty, constraints)
    Bs, Bt, Z, scalar = _grid_inputs(Bs, Bt, values)
    if path == "grid-rows":
        return solve_scattered(*_grid_as_scattered(Bs, Bt, Z, scalar, weights), max_condition, penalty, constraints)
    weights = _grid_weights(weights, Z.shape[:2], "solve_tensor_lstsq")
    if path == "grid":
        return _solve_grid(Bs, Bt, Z, scalar, weights, max_condition)
    sol = solve_tensor_normal(_grid_normal(Bs, Bt, Z, scalar, weights), max_condition=max_condition,
                              penalty=penalty, constraints=constraints)
    sol.method = sol.method.replace("scattered", "grid-normal", 1)
    return sol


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
    Bs, Bt, Z, scalar = _grid_inputs(Bs, Bt, values)
    return _grid_normal(Bs, Bt, Z, scalar, _grid_weights(weights, Z.shape[:2], "grid_normal_equations"))


def _grid_normal(Bs, Bt, Z, scalar, weights):
    """:func:`grid_normal_equations` of checked inputs (:func:`_grid_inputs`, :func:`_grid_weights`)."""
    Bs, Bt = dense(Bs), dense(Bt)
    (n_s, M), (n_t, N) = Bs.shape, Bt.shape
    ws, wt = (np.ones(n_s), np.ones(n_t)) if weights is None else weights
    Gs, Gt = Bs.T @ (Bs * ws[:, None]), Bt.T @ (Bt * wt[:, None])
    d = Z.shape[2]
    Zw = Z * ws[:, None, None] * wt[None, :, None]
    H = times_t(times_s(Bs.T, Zw), Bt.T)  # Bs^T W Z W Bt (M, N, d)
    bb = np.sum(Z * Zw, axis=(0, 1))
    support = (int(np.max(np.sum(Bs != 0, axis=1), initial=1)), int(np.max(np.sum(Bt != 0, axis=1), initial=1)))
    G = sp.csr_array(sp.kron(sp.csr_array(Gs), sp.csr_array(Gt)))
    n_data = int(np.count_nonzero(ws)) * int(np.count_nonzero(wt))  # rows of weight 0 are not data
    return TensorNormal(G, H.reshape(M * N, d), bb, n_data, (M, N), support, scalar)


def _grid_inputs(Bs, Bt, values):
    """``(Bs, Bt, Z (n_s, n_t, d), scalar)``: the design matrices and values of a grid, checked."""
    Bs, Bt = as_matrix(Bs, "Bs"), as_matrix(Bt, "Bt")
    Z, scalar = check_values(np.asarray(values, dtype=float), (Bs.shape[0], Bt.shape[0]),
                             f"Bs {Bs.shape}, Bt {Bt.shape}, grid")
    return Bs, Bt, Z, scalar


def _grid_weights(weights, shape, owner):
    """The pair ``(ws, wt)`` of per-row and per-column weights of a grid of ``shape``, checked (None
    stays None): the one check of the weights of both Kronecker paths."""
    if weights is None:
        return None
    if _full_grid_weights(weights):
        raise DataError(
            f"The 'weights' parameter of {owner} must be a pair (ws, wt) of per-row and per-column "
            f"weights, shapes ({shape[0]},) and ({shape[1]},). Got {type(weights).__name__} instead; "
            "solve_tensor_lstsq(..., grid=True) takes a full (n_s, n_t) array of weights.")
    return tuple(check_weights(w, (n,), owner, per=f"grid {line}")
                 for w, n, line in zip(weights, shape, ("row", "column")))


def _full_grid_weights(weights):
    return weights is not None and not (isinstance(weights, tuple) and len(weights) == 2)


def _grid_as_scattered(Bs, Bt, Z, scalar, weights):
    """The rows of a grid with full ``(n_s, n_t)`` weights, as a scattered problem."""
    n_s, n_t = Z.shape[:2]
    w = check_weights(weights, (n_s, n_t), "solve_tensor_lstsq", per="grid point")
    rows, cols = np.repeat(np.arange(n_s), n_t), np.tile(np.arange(n_t), n_s)
    vals = Z.reshape(n_s * n_t, -1)
    return sp.csr_array(Bs)[rows], sp.csr_array(Bt)[cols], vals[:, 0] if scalar else vals, w.ravel()


# ------------------------------------------------------------------------- scattered


def _scattered_qr(Bs, Bt, values, weights, max_condition):
    """Pivoted QR of the dense row-wise Kronecker design: the accuracy of QR, ``cond(A)`` not its square
    (None where it has more than :data:`QR_ROWS_LIMIT` entries)."""
    Bs, Bt = (B.matrix() if isinstance(B, SplineRows) else B for B in (Bs, Bt))
    if Bs.shape[0] * Bs.shape[1] * Bt.shape[1] > QR_ROWS_LIMIT:
        return None
    Bs, Bt, Z, w, scalar = scattered_inputs(Bs, Bt, values, weights)
    (n, M), N = Bs.shape, Bt.shape[1]
    c, residual, rank, condition, _, _ = qr_lstsq(face_splitting(Bs, Bt), Z, w)
    limit = MAX_CONDITION if max_condition is None else float(max_condition)
    n_data = n if w is None else int(np.count_nonzero(w))
    if rank < M * N or condition > limit:
        raise singular_error([], (M, N), condition, limit, n_data)
    rss = np.einsum("nd,nd->d", residual, residual)
    return _result(c.reshape(M, N, -1), scalar, rank, condition, n_data, rss, "scattered-qr",
                   residual if w is None else None)


def _result(C, scalar, rank, condition, n_data, rss, method, residual=None, smoothing=None):
    """The :class:`TensorSolution` of coefficients ``C`` (M, N, d); ``residual`` (n, d), where given, is
    the error at the data, summarized here (and overwritten)."""
    errors = None if residual is None else ErrorStats.of(residual, overwrite=True).summary()
    return TensorSolution(coefficients=C[..., 0] if scalar else C, rank=int(rank), condition=float(condition),
                          n_data=int(n_data), rss=rss, method=method, shape=C.shape[:2], errors=errors,
                          smoothing=smoothing)


# ------------------------------------------------------------------------------ grid


def solve_grid_factors(fs, ft, Z, limit=MAX_CONDITION, projected=None):
    """The grid coefficients ``(M, N, d)`` of ``Z`` ``(n_s, n_t, d)`` from two :class:`GridFactor`,
    by the one separable solve (:func:`~funcnets.learn.tensor._grid.solve_grid`), or None where
    the factors do not determine them (rank below ``M N`` or condition above ``limit``).

    ``projected`` (``Q_s^T Z`` for the QR solve this once was) is deprecated: the separable solve
    does not need it, so it cannot change the answer, and giving it warns (a caller that keeps one
    direction passes ``solve_grid`` its ``half``).

    >>> import numpy as np
    >>> from funcnets.learn.tensor import GridFactor, solve_grid_factors
    >>> B = np.vander(np.linspace(0, 1, 5), 2)                  # two basis functions on five grid lines
    >>> C = solve_grid_factors(GridFactor(B), GridFactor(B), (B @ np.ones((2, 2)) @ B.T)[..., None])
    >>> bool(np.allclose(C[..., 0], 1.0))
    True
    """
    if projected is not None:
        warnings.warn("solve_grid_factors(projected=...) is deprecated and has no effect: the separable "
                      "solve does not use Q_s^T Z. Leave it out.", DeprecationWarning, stacklevel=2)
    sol = solve_grid(fs, ft, Z, limit)
    return None if sol is None else sol.coefficients


def _solve_grid(Bs, Bt, Z, scalar, weights, max_condition):
    """The ``"grid"`` path on checked inputs (:func:`_grid_inputs`, :func:`_grid_weights`)."""
    (n_s, M), (n_t, N) = Bs.shape, Bt.shape
    Bs, Bt = (B if isinstance(B, sp.csr_array) else sp.csr_array(B, dtype=float) for B in (Bs, Bt))
    if weights is not None:
        ws, wt = np.sqrt(weights[0]), np.sqrt(weights[1])
        Bs, Bt = sp.csr_array(sp.diags_array(ws) @ Bs), sp.csr_array(sp.diags_array(wt) @ Bt)
        Z = Z * ws[:, None, None] * wt[None, :, None]
    limit = MAX_CONDITION if max_condition is None else float(max_condition)
    empty_s = np.flatnonzero(np.bincount(Bs.indices[Bs.data != 0], minlength=M) == 0)
    empty_t = np.flatnonzero(np.bincount(Bt.indices[Bt.data != 0], minlength=N) == 0)
    if len(empty_s) or len(empty_t) or n_s < M or n_t < N:
        empty = [(i, j) for i in empty_s for j in range(N)]
        empty += [(i, j) for j in empty_t for i in range(M) if i not in set(empty_s)]
        if not empty:
            raise undetermined(f"A {n_s} x {n_t} grid cannot determine {M} x {N} coefficients: each "
                               "direction needs at least as many grid lines as basis functions")
        raise singular_error(sorted(empty), (M, N), np.inf, limit, n_s * n_t)
    fs, ft = GridFactor(Bs), GridFactor(Bt)
    sol = solve_grid(fs, ft, Z, limit)
    if sol is None:
        raise singular_error([], (M, N), fs.qr()[3] * ft.qr()[3], limit, n_s * n_t)
    # the residual's rows (in either order: no copy) are summarized and overwritten: unweighted, the error at the data
    residual = sol.residual if sol.residual.flags.c_contiguous else sol.residual.transpose(1, 0, 2)
    rows = residual.reshape(-1, Z.shape[2])
    rss = np.einsum("nd,nd->d", rows, rows)
    return _result(sol.coefficients, scalar, sol.rank, sol.condition, len(rows), rss, sol.method,
                   rows if weights is None else None)


# ------------------------------------------------------------------- normal equations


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
        (:func:`funcnets.learn.smoothing.choose_weight`).  ``P`` may be a
        dict ``{name: matrix}`` of candidates: with ``"gcv"`` the one with the
        lowest score is used (:func:`funcnets.learn.smoothing.choose_roughness`),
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
    solved, smoothing = _solve(normal, max_condition, penalty, constraints)
    rss = np.maximum(normal_rss(normal.G, normal.h, normal.bb, solved.coefficients), 0.0)
    return _solution(normal, solved, smoothing, penalty, constraints, rss, gradient)


def solve_scattered(Bs, Bt, values, weights=None, max_condition=None, penalty=None, constraints=None,
                    residual=False, keep_normal=False):
    """The scattered path: normal equations, then exact residuals (and refinement); a plain system too
    ill-conditioned for the normal equations by QR (:func:`tensor_path`).

    ``residual=True`` keeps the residual pass's rows ``z - A c`` (n, d) as the
    solution's ``residual`` where that pass is of the final coefficients
    (unweighted, not refined) and by the compiled kernels (the rows in the
    points' order); else ``residual`` is None.  Where it keeps them, the
    solution's ``errors`` are left to the rows (None: nothing summed over them).

    ``keep_normal=True`` keeps the :class:`TensorNormal` the solve accumulated
    (``G = A^T W A``, ``h``, ``bb``: that of
    :func:`~funcnets.learn.tensor.tensor_normal_equations` on the same rows) as
    the solution's ``normal``, for a caller that works on the same system again
    (knot removal prices every knot from ``G``); None where the solve was by
    QR, and without the keyword.  A plain solve (no penalty or constraints) of
    at most :data:`~funcnets.learn.tensor._equations.DENSE_LIMIT` unknowns sums
    ``G`` dense with the compiled kernels, as its factorization takes it (no
    sparse matrix built and converted).
    """
    plain = penalty is None and constraints is None  # then pivoted QR of the rows where Cholesky cannot
    normal, blocks, local = _accumulate(*scattered_inputs(Bs, Bt, values, weights), dense=plain)
    rows = (lambda *_: _scattered_qr(Bs, Bt, values, weights, max_condition)) if plain else None
    out = _solve(normal, max_condition, penalty, constraints, rows)
    if isinstance(out, TensorSolution):
        out.normal = None
        return out
    solved, smoothing = out
    refines = _refines(penalty, constraints, solved.factor.condition)
    # unweighted and final: the residual pass also gives the errors at the data (no second pass)
    keep = residual and isinstance(blocks, _KernelCells)  # (the kernels' residual rows are in the points' order)
    stats = (_KeptResidual() if keep else ErrorStats()) if weights is None and not refines else None
    rss, corr = blocks.residuals(solved.coefficients, refines, stats)
    sol = _solution(normal, solved, smoothing, penalty, constraints, rss, lambda c: _scatter(local, corr, c.shape[0]))
    sol.errors = None if stats is None else stats.summary()
    sol.residual = getattr(stats, "residual", None)
    sol.normal = normal if keep_normal else None
    return sol


class _KeptResidual:
    """Where :class:`ErrorStats` would sum the residual pass's rows, ``solve_scattered(residual=True)``
    keeps them (the kernels' own array, made for this pass) and sums nothing: the caller has the rows."""

    residual = None

    def add(self, r, overwrite=False):
        self.residual = r

    def summary(self):
        return None


def _refines(penalty, constraints, condition):
    """Whether a solve takes one step of iterative refinement: plain, and above REFINE_ABOVE."""
    return penalty is None and constraints is None and condition > REFINE_ABOVE


# -------------------------------------------------------------------------------- solve


def _solve(normal, max_condition, penalty, constraints, rows=None):
    """``(Solved, smoothing info)`` for the summed normal equations (``rows``: :meth:`BackEnd.solve`'s,
    for a plain system: then its TensorSolution where it solved)."""
    M, N = normal.shape
    limit = min(NORMAL_LIMIT, MAX_CONDITION if max_condition is None else float(max_condition))
    if normal.n_data <= 0:
        raise DataError(f"No data were accumulated for the {M} x {N} tensor fit.")
    if penalty is None:
        return _solve_with(normal, limit, None, constraints, rows=rows)
    P, weight = check_penalty(penalty, M * N)
    candidates = P if isinstance(P, dict) else {None: P}
    if isinstance(weight, str):
        return _solve_choosing(normal, limit, candidates, constraints, penalty)
    (name, P), = candidates.items()
    smoothing = {"weight": weight} if name is None else {"weight": weight, "roughness": name}
    return _solve_with(normal, limit, (P, weight, smoothing), constraints, penalty)


def _solve_choosing(normal, limit, candidates, constraints, penalty):
    """:func:`_solve` with the weight, and the penalty among ``candidates``, chosen by GCV.

    Every candidate is solved at its weight (:func:`funcnets.learn.smoothing.choose_roughness`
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
        return out[1]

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


def _solve_with(normal, limit, weighted, constraints, penalty=None, rows=None):
    """:func:`_solve` for a chosen ``(P, weight, smoothing info)`` (or None: no penalty), by the
    augmented back-end of the one solve (:class:`~funcnets.learn.tensor._equations.Augmented`)."""
    P, weight, smoothing = (None, 0.0, None) if weighted is None else weighted
    system = Augmented(normal.G, normal.h, constraints, P, (normal.support, normal.shape))
    constraints = constraints if system.Kc is not None else None
    refuse = lambda factor, _: _refusal(normal, factor.condition, limit, penalty, constraints)  # noqa: E731
    solved = system.solve(weight, limit, refuse, rows, check=lambda A: _starved(normal, A, limit))
    if not isinstance(solved, Solved):  # the rows solved it
        return solved
    if smoothing is not None and "edf" not in smoothing:
        dof = edf(normal.G, solved.matrix, solved.factor.solve, constraints)
        if dof is not None:
            smoothing["edf"] = dof
    return solved, smoothing


def _starved(normal, A, limit):
    """Refuse a system in which some basis functions see neither data, penalty nor constraints."""
    M, N = normal.shape
    diag = A.diagonal()
    if np.any(diag <= 0):
        empty = [(int(q // N), int(q % N)) for q in np.flatnonzero(diag <= 0)]
        raise singular_error(sorted(empty), (M, N), np.inf, limit, normal.n_data)


def _refusal(normal, condition, limit, penalty, constraints):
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
    return undetermined(
        f"The data and {' and '.join(parts)} do not determine all {M} x {N} coefficients "
        f"(condition number {condition:.3g} > {limit:.3g}): some combination of coefficients is "
        "seen by neither", "A roughness penalty leaves its null space to the data: for the "
        "thin-plate energy a plane (at least three points not on a line), for the third-order "
        "energy a quadratic (six points not on a conic). ")


def _too_heavy(normal, penalty, limit):
    """``(weight, moderate)`` when a fixed weight, not the data, makes the system ill-conditioned."""
    P, weight = penalty
    if isinstance(weight, str):
        return None
    P = sp.csr_array(next(iter(P.values())) if isinstance(P, dict) else P, dtype=float)  # one, if fixed
    moderate = weight_scale(normal.G, P)  # the smoothing search's unit: the penalty weighs as the data
    if not weight > moderate:
        return None
    factor = factorize(normal.G + moderate * P, (normal.support, normal.shape))
    return (float(weight), float(moderate)) if factor.solve is not None and factor.condition <= limit else None


def _solution(normal, solved, smoothing, penalty, constraints, rss, gradient=None):
    """The TensorSolution of the summed normal equations' ``solved``, refined once by ``gradient(c)``
    (``A^T W (z - A c)``) where :func:`_refines` says so: the one ending of both normal-equation paths."""
    c, condition, (M, N) = solved.coefficients, solved.factor.condition, normal.shape
    method = "scattered-cholesky" + "+penalty" * (penalty is not None) + "+constraints" * (constraints is not None)
    if gradient is not None and _refines(penalty, constraints, condition):
        c, rss = refine(solved, normal.G, gradient(c), rss)
        method += "+refined"
    return _result(c.reshape(M, N, -1), normal.scalar, M * N, condition, normal.n_data, rss, method,
                   smoothing=smoothing)
