"""Size sweeps that share their work across the sizes of a selection.

:func:`funcnets.surface.select_surface` fits the same data at every
``(M, N)`` of a range.  A tensor-product fit is made of two one-dimensional
halves, and the half in s does not depend on N (nor the half in t on M), so
a sweep does each half once per size instead of once per cell:

- **design matrices**: ``B_M(s)`` once per M, ``B_N(t)`` once per N (and the
  rows of every cross-validation fold cut from them once);
- **grids** (unweighted): the least-squares solution is separable,
  ``C = R_M^-1 (Q_M^T Z Q_N) R_N^-T`` with the thin QR factorizations
  ``B_M = Q_M R_M`` and ``B_N = Q_N R_N``: the one separable solve of
  :mod:`funcnets.learn.tensor` (``_grid.solve_grid`` on one
  :class:`~funcnets.learn.tensor.GridFactor` per direction and size) by QR,
  the accuracy of QR for every cell of a table whatever its conditioning.  The
  sweep factorizes each ``B_M`` and ``B_N`` once and projects the data once
  per M (``Q_M^T Z``); a cell is then one product with ``Q_N``, two
  triangular solves and its residual:
  ``M + N`` one-dimensional problems for the whole ``M x N`` table, not
  ``M x N`` two-dimensional ones;
- **cross-validation** (and scattered or weighted data): the normal
  equations of a cell are a sum over the data
  (:class:`funcnets.learn.tensor_normal.TensorNormal`), so they are
  accumulated once per fold; the system of training fold f is the total
  minus fold f.

A cell computes what the engine path (:func:`~funcnets.surface.fit_surface`
with the data's parameters) computes, to rounding.  A cell the sweep cannot
vouch for -- a size the data do not determine, a knot span without data, a
condition number past the solver's limit or above the one where the engine
refines its solution -- is fitted by the engine path itself, so its errors,
and the messages of the sizes that fail, are those of ``fit_surface``.

Examples
--------
>>> import numpy as np
>>> from funcnets.surface.api import prepare_data
>>> s = t = np.linspace(0, 1, 30)
>>> S, T = np.meshgrid(s, t, indexing="ij")
>>> sweep = SizeSweep(prepare_data((np.sin(3 * S) * T)[..., None], params=(s, t)), "uniform")
>>> cell = sweep.fit(6, 5, 3)
>>> cell.surface.size, bool(cell.rms < 1e-2)
((6, 5), True)
"""

from collections import OrderedDict
from dataclasses import replace

import numpy as np
import scipy.sparse as sp

from ..errors import DataError, FuncNetError, SingularSystemError
from ..learn._select import cross_validated
from ..learn.tensor import ErrorStats, GridFactor, predict_tensor, solve_tensor_normal, tensor_normal_equations
from ..learn.solvers.streamed import tensor_gradient
from ..learn.tensor._grid import solve_grid
from ..learn.tensor._solve import _grid_as_scattered
from .bspline_surface import BSplineSurface
from .knots import resolve_knots
from .learner import _spline_basis, fit_data
from .problem import SurfaceData, check_enough, knot_specs

__all__ = ["SizeSweep", "Cell"]

_KEEP_DENSE = 1 << 20  # entries of a fold's dense design matrix kept for the next cells
_KEEP_BYTES = 1 << 28  # design matrices kept across cells (the least recently used go first)
_DENSE_SYSTEM = 400  # unknowns up to which the fold systems are combined as dense matrices


class Cell:
    """One fitted size of a sweep: the training errors ``mean`` and ``rms`` (distances
    ``|S(s, t) - x|`` at the data, as ``fit_surface``'s metadata), the ``surface`` (made
    when asked for), and whether the engine path fitted it (``engine``)."""

    def __init__(self, size, degree, mean, rms, surface=None, coefficients=None, knots=None):
        self.size, self.degree, self.mean, self.rms = size, degree, mean, rms
        self.engine = surface is not None
        self._surface, self._coefficients, self._knots = surface, coefficients, knots

    @property
    def surface(self):
        if self._surface is None:
            self._surface = BSplineSurface(self._coefficients, self._knots, self.degree)
        return self._surface


