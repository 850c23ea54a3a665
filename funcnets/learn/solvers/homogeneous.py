"""The homogeneous tensor learner: ``x_k W(s, t) - N_k(s, t) = 0`` with a scale gauge, by normal equations.

A model whose outputs ``r_1 .. r_d`` are observed as zero and read

    r_k = x_k * sum_ij w_ij f_i(s) f*_j(t) - sum_ij Nk_ij f_i(s) f*_j(t)

-- tensor-product blocks over the same inputs (or one input, ``f_i(s)``
alone), one of them, ``W``, shared by every output and multiplied by that
output's own input ``x_k`` -- is the simplified rational network
(:func:`funcnets.models.rational_surface`, ``rational_curve``): a NURBS
multiplied out.  Its least squares ``sum_n p_n sum_k (x_nk W_n - N_nk)^2`` is
homogeneous, and one constraint ``c^T w = g`` (``g != 0``) on the weights
fixes its scale.  :class:`HomogeneousTensor` recognizes the structure from
the problem's linear form (:func:`homogeneous_structure`) and solves it on
the tensor path (:func:`solve_homogeneous`): the normal matrices of the
scattered tensor fit (:func:`~funcnets.learn.tensor.tensor_normal_equations`,
the compiled kernels where they pay, as the polynomial surface fit builds
them), ``N`` eliminated, the weights from a KKT system with the gauge row --
the general least squares' answer to rounding (``tests/test_nurbs.py``) in a
fraction of its time, never forming the ``n d x K (d + 1)`` design.

What it does not take goes to the learners after it: a penalty, a linear
program, coefficient constraints, more or other constraints than one on the
weights, outputs not observed as zero.  A streamed fit is handed to
:class:`~funcnets.learn.solvers.learners.GeneralLeastSquares` (its passes
sum the general normal equations).
"""

from dataclasses import dataclass
from itertools import product

import numpy as np
import scipy.linalg
import sympy
from sympy.core.function import AppliedUndef

from ...errors import SingularSystemError
from ..fitted import FittedNetwork
from ..form.linear_form import CONSTANTS
from ..form.linearize import linearize
from ..solution import Solution
from ..sources.arrays import ArraySource
from ..tensor import tensor_normal_equations
from ..tensor._block import TensorDesign
from .learners import GeneralLeastSquares, Learner
from .streamed import error_pass, summarize_errors
from .system import diagnostics

__all__ = ["HomogeneousTensor", "HomogeneousStructure", "homogeneous_structure", "solve_homogeneous",
           "SINGULAR"]

#: The weights are free (a polynomial fits the points) where the second smallest eigenvalue of the
#: reduced matrix is below this fraction of the largest.
SINGULAR = 1e-12


@dataclass(frozen=True)
class HomogeneousStructure:
    """Where the blocks of ``x_k W - N_k`` sit among the model's constants (``spec.constants`` order).

    ``inputs``/``families``: the tensor's inputs and their given families
    (one of each for a curve); ``shape``: the block's size; ``weights``: the
    columns of ``w_ij`` in C order of ``(i, j)``; ``coordinates``: the input
    ``x_k`` of each output; ``numerators``: the columns of ``Nk_ij``, one row
    per output; ``gauge``: ``(c, g)``, the one constraint ``c^T w = g`` on the
    weights (None until :func:`homogeneous_structure` finds it).
    """

    inputs: tuple
    families: tuple
    shape: tuple
    weights: np.ndarray
    coordinates: tuple
    numerators: np.ndarray
    gauge: tuple = None


def _members(factor, spec):
    """``(sign, x, key)`` of a term ``+-[x] f_i(s) [f*_j(t)]``, ``key`` the members by input; else None."""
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


def _output_blocks(output, spec):
    """``(x, {key: column} of W, {key: column} of N)`` of one output ``x W - N``, else None."""
    inner = output.inner
    if (output.outer is not None or output.transform is not None or output.composites
            or output.around is not None or inner.offset != 0):
        return None
    W, N, coords = {}, {}, set()
    for term in inner.terms:
        found = _members(term.factor, spec) if term.block == CONSTANTS else None
        if found is None:
            return None
        sign, x, key = found
        side = W if x is not None else N
        if sign != (1 if x is not None else -1) or key in side:
            return None
        side[key] = term.column
        if x is not None:
            coords.add(x)
    if len(coords) != 1 or set(W) != set(N):
        return None
    return coords.pop(), W, N


