"""The tensor-product block: ``sum_ij P_ij f_i(s) g_j(t)`` learned as one ``(M, N)`` array.

Fig. 2 of Iglesias et al. (2004) is a linear model whose design matrix is the
row-wise Kronecker product of two design matrices, ``B_s`` (n, M) and ``B_t``
(n, N).  :class:`TensorBlock` owns what the learner needs of it -- its
families, inputs and coefficient layout, the design matrices, the solve,
prediction and errors -- so that the surface path never walks sympy terms
and is recognized once per model.

It is found in a :class:`~funcnets.learn.spec.ModelSpec` from the indexed
output ``Sum(P[i, j]*f_i(s)*g_j(t), (i, 0, M-1), (j, 0, N-1))`` that
:func:`funcnets.simplify` gives (no term per coefficient), or from the
written-out expression of a model built term by term.

Examples
--------
>>> import funcnets as fn
>>> from funcnets.learn.spec import ModelSpec
>>> spec = ModelSpec.coerce(fn.simplify(fn.models.tensor_product_surface(2, 3)))
>>> block = TensorBlock.find(spec)
>>> block.shape, block.inputs, block.families
((3, 4), ('s', 't'), ('f', 'f*'))
"""

import functools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sparse
import sympy
from sympy.core.function import AppliedUndef

from ..._validation import check_weights
from ...bases.bspline import BSpline
from ...bases.bspline_kernels import MIN_FIT_ROWS, SplineRows, evaluate_tensor, kernels
from ...network.families import Member, TensorWeights
from .._null_space import dense
from ..solution import CHUNK_ROWS, CONSTANTS, Solution, found_once
from ..smoothing import tensor_penalties
from ._result import ErrorStats
from ._solve import solve_tensor_lstsq, solve_tensor_normal

__all__ = ["TensorBlock", "TensorDesign", "Shift", "mean_sums", "smoothing_fields", "product_pair", "predict_tensor",
           "indexed_block", "block_columns"]