class _Side:
    """One direction at one size: knots, basis, design matrix (and its factor, made when needed).

    ``problem`` says why the engine would raise for this direction alone (fewer
    control points than the degree needs, knots it cannot resolve, a basis
    function without data), else None.
    """

    def __init__(self, params, spec, n_basis, degree, direction):
        self.n_basis, self.problem, self._factor = n_basis, None, None
        self.projection, self.parts = None, {}  # made by the sweep when it needs them
        if n_basis < degree + 1:
            self.problem = "too few control points for the degree"  # the engine's ParameterError
            return
        try:
            self.knots = resolve_knots(spec, n_basis, degree, params, direction)
            basis = _spline_basis(degree, np.asarray(self.knots, dtype=float).tobytes())  # the engine's, cached
            basis.check_coverage(params)
            self.B = basis.design_matrix(params)
        except FuncNetError as err:
            self.problem = err

    def nbytes(self):
        """Memory held by the side's matrices (design matrices, their parts, the factor's design and QR)."""
        f = self._factor
        factor = () if f is None else (f.B, *(() if f._qr is None else f._qr[:2]))
        arrays = [getattr(self, "B", None), self.projection, *self.parts.values(), *factor]
        total = 0
        for a in arrays:
            if sp.issparse(a):
                total += a.data.nbytes + a.indices.nbytes + a.indptr.nbytes
            elif isinstance(a, np.ndarray):
                total += a.nbytes
        return total

    def factor(self):
        """The direction's :class:`~funcnets.learn.tensor.GridFactor`, made once."""
        if self._factor is None:
            self._factor = GridFactor(self.B)
        return self._factor