def _structure(form):
    spec = form.spec
    if form.functions or not spec.constants or form.gauge and None in form.gauge.values():
        return None
    blocks = [_output_blocks(o, spec) for o in form.outputs]
    if not blocks or any(b is None for b in blocks):
        return None
    coords, W = [b[0] for b in blocks], blocks[0][1]
    if len(set(coords)) != len(coords) or any(b[1] != W for b in blocks):
        return None
    keys = sorted(W, key=lambda key: tuple(m[1] for m in key))
    sides = {tuple((m[0], m[2]) for m in key) for key in keys}
    if len(sides) != 1:
        return None
    side = sides.pop()
    inputs, families = tuple(m[1] for m in side), tuple(m[0] for m in side)
    if set(inputs) & set(coords):
        return None
    indices = [tuple(m[1] for m in key) for key in keys]
    shape = tuple(max(ix[a] for ix in indices) + 1 for a in range(len(side)))
    if indices != list(product(*map(range, shape))):  # the full block, one column per (i, j)
        return None
    columns = [b[2][key] for b in blocks for key in keys]
    weights = np.array([W[key] for key in keys])
    if len(set(columns) | set(weights)) != len(columns) + len(weights):
        return None
    return HomogeneousStructure(inputs, families, shape, weights, tuple(coords),
                                np.array(columns).reshape(len(blocks), -1))


def _gauge(form, found):
    """``(c, g)``: the form's one constraint, ``c^T w = g`` with ``g != 0`` on the weights alone; else None."""
    if len(form.constraint_relations) != 1:
        return None
    rel = form.constraint_relations[0]
    expr = (rel.lhs - rel.rhs) if isinstance(rel, sympy.Equality) else sympy.sympify(rel)
    expr = expr.xreplace({sympy.Symbol(k): sympy.Float(v) for k, v in form.gauge.items()})
    try:
        lin = linearize(expr, form.unknown, form.spec.constants, f"constraint {rel}")
    except Exception:  # noqa: BLE001 -- not a linear constraint: the general learner says why
        return None
    row = np.zeros(len(form.spec.constants))
    for term in lin.terms:
        if term.block != CONSTANTS or term.factor.free_symbols or term.argument is not None:
            return None
        row[term.column] += float(term.factor)
    if lin.offset.free_symbols:
        return None
    g = -float(lin.offset)
    c = row[found.weights]
    if g == 0 or not np.any(c) or np.count_nonzero(row) != np.count_nonzero(c):
        return None
    return c, g


def homogeneous_structure(form):
    """The :class:`HomogeneousStructure` of a linear form with its gauge, or None (found once per form)."""
    if "_homogeneous" not in form.__dict__:
        found = _structure(form)
        if found is not None:
            gauge = _gauge(form, found)
            found = None if gauge is None else HomogeneousStructure(**{**found.__dict__, "gauge": gauge})
        form.__dict__["_homogeneous"] = found
    return form.__dict__["_homogeneous"]


@dataclass(frozen=True)
class HomogeneousSolution:
    """``w`` (K,), ``N`` (K, d) (None: the data leave the weights free), the weighted RSS, the condition."""

    w: np.ndarray
    N: np.ndarray
    rss: float
    condition: float


def solve_homogeneous(Bs, Bt, X, weights=None, gauge=None):
    """The least squares ``sum_n p_n |x_n W_n - N_n|^2`` on the gauge ``c^T w = g``, by normal equations.

    ``Bs`` ``(n, M)`` and ``Bt`` ``(n, N)`` are the design matrices at the
    points (or their :class:`~funcnets.bases.bspline_kernels.SplineRows`; a
    curve: ``Bt`` one column of ones), ``X`` ``(n, d)`` the coordinates,
    ``gauge`` ``(c, g)`` (default: ``sum w = K``).  From the normal matrices
    of the scattered tensor path: ``G0 = B^T P B`` and, per coordinate
    shifted to ``y >= 0``, ``G1 = B^T P diag(y) B`` and ``G2 = B^T P
    diag(y^2) B`` (the shift leaves the fit unchanged: ``N`` takes ``low *
    W``).  ``N`` is eliminated, ``N = G0^-1 G1 w``, and the weights minimize
    ``w^T A w``, ``A = sum (G2 - G1 G0^-1 G1)``, on the gauge (a KKT row).
    Where ``A`` leaves more than one direction free (the points of a
    polynomial, which ``W`` times any spline factor fits), ``w`` is 1 and
    ``N`` None.  A control point whose functions vanish at every point is a
    SingularSystemError.
    """
    X = np.asarray(X, dtype=float)
    n, d = X.shape
    low = X.min(axis=0)
    pw = np.ones(n) if weights is None else np.asarray(weights, dtype=float).ravel()
    zero = np.zeros(n)

    def gram(f):
        return tensor_normal_equations(Bs, Bt, zero, pw * f).G.toarray()

    G0 = gram(np.ones(n))
    try:
        factor = scipy.linalg.cho_factor(G0)
    except np.linalg.LinAlgError:
        raise SingularSystemError(
            "The rational fit's normal equations are singular: a control point's functions are zero "
            "at every point (a knot cell, a span in s times a span in t, holds no points). Add points "
            "there, or use fewer control points or other knots.") from None
    K = G0.shape[0]
    c, g = (np.ones(K), float(K)) if gauge is None else (np.asarray(gauge[0], dtype=float), float(gauge[1]))
    A, G1 = np.zeros((K, K)), []
    for k in range(d):
        y = X[:, k] - low[k]
        G1.append(gram(y))
        A += gram(y * y) - G1[-1] @ scipy.linalg.cho_solve(factor, G1[-1])
    A = (A + A.T) / 2
    ev = np.linalg.eigvalsh(A)
    if K > 1 and ev[1] <= SINGULAR * max(ev[-1], 1e-300):  # two free directions: a polynomial fits
        return HomogeneousSolution(np.ones(K), None, float(np.nan), float(np.inf))
    kkt = np.block([[A, c[:, None]], [c[None, :], np.zeros((1, 1))]])
    w = np.linalg.solve(kkt, np.r_[np.zeros(K), g])[:K]
    N = np.column_stack([scipy.linalg.cho_solve(factor, G @ w) + low[k] * w for k, G in enumerate(G1)])
    return HomogeneousSolution(w, N, float(max(w @ A @ w, 0.0)), float(np.linalg.cond(kkt)))