@dataclass(frozen=True, eq=False)
class TensorBlock:
    """One output equal to ``sum_ij P_ij f_i(s) g_j(t)`` over two whole given families.

    Attributes
    ----------
    output : str
    inputs : (str, str)
        s and t, distinct inputs.
    families : (str, str)
        The given families on s (rows, M members) and on t (columns, N members).
    order : ndarray of int, shape (M, N)
        ``order[i, j]``: the position of ``P_ij`` among the model's constants.
    """

    output: str
    inputs: tuple
    families: tuple
    order: np.ndarray

    @property
    def shape(self):
        return self.order.shape

    # -- recognition -----------------------------------------------------------------
    @classmethod
    def find(cls, spec):
        """The block of a spec with one tensor-product output and nothing else, or None.

        Found once per spec (cached on it).
        """
        return found_once(spec, "_tensor_block", cls._find)

    @classmethod
    def _find(cls, spec):
        if len(spec.outputs) != 1 or not spec.constants:
            return None
        out = spec.outputs[0]
        found = indexed_block(spec, spec.expressions[out])  # None but for an indexed Sum
        if found is None:
            return None
        (s, t), (fs, ft), (M, N), prefix = found
        constants = spec.constants
        if len(constants) != M * N:
            return None
        if tuple(constants) == TensorWeights(prefix, (M, N)).names:
            order = np.arange(M * N).reshape(M, N)  # the row-major names of a tensor neuron
        else:
            order = block_columns(spec, prefix, (M, N))
            if order is None:
                return None
        return cls(out, (s, t), (fs, ft), order)

    @classmethod
    def from_terms(cls, spec, out, pairs):
        """The block from written-out terms: ``pairs`` maps ``((fam_s, i, s), (fam_t, j, t))`` to a column."""
        sides = {(p[0][0], p[0][2]) for p in pairs}, {(p[1][0], p[1][2]) for p in pairs}
        if len(sides[0]) != 1 or len(sides[1]) != 1:
            return None
        (fam_s, s), (fam_t, t) = next(iter(sides[0])), next(iter(sides[1]))
        families = spec.families()
        M, N = len(families[fam_s]), len(families[fam_t])
        if s == t or len(pairs) != M * N or len(pairs) != len(spec.constants):
            return None
        order = np.empty((M, N), dtype=int)
        for ((_, i, _), (_, j, _)), col in pairs.items():
            order[i, j] = col
        return cls(out, (s, t), (fam_s, fam_t), order)

    # -- numbers ---------------------------------------------------------------------
    def design(self, form, data):
        """The two design matrices ``B_s`` (n_s, M) and ``B_t`` (n_t, N) on ``data``.

        A :class:`TensorDesign`: it unpacks as the pair of matrices
        (``Bs, Bt = block.design(form, data)``), built when first asked for.
        """
        (s, t), (fs, ft) = self.inputs, self.families
        return TensorDesign((form.given_bases[fs], form.given_bases[ft]), (data[s], data[t]))

    def control_net(self, form, coef):
        """The coefficients as an ``(M, N, d)`` array."""
        return coef[form.block(CONSTANTS).start + self.order]

    def solve(self, form, data, weights, grid, max_condition, design=None, penalty=None,
              constraints=None, energy=2):
        """Least squares on the structure, by the one dispatch of :func:`funcnets.learn.tensor.solve_tensor_lstsq`.

        ``design``: the matrices of :meth:`design` on these data, when already built.
        ``penalty``: a weight or ``"gcv"`` for the thin-plate energy of order
        ``energy`` of the block (:meth:`penalty_matrix`).  ``constraints``: ``(C, d)`` over the model's
        constants (``spec.constants`` order), met exactly.
        """
        design = self.design(form, data) if design is None else design
        pen, con = self.terms(form, penalty, constraints, energy)
        values, shift = data[self.output], None
        if pen is not None:  # GCV and the penalized residual need values near 0 (module docstring)
            values, shift, con = self.centred(form, values, 2 if grid else 1, con, weights)
        # scattered: the compiled kernels build the rows from the points where they pay
        Bs, Bt = design if grid or not isinstance(design, TensorDesign) else design.scattered
        sol = solve_tensor_lstsq(Bs, Bt, values, grid=grid, weights=weights, max_condition=max_condition,
                                 penalty=pen, constraints=con)
        return self.solution(form, sol, shift, con)

    def solve_normal(self, form, normal, max_condition, penalty=None, constraints=None, energy=2, shift=None,
                     gradient=None):
        """:meth:`solve` from the block's normal equations summed over chunks (a
        :class:`~funcnets.learn.tensor.TensorNormal` of the values less ``shift``'s mean, if any),
        by :func:`~funcnets.learn.tensor.solve_tensor_normal`; ``gradient(c)``: one pass over the
        data for its refinement step."""
        pen, con = self.terms(form, penalty, constraints, energy)
        if shift is not None:
            con = shift.constraints(con)
        sol = solve_tensor_normal(normal, max_condition=max_condition, penalty=pen, constraints=con,
                                  gradient=gradient)
        return self.solution(form, sol, shift, con)

    def columns(self, form, C):
        """Coefficients ``(M, N, d)`` or ``(M N, d)`` in the natural order as the form's columns."""
        C = np.asarray(C, dtype=float).reshape(*self.shape, -1)
        coef = np.zeros((form.n_columns, C.shape[2]))
        coef[form.block(CONSTANTS).start + self.order] = C
        return coef

    def terms(self, form, penalty=None, constraints=None, energy=2):
        """``(penalty, constraints)`` as the structured solvers take them: ``(matrices, weight)``
        of :meth:`penalty_matrix`, and ``(C, d)`` with ``C``'s columns in the natural order
        ``i * N + j`` (each None when not given)."""
        pen = None if penalty is None else (self.penalty_matrix(form, energy, penalty), penalty)
        con = None if constraints is None else (constraints[0][:, self.order.ravel()], constraints[1])
        return pen, con

    def solution(self, form, sol, shift=None, constraints=None):
        """A structured solver's :class:`~funcnets.learn.tensor.TensorSolution` as the form's
        :class:`~funcnets.learn.solution.Solution`, the mean a :class:`Shift` took out added back.

        ``constraints``: the ``(C, d)`` it met (for the count of independent ones).
        """
        C = np.asarray(sol.coefficients, dtype=float).reshape(*self.shape, -1)  # (M, N, d), natural order
        if shift is not None:
            C = shift.restore(C)
        return Solution(self.columns(form, C), int(sol.rank), float(sol.condition), form.n_columns,
                        0 if constraints is None else int(np.linalg.matrix_rank(constraints[0])),
                        f"tensor-{sol.method}", np.asarray(sol.rss, dtype=float), int(sol.n_data),
                        errors=None if sol.errors is None else {self.output: sol.errors},
                        **smoothing_fields(sol.smoothing))

    def unit(self, form):
        """``(M N,)`` coefficients (natural order) of the constant 1, or None if the families cannot make it.

        All ones for B-splines (a partition of unity on their domain).
        """
        fs, ft = self.families
        a, b = (_unit_coefficients(form.given_bases[f]) for f in (fs, ft))
        return None if a is None or b is None else np.outer(a, b).ravel()

    def centred(self, form, values, lead, constraints=None, weights=None):
        """``(values - mean, Shift or None, constraints)``: the output moved to (weighted) mean 0.

        ``lead``: the number of leading sample axes (1 scattered, 2 grid);
        ``weights``: one per sample (points of weight 0 do not move it).  The
        constant is in every roughness penalty's null space, so the penalized
        fit of the centred values plus the mean is the fit of the values; the
        constraints' right-hand sides move with it.  None (values unchanged)
        where the families cannot make a constant.
        """
        values = np.asarray(values, dtype=float)
        weights = check_weights(weights, values.shape[:lead], "TensorBlock.solve",
                                per="grid point" if lead == 2 else "sample")  # before they enter the mean
        shift = self.shift(form, *mean_sums(values, weights, lead))
        if shift is None:
            return values, None, constraints
        return shift.remove(values, lead), shift, shift.constraints(constraints)

    def shift(self, form, total, weight):
        """The :class:`Shift` that takes the mean ``total / weight`` (the summed :func:`mean_sums`
        of the output) out of the block, or None where the families cannot make a constant or
        there are no data."""
        unit = self.unit(form)
        if unit is None or weight <= 0:
            return None
        return Shift(unit, np.ravel(total) / weight)

    def penalty_matrix(self, form, energy=2, weight="gcv"):
        """``{name: matrix}``: the thin-plate energies of the block's surface that this weight may use.

        One for an order ``energy``; for ``roughness="auto"`` (``energy`` a tuple)
        the candidates GCV chooses among
        (:func:`funcnets.learn.smoothing.tensor_penalties`).
        """
        fs, ft = self.families
        return tensor_penalties(form.given_bases[fs], form.given_bases[ft], energy, weight)

    def predict(self, form, coef, data, design=None):
        """``(n, d)`` predictions at scattered ``(s, t)`` (``design``: :meth:`design` on ``data``, if built)."""
        design = self.design(form, data) if design is None else design
        C = self.control_net(form, coef)
        return _evaluate_rows(design.rows, C) if design.rows is not None else predict_tensor(*design, C)

    def errors(self, form, coef, data, grid, chunk=CHUNK_ROWS, design=None, stats=None):
        """Training errors ``{output: {...}}`` from the design matrices, in one pass.

        ``rmse``, ``mae``, ``max`` over every coordinate of every sample, and
        ``distance_rms``, ``distance_mean``, ``distance_max``: of the Euclidean
        distance between each sample and its prediction (the error of a point
        of a surface).  On a grid the prediction is ``B_s C B_t^T`` per
        coordinate; scattered rows are processed in chunks so that no
        (n, M N) matrix is formed.  ``stats``: an :class:`ErrorStats` to add
        the residuals to, which is then returned instead (a streamed fit's
        summable one, chunk by chunk).
        """
        if stats is None:
            return {self.output: self.errors(form, coef, data, grid, chunk, design, ErrorStats()).summary()}
        C = self.control_net(form, coef)
        design = self.design(form, data) if design is None else design
        values = np.asarray(data[self.output], dtype=float)
        if grid:
            Bs, Bt = (dense(B) for B in design)
            d = C.shape[2]
            values = values.reshape(Bs.shape[0], Bt.shape[0], d)
            step = max(1, chunk // max(Bt.shape[0], 1))  # grid rows a chunk holds
            for start in range(0, Bs.shape[0], step):
                rows = slice(start, start + step)
                pred = np.einsum("am,mnd,bn->abd", Bs[rows], C, Bt, optimize=True)
                stats.add((values[rows] - pred).reshape(-1, d))
            return stats
        values = values.reshape(values.shape[0], -1)
        rows = getattr(design, "rows", None)
        if rows is not None:
            stats.add(values - _evaluate_rows(rows, C), overwrite=True)
            return stats
        Bs, Bt = (sparse.csr_array(B) for B in design)
        for start in range(0, values.shape[0], chunk):
            rows = slice(start, start + chunk)
            stats.add(values[rows] - predict_tensor(Bs[rows], Bt[rows], C), overwrite=True)
        return stats


class TensorDesign:
    """The design matrices of a tensor block on some data, built when first asked for.

    ``Bs, Bt = design`` gives the two matrices, built once from the bases' ``design_matrix``.  :attr:`rows`
    is the pair of :class:`~funcnets.bases.bspline_kernels.SplineRows` (the
    points, checked against the bases' domains) from which the compiled
    kernels compute the basis values, so that a scattered fit never builds
    the matrices -- when both families are :class:`~funcnets.bases.BSpline`
    bases and the kernels are on for this many points
    (:mod:`funcnets.bases.bspline_kernels`); else None.  Both are made on
    first use: a gridded fit, which needs only the matrices, never looks at
    :attr:`rows` (nor loads numba).

    Examples
    --------
    >>> import numpy as np
    >>> from funcnets.bases import BSpline
    >>> basis = BSpline(5, degree=2, domain=(0.0, 1.0))
    >>> x = np.linspace(0, 1, 7)
    >>> Bs, Bt = TensorDesign((basis, basis), (x, x))
    >>> Bs.shape, Bt.shape
    ((7, 5), (7, 5))
    """

    def __init__(self, bases, values):
        self.bases, self.values = tuple(bases), tuple(values)
        self._matrices = None

    @functools.cached_property
    def rows(self):
        if not _spline_rows_pay(self.bases, self.values):
            return None
        return tuple(SplineRows.of_basis(b, x) for b, x in zip(self.bases, self.values))

    @property
    def scattered(self):
        """The pair :func:`~funcnets.learn.tensor.tensor_normal_equations` takes for scattered
        points: :attr:`rows` where the compiled kernels pay, else the matrices."""
        rows = self.rows
        return self._build() if rows is None else rows

    def _build(self):
        if self._matrices is None:
            self._matrices = tuple(b.design_matrix(x) for b, x in zip(self.bases, self.values))
        return self._matrices

    def __iter__(self):
        return iter(self._build())

    def __len__(self):
        return 2


def _spline_rows_pay(bases, values):
    """Both bases B-splines, one scattered row per point, and the kernels on for that many."""
    if not all(isinstance(b, BSpline) and b.is_fitted for b in bases):
        return False
    n = np.shape(values[0])
    return len(n) == 1 and np.shape(values[1]) == n and kernels(n[0], MIN_FIT_ROWS) is not None


def predict_tensor(Bs, Bt, C):
    """``sum_ij C[i, j] Bs[r, i] Bt[r, j]`` from the design matrices, ``(n, d)``."""
    M, N, d = C.shape
    left = np.asarray(Bs @ C.reshape(M, N * d)).reshape(-1, N, d)
    return np.einsum("rnd,rn->rd", left, dense(Bt))


def _evaluate_rows(rows, C):
    """``sum_ij C[i, j] N_i(s) N_j(t)`` at the rows' points with the compiled kernel, ``(n, d)``."""
    rs, rt = rows
    return evaluate_tensor(rs.x, rt.x, (rs.knots, rt.knots), (rs.degree, rt.degree), C)


class Shift:
    """The mean taken out of a tensor block's output: ``unit`` (the constant's coefficients) and ``mean`` (d,)."""

    def __init__(self, unit, mean):
        self.unit, self.mean = unit, np.atleast_1d(np.asarray(mean, dtype=float))

    def remove(self, values, lead=1):
        """``values - mean``; ``lead`` leading sample axes (1 scattered, 2 grid)."""
        values = np.asarray(values, dtype=float)
        return values - self.mean.reshape(values.shape[lead:])

    def restore(self, coefficients):
        """Centred coefficients, ``(M N, d)`` or ``(M, N, d)`` in natural order, with the mean added back."""
        c = np.asarray(coefficients, dtype=float)
        return c + self.unit.reshape(c.shape[:-1])[..., None] * self.mean

    def constraints(self, constraints):
        """``(K, k - (K unit) mean)``: the constraints on the centred coefficients."""
        if constraints is None:
            return None
        K, k = constraints
        k = np.asarray(k, dtype=float)
        moved = np.asarray(K @ self.unit, dtype=float)
        return K, (k - moved[:, None] * self.mean if k.ndim == 2 else k - moved * self.mean[0])


def mean_sums(values, weights=None, lead=1):
    """``(sum_r w_r v_r, sum_r w_r)`` of the output ``values`` (``lead`` leading sample axes;
    ``w = 1`` without weights): the sums whose ratio is the mean a penalized solve takes
    out (:meth:`TensorBlock.centred`), summable over chunks of samples."""
    values = np.asarray(values, dtype=float)
    flat = values.reshape(int(np.prod(values.shape[:lead])), -1)
    w = np.ones(len(flat)) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    return w @ flat, float(np.sum(w))


def _unit_coefficients(basis):
    """Coefficients of the constant 1 in a family (exact ones for B-splines), or None."""
    lo, hi = basis.domain
    x = np.linspace(lo, hi, 4 * basis.n_basis + 8)
    B = np.asarray(basis.dense_design_matrix(x), dtype=float)
    a = np.linalg.lstsq(B, np.ones(len(x)), rcond=None)[0]
    a = np.where(np.abs(a - np.round(a)) < 1e-10, np.round(a), a)
    return a if np.max(np.abs(B @ a - 1.0)) < 1e-10 else None


def smoothing_fields(info):
    """A tensor solution's smoothing information as :class:`~funcnets.learn.lstsq.Solution` fields."""
    info = info or {}
    return {"penalty": info.get("weight"), "gcv": info.get("gcv"), "edf": info.get("edf"),
            "curve": _curve(info), "roughness": info.get("roughness"),
            "roughness_gcv": info.get("roughness_gcv"), "gcv_weight": info.get("gcv_weight")}


def _curve(info):
    """The searched GCV curve, JSON-ready (None where the score is undefined), or None."""
    if "scores" not in info:
        return None
    scores = [None if not np.isfinite(v) else float(v) for v in info["scores"]]
    return {"weights": [float(v) for v in info["weights"]], "scores": scores}


def product_pair(factor, spec):
    """``((fam_s, i, s), (fam_t, j, t))`` for a written-out term ``f_i(s) g_j(t)``, else None."""
    found = term_members(factor, spec)
    return found[2] if found is not None and found[:2] == (1, None) and len(found[2]) == 2 else None


def term_members(factor, spec):
    """``(sign, x, key)`` of a term ``+-[x] f_i(s) [f*_j(t)]``, ``key`` its members ``(family, index, input)``
    by input, of distinct families and inputs; else None."""
    coeff, args = factor.as_coeff_mul()
    members, others = [], []
    for arg in args:
        if isinstance(arg, AppliedUndef) and arg.func.__name__ in spec.given:
            family, index = spec.given[arg.func.__name__]
            a = arg.args[0] if len(arg.args) == 1 else None
            if family is None or not isinstance(a, sympy.Symbol) or a.name not in spec.inputs:
                return None
            members.append((family, index, a.name))
        else:
            others.append(arg)
    if coeff not in (1, -1) or not 1 <= len(members) <= 2 or len(others) > 1:
        return None
    x = None
    if others:
        if not (isinstance(others[0], sympy.Symbol) and others[0].name in spec.inputs):
            return None
        x = others[0].name
    members.sort(key=lambda m: spec.inputs.index(m[2]))
    if len({m[0] for m in members}) != len(members) or len({m[2] for m in members}) != len(members):
        return None
    return int(coeff), x, tuple(members)


def indexed_block(spec, expr):
    """``((s, t), (fam_s, fam_t), (M, N), prefix)`` of an indexed ``Sum(f_i(s) f*_j(t) P[i, j])``, else None.

    The families must be the spec's, with ``M`` and ``N`` members, over two
    distinct inputs; ``prefix`` is the coefficients' name (``P``).
    """
    if not isinstance(expr, sympy.Sum):
        return None
    body, limits = expr.function, expr.limits
    if len(limits) != 2 or not isinstance(body, sympy.Mul):
        return None
    members = [f for f in body.args if isinstance(f, Member)]
    coefs = [f for f in body.args if isinstance(f, sympy.Indexed)]
    if len(members) != 2 or len(coefs) != 1 or len(body.args) != 3:
        return None
    (i, i0, i1), (j, j0, j1) = limits
    if (i0, j0) != (0, 0) or tuple(coefs[0].indices) != (i, j):
        return None
    by_index = {m.index: m for m in members}
    if set(by_index) != {i, j}:
        return None
    sides = []
    for member in (by_index[i], by_index[j]):
        arg = member.arguments
        if len(arg) != 1 or not isinstance(arg[0], sympy.Symbol) or arg[0].name not in spec.inputs:
            return None
        sides.append((member.family, arg[0].name))
    (fs, s), (ft, t) = sides
    families = spec.families()
    M, N = int(i1) + 1, int(j1) + 1
    if s == t or len(families.get(fs, ())) != M or len(families.get(ft, ())) != N:
        return None
    return (s, t), (fs, ft), (M, N), coefs[0].base.label.name


def block_columns(spec, prefix, shape):
    """The ``(M, N)`` positions in ``spec.constants`` of ``prefix_a_b``, or None where one is missing."""
    position = {name: k for k, name in enumerate(spec.constants)}
    try:
        return np.array([[position[f"{prefix}_{a}_{b}"] for b in range(shape[1])] for a in range(shape[0])])
    except KeyError:
        return None
