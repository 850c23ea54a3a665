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
  Kronecker product ``Bs (x) Bt``, whose least-squares solution separates,
  ``C = Gs^-1 Bs^T Z Bt Gt^-1`` with ``G = B^T B``: one banded Cholesky
  factor per direction (:class:`GridFactor`), sparse products and solves of
  many right-hand sides at once (no inverse of a whole ``G`` is formed).
  Above ``cond(Bs) cond(Bt) = REFINE_ABOVE`` the solution takes one step of
  iterative refinement on the exact residual, and beyond ``NORMAL_LIMIT``
  each direction is factorized by a thin QR instead, ``C = Rs^-1 (Qs^T Z Qt)
  Rt^-T``: the error then grows with ``cond(Bs) cond(Bt)``, not its square.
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
(:meth:`TensorBlock.solve`), the streamed fit
(:func:`solve_tensor_normal` on the summed chunks, refined by a pass over
them), the size sweeps of :mod:`funcnets.surface.sweep` and the rounds of a
fit to a tolerance (:mod:`funcnets.surface.tolerance_grid`), which keep one
:class:`GridFactor` per direction and size or knot vector and call the one
separable solve (``_grid.solve_grid``; :func:`solve_grid_factors` wraps it).
Whether the compiled kernels (:mod:`funcnets.bases.bspline_kernels`) or numpy
build the scattered normal equations is an implementation detail below it.

Layout
------
``_solve``
    The one module that solves a tensor block: :func:`tensor_path` and
    :func:`solve_tensor_lstsq` (the grid's normal
    equations, scattered normal equations with dense or banded Cholesky and
    refinement, QR of ill-conditioned scattered systems) and
    :func:`solve_tensor_normal` for summed normal equations.
``_grid``
    The one separable grid solve: a direction's :class:`GridFactor` (its
    sparse design, banded Cholesky factor with one condition estimate, QR on
    demand) and ``solve_grid`` on two of them.
``_equations``
    The one solve of penalized, constrained normal equations, for the
    tensor block (its augmented, banded back-end) and the general learner
    (:mod:`funcnets.learn.solvers.lstsq`, its null-space back-end): one
    factorization, one refinement step, one refusal.
``_normal``
    The accumulation of the scattered normal equations cell by cell
    (:class:`TensorNormal`, :func:`tensor_normal_equations`), by the compiled
    kernels or numpy.
``_block``
    The block of a model (:class:`TensorBlock`): its design matrices, mean
    shift, penalty and result as the learner's ``Solution``.
``_result``
    :class:`TensorSolution`, :class:`ErrorStats`, the input checks and errors.

The old module paths ``funcnets.learn.tensor_block``, ``tensor_normal`` and
``tensor_result`` re-export these names.

Conventions
-----------
``C`` is indexed ``C[i, j]`` with ``i`` the s-basis (rows of the control net)
and ``j`` the t-basis; flattened unknowns are ``i * N + j`` (C order).  Values
may carry a trailing axis of ``d`` outputs (x, y, z of a surface); the
factorization is shared and the coefficients come back ``(M, N, d)``.
``weights`` multiply the squared residuals.  ``condition`` is the 2-norm
condition number of the (weighted) design matrix ``A`` -- exact on the
``"grid-qr"`` path; elsewhere the square root of a 1-norm estimate of
``cond(G) = cond(A)**2`` (on the grid, the product of the two directions'):
LAPACK's ``pocon`` for dense factors, and the same Hager-Higham estimate on a
banded factor.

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

from ._block import TensorBlock, TensorDesign, predict_tensor
from ._normal import TensorNormal, tensor_normal_equations
from ._result import ErrorStats, TensorSolution
from ._solve import (PATHS, QR_ROWS_LIMIT, GridFactor, grid_normal_equations, solve_grid_factors, solve_scattered,
                     solve_tensor_lstsq, solve_tensor_normal, tensor_path)

__all__ = ["TensorSolution", "solve_tensor_lstsq", "tensor_path", "PATHS", "ErrorStats", "TensorNormal",
           "tensor_normal_equations", "solve_tensor_normal", "grid_normal_equations", "GridFactor",
           "solve_grid_factors", "QR_ROWS_LIMIT", "solve_scattered", "TensorBlock", "TensorDesign", "predict_tensor"]