class HomogeneousTensor(Learner):
    """Homogeneous least squares ``x_k W - N_k = 0`` on tensor-product blocks, with the scale gauge.

    Matches least squares without a penalty on a model whose linear form is
    :func:`homogeneous_structure`'s (the simplified rational network), with
    one constraint on the weights and, where the data are given, every
    output observed as zero; solved by :func:`solve_homogeneous`.
    """

    name = "homogeneous_tensor"

    def matches(self, problem):
        if (problem.method != "lstsq" or problem.penalty is not None or problem.numeric is not None
                or problem.grid or problem.tensor is not None):
            return False
        found = homogeneous_structure(problem.form)
        if found is None:
            return False
        data = problem.data
        return data is None or all(not np.any(np.asarray(data[o])) for o in problem.spec.outputs)

    def fit(self, problem, source=None):
        if source is not None:  # the streamed passes sum the general normal equations
            return GeneralLeastSquares().fit(problem, source)
        form, data = problem.form, problem.data
        form.attach_bases(problem.bases, data)
        found = homogeneous_structure(form)
        sol = self.solve(problem, data, problem.weights)
        if sol.N is None:
            raise SingularSystemError(
                f"The homogeneous system of '{problem.name}' leaves its weights free: the data lie in a "
                "smaller space (a polynomial fits them, and W times any factor does too). Fit the "
                "polynomial model, or use fewer functions.")
        coef = np.zeros((form.n_columns, 1))
        start = form.block(CONSTANTS).start
        coef[start + found.weights, 0] = sol.w
        for k, columns in enumerate(found.numerators):
            coef[start + columns, 0] = sol.N[:, k]
        n, d = len(data[found.inputs[0]]), len(found.coordinates)
        K = sol.w.size
        solution = Solution(coef, K * (d + 1) - 1, sol.condition, K * (d + 1), 1, "homogeneous-tensor",
                            np.array([sol.rss]), n * d)
        errors, _ = error_pass(form, coef, problem.vector, ArraySource(data, chunk_rows=max(n, 1)))
        return FittedNetwork(form, coef, diagnostics(form, solution, problem.method, data), problem.vector,
                             training_errors=summarize_errors(form, errors))

    @staticmethod
    def solve(problem, data, weights=None):
        """:func:`solve_homogeneous` on ``data`` (inputs and coordinates) for the checked ``problem``.

        The step :meth:`fit` runs; a fit that keeps the problem and brings
        its own data (``fit_surface(..., rational=True)``) calls it with the
        bases attached once (``form.attach_bases(bases, {}, refit=False)``).
        """
        form = problem.form
        found = homogeneous_structure(form)
        bases = tuple(form.given_bases[f] for f in found.families)
        values = tuple(np.asarray(data[x], dtype=float) for x in found.inputs)
        for basis, x in zip(bases, values):
            basis.check_coverage(x)  # an empty knot span, by name
        if len(bases) == 2:
            Bs, Bt = TensorDesign(bases, values).scattered
        else:
            Bs, Bt = bases[0].design_matrix(values[0]), np.ones((len(values[0]), 1))
        X = np.column_stack([np.asarray(data[x], dtype=float) for x in found.coordinates])
        return solve_homogeneous(Bs, Bt, X, weights, found.gauge)