class SizeSweep:
    """The shared work of fitting ``data`` at many sizes (see the module docstring).

    Parameters
    ----------
    data : SurfaceData
        Points with fixed parameters (``select_surface`` passes its data with
        ``method="given"``: no foot-point correction).
    knots : "uniform", "averaging", array or pair of those
        As for :func:`~funcnets.surface.fit_surface`.
    folds : ndarray of int, optional
        The cross-validation fold of every point (flattened for grids).
    smoothing : None, float or "gcv"
        As for :func:`~funcnets.surface.fit_surface`.  A smoothed sweep fits
        every cell (and every training fold, on its own points) through the
        engine path: the shared unpenalized solves do not apply.
    roughness : {"auto", "thin-plate", "thin-plate-3"}
        The energy ``smoothing`` weighs, as for ``fit_surface``.
    """

    def __init__(self, data, knots, folds=None, smoothing=None, roughness="auto"):
        self.data, self.knots, self.folds, self.smoothing = data, knots, folds, smoothing
        self.roughness = roughness
        self._specs = knot_specs(knots)
        self._sides = OrderedDict()
        self.separable = data.layout == "grid" and data.weights is None
        self.flat = data.scattered()
        w = self.flat.weights
        self._w = np.ones(self.flat.n_points) if w is None else w
        self._rows = {"all": None}  # part of the (flattened) points -> their indices
        self._n_folds = 0 if folds is None else int(folds.max()) + 1
        for f in range(self._n_folds):
            self._rows["fold", f] = np.flatnonzero(folds == f)
            self._rows["train", f] = np.flatnonzero(folds != f)
        self._normals, self._buffer = {}, None

    # -- the two directions, once per size --------------------------------------------------
    def side(self, direction, n_basis, degree):
        """The :class:`_Side` of one direction and size, made once and kept while the kept
        sides hold less than ``_KEEP_BYTES`` (large data: the least recently used go)."""
        key = (direction, n_basis, degree)
        if key in self._sides:
            self._sides.move_to_end(key)
            return self._sides[key]
        params = self.data.s if direction == "s" else self.data.t
        spec = self._specs[0] if direction == "s" else self._specs[1]
        side = self._sides[key] = _Side(params, spec, n_basis, degree, direction)
        kept = sum(other.nbytes() for other in self._sides.values())
        while kept > _KEEP_BYTES and len(self._sides) > 2:
            _, old = self._sides.popitem(last=False)
            kept -= old.nbytes()
        return side

    def _designs(self, side_s, side_t, part, dense=False):
        """The two sides' design matrices at the flattened points of ``part`` ("all", ("fold", f) or
        ("train", f)), the one in t dense if ``dense``.  A grid's rows of all points are those of
        the tensor solver's flattening (:func:`~funcnets.learn.tensor._solve._grid_as_scattered`)."""
        if self.data.layout == "grid" and not all(("all", False) in side.parts for side in (side_s, side_t)):
            Bs, Bt, _, _ = _grid_as_scattered(side_s.B, side_t.B, self.data.values, False,
                                              self._w.reshape(self.data.values.shape[:2]))
            side_s.parts["all", False], side_t.parts["all", False] = Bs, Bt
        return self._design(side_s, part), self._design(side_t, part, dense)

    def _design(self, side, part, dense=False):
        """The side's design matrix at the flattened points of ``part``, sparse or dense.  The sparse
        matrices of all points and of each fold are kept (together twice the sparse design), and the
        dense ones of the folds while they are small; the rest is cut when needed."""
        key = (part, dense)
        if key in side.parts:
            return side.parts[key]
        if dense:
            B = self._design(side, part).toarray()
        elif part == "all":  # scattered points (a grid's rows are made by _designs)
            B = side.B
        else:
            B = self._design(side, "all")[self._rows[part]]
        if part == "all" or (part[0] == "fold" and (not dense or B.size <= _KEEP_DENSE)):
            side.parts[key] = B
        return B

    def _part(self, array, part):
        rows = self._rows[part]
        return array if rows is None else array[rows]

    # -- training fits ----------------------------------------------------------------------
    def fit(self, M, N, degree):
        """The :class:`Cell` of size ``(M, N)``; raises what ``fit_surface`` raises for it."""
        if self.smoothing is not None:
            return self._engine_cell(self.data, M, N, degree)
        sides = self.side("s", M, degree), self.side("t", N, degree)
        if self._determined(M, N, degree, sides):
            cell = self._grid_cell(M, N, degree, *sides) if self.separable else \
                self._normal_cell(M, N, degree, *sides)
            if cell is not None:
                return cell
        return self._engine_cell(self.data, M, N, degree)

    def _determined(self, M, N, degree, sides):
        """Whether the engine's checks before its solve pass (else the engine says why not)."""
        if any(side.problem is not None for side in sides):
            return False
        try:
            check_enough(self.data, M, N)
        except DataError:
            return False
        return True

    def _engine_cell(self, data, M, N, degree):
        surf, _ = fit_data(data, (M, N), degree, self.knots, smoothing=self.smoothing, roughness=self.roughness)
        return Cell((M, N), degree, surf.metadata["mean_error"], surf.metadata["rms_error"], surface=surf)

    def _grid_cell(self, M, N, degree, side_s, side_t):
        """The separable grid solve (as the engine's grid solver), from the shared halves.

        The residual goes into an array kept by the sweep (and its errors are summed in
        place): a fresh array of the grid's size per cell would cost more in page faults
        than the arithmetic on it."""
        if self._buffer is None:
            self._buffer = np.empty(self.data.values.shape)
        sol = solve_grid(side_s.factor(), side_t.factor(), self.data.values, half=(0, lambda: self._projection(side_s)),
                         out=self._buffer, qr=True)
        if sol is None:
            return None
        return self._cell(M, N, degree, side_s, side_t, sol.coefficients, sol.residual.reshape(-1, self.data.dim))

    def _projection(self, side_s):
        """``Q_M^T Z`` (M, n_t * d), once per size in s."""
        if side_s.projection is None:
            side_s.projection = side_s.factor().project(self.data.values)
        return side_s.projection

    def _normal_cell(self, M, N, degree, side_s, side_t):
        """Scattered (or weighted grid) data: the normal equations, summed over the folds."""
        total = self._folds(side_s, side_t).total if self._n_folds else self._normal(side_s, side_t, "all")
        C = self._solve(total, side_s, side_t, "all")
        if C is None:
            return None
        residual = self.flat.values - self._predict(side_s, side_t, C, "all")
        return self._cell(M, N, degree, side_s, side_t, C, residual)

    def _solve(self, normal, side_s, side_t, part):
        """The coefficients (M, N, d) from summed normal equations of the points ``part``, as the
        engine's scattered solver finds them (one step of refinement on the exact residual above
        its threshold); None where the engine must decide (a singular or ill-conditioned system)."""
        try:
            solution = solve_tensor_normal(normal, gradient=lambda c: self._gradient(side_s, side_t, part, c))
        except SingularSystemError:
            return None
        return solution.coefficients.reshape(*normal.shape, -1)

    def _gradient(self, side_s, side_t, part, c):
        """``A^T W r`` (M N, d) at the points of ``part`` for coefficients ``c`` (M N, d), from the
        sweep's kept design matrices of the part, by the streamed fit's refinement pass
        (:func:`~funcnets.learn.solvers.streamed.tensor_gradient`)."""
        C = c.reshape(side_s.n_basis, side_t.n_basis, -1)
        r = self._part(self.flat.values, part) - self._predict(side_s, side_t, C, part)
        return tensor_gradient(*self._designs(side_s, side_t, part, dense=True), r, self._part(self._w, part))

    def _cell(self, M, N, degree, side_s, side_t, C, residual):
        """The :class:`Cell` of coefficients ``C`` and the ``residual`` (n, d) at the data (summed in place)."""
        stats = ErrorStats()
        stats.add(residual, overwrite=True)
        e = stats.summary()
        return Cell((M, N), degree, e["distance_mean"], e["distance_rms"], coefficients=C,
                    knots=(side_s.knots, side_t.knots))

    # -- cross-validation -------------------------------------------------------------------
    def cv_rms(self, cell):
        """Root mean squared distance of the points from the fits of ``cell``'s size to the other
        folds (:func:`funcnets.learn._select.cross_validated`, the one cross-validation loop)."""
        (M, N), degree = cell.size, cell.degree
        sides = None if self.smoothing is not None else (self.side("s", M, degree), self.side("t", N, degree))
        folds = self._folds(*sides) if sides and self._determined(M, N, degree, sides) else None

        def held_out(f):
            C = None if folds is None else self._solve(folds.training(f), *sides, ("train", f))
            if C is None:
                return self._engine_fold(f, M, N, degree)
            return self._part(self.flat.values, ("fold", f)) - self._predict(*sides, C, ("fold", f))

        return cross_validated(self.folds, held_out).summary()["distance_rms"]

    def _engine_fold(self, f, M, N, degree):
        """The residual at fold ``f`` of the engine's fit to the other folds: a smoothed size on their
        own points (GCV sees only them), else all points with zero weights on the fold."""
        flat, held = self.flat, self.folds == f
        if self.smoothing is not None:
            w = None if flat.weights is None else flat.weights[~held]
            part = SurfaceData("scattered", flat.values[~held], flat.s[~held], flat.t[~held], w, "given")
        else:
            part = SurfaceData("scattered", flat.values, flat.s, flat.t, np.where(held, 0.0, self._w), "given")
        surf = self._engine_cell(part, M, N, degree).surface
        return flat.values[held] - surf(flat.s[held], flat.t[held])

    def _folds(self, side_s, side_t):
        """The :class:`_FoldSystems` of one cell (kept for the cell last asked for)."""
        key = (id(side_s), id(side_t))
        if key not in self._normals:
            parts = [self._normal(side_s, side_t, ("fold", f)) for f in range(self._n_folds)]
            self._normals = {key: _FoldSystems(parts)}
        return self._normals[key]

    def _normal(self, side_s, side_t, part):
        return tensor_normal_equations(*self._designs(side_s, side_t, part), self._part(self.flat.values, part),
                                       self._part(self._w, part))

    def _predict(self, side_s, side_t, C, part):
        """``sum_ij C_ij Bs[r, i] Bt[r, j]`` at the flattened points of ``part``: (n, d)."""
        return predict_tensor(*self._designs(side_s, side_t, part, dense=True), C)


class _FoldSystems:
    """The normal equations of every fold of a cell, their sum (all data, ``total``), and the
    training systems ``total - fold``, by :class:`~funcnets.learn.tensor.TensorNormal`'s own
    ``+`` and ``-``.  Small systems are combined as dense matrices, which costs a fraction of
    sparse sums and differences."""

    def __init__(self, parts):
        self.dense = parts[0].G.shape[0] <= _DENSE_SYSTEM
        self.parts = [replace(p, G=p.G.toarray()) for p in parts] if self.dense else parts
        self._sum = sum(self.parts)
        self.total = self._system(self._sum)

    def _system(self, normal):
        return replace(normal, G=sp.csr_array(normal.G)) if self.dense else normal

    def training(self, f):
        """The system of every fold but ``f``."""
        return self._system(self._sum - self.parts[f])
