"""The structure ``x_k W(s, t) - N_k(s, t) = 0`` of tensor-product blocks, and its homogeneous least squares.

A model whose outputs ``r_1 .. r_d`` read

    r_k = x_k * sum_ij w_ij f_i(s) f*_j(t) - sum_ij Nk_ij f_i(s) f*_j(t)

-- tensor-product blocks over the same inputs (or one input, ``f_i(s)``
alone), one of them, ``W``, shared by every output and multiplied by that
output's own input ``x_k`` -- is the simplified rational network
(:func:`funcnets.models.rational_surface`, ``rational_curve``): a NURBS
multiplied out.  :class:`HomogeneousStructure` says where its blocks sit
among the constants: :func:`find_indexed` reads it from the indexed sums of
the spec (no term per coefficient is written out), :func:`from_outputs` from
written-out, linearized outputs.  :func:`solve_homogeneous` solves its least
squares with the outputs observed as zero and a scale gauge, from the
normal equations of the scattered tensor path; the learner that uses them
is :class:`funcnets.learn.solvers.homogeneous.HomogeneousTensor`.
"""

from dataclasses import dataclass
from itertools import product

import numpy as np
import scipy.linalg
import sympy

from ...bases.bspline_kernels import SplineRows
from ...errors import SingularSystemError
from ..solution import CONSTANTS, found_once
from ._block import block_columns, indexed_block, term_members
from ._normal import face_splitting, scattered_inputs, tensor_normal_equations

__all__ = ["HomogeneousStructure", "HomogeneousSolution", "find_indexed", "from_outputs", "solve_homogeneous",
           "SINGULAR"]

#: The weights are free (a polynomial fits the points) where the second smallest eigenvalue of the
#: reduced matrix is below this fraction of the largest.
SINGULAR = 1e-12
#: Nets of at most this many control points form their 1 + 2 d normal matrices in one dense product
#: of the rows (the small nets of a NURBS fit: there the scattered path's cost per call dominates).
DENSE = 25


@dataclass(frozen=True)
class HomogeneousStructure:
    """Where the blocks of ``x_k W - N_k`` sit among the model's constants (``spec.constants`` order).

    ``inputs``/``families``: the tensor's inputs and their given families
    (one of each for a curve); ``shape``: the block's size; ``weights``: the
    columns of ``w_ij`` in C order of ``(i, j)``; ``coordinates``: the input
    ``x_k`` of each output; ``numerators``: the columns of ``Nk_ij``, one row
    per output; ``gauge``: ``(c, g)``, the one constraint ``c^T w = g`` on the
    weights (None until the learner finds it:
    :func:`funcnets.learn.solvers.homogeneous.homogeneous_structure`).
    """

    inputs: tuple
    families: tuple
    shape: tuple
    weights: np.ndarray
    coordinates: tuple
    numerators: np.ndarray
    gauge: tuple = None


def _output_blocks(output, spec):
    """``(x, {key: column} of W, {key: column} of N)`` of one output ``x W - N``, else None."""
    inner = output.inner
    if (output.outer is not None or output.transform is not None or output.composites
            or output.around is not None or inner.offset != 0):
        return None
    W, N, coords = {}, {}, set()
    for term in inner.terms:
        found = term_members(term.factor, spec) if term.block == CONSTANTS else None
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


def from_outputs(spec, outputs):
    """The structure from written-out, linearized ``outputs`` (``OutputForm``), else None."""
    blocks = [_output_blocks(o, spec) for o in outputs]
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
    members = spec.families()
    if any(len(members.get(f, ())) != n for f, n in zip(families, shape)):  # every member of the families
        return None
    columns = [b[2][key] for b in blocks for key in keys]
    weights = np.array([W[key] for key in keys])
    n = len(columns) + len(weights)
    if len(set(columns) | set(weights)) != n or len(spec.constants) != n:  # every constant, each once
        return None
    return HomogeneousStructure(inputs, families, shape, weights, tuple(coords),
                                np.array(columns).reshape(len(blocks), -1))


def find_indexed(spec):
    """The structure of a spec whose outputs are indexed ``x_k Sum(.. w[i, j]) - Sum(.. Nk[i, j])``, else None.

    The rational network's own form (:func:`funcnets.models.rational_surface`),
    recognized without writing the sums out term by term, as
    :meth:`~funcnets.learn.tensor.TensorBlock.find` recognizes one block.
    Found once per spec (cached on it).
    """
    return found_once(spec, "_homogeneous_blocks", _find_indexed)


def _indexed_output(spec, expr):
    """``(x, W, N)`` of ``x * Sum(..) - Sum(..)``, the blocks as :func:`indexed_block` gives them; else None."""
    if not isinstance(expr, sympy.Add) or len(expr.args) != 2:
        return None
    W = N = x = None
    for arg in expr.args:
        coeff, factors = arg.as_coeff_mul()
        sums = [f for f in factors if isinstance(f, sympy.Sum)]
        rest = [f for f in factors if not isinstance(f, sympy.Sum)]
        if len(sums) != 1:
            return None
        block = indexed_block(spec, sums[0])
        if block is None:
            return None
        if coeff == 1 and len(rest) == 1 and isinstance(rest[0], sympy.Symbol) and rest[0].name in spec.inputs:
            W, x = block, rest[0].name
        elif coeff == -1 and not rest:
            N = block
        else:
            return None
    if W is None or N is None or W[:3] != N[:3] or x in W[0]:
        return None
    return x, W, N


def _find_indexed(spec):
    if not spec.constants:
        return None
    found = [_indexed_output(spec, spec.expressions[o]) for o in spec.outputs]  # None but for x * Sum - Sum
    if not found or any(f is None for f in found):
        return None
    coords, (inputs, families, shape, prefix) = [f[0] for f in found], found[0][1]
    prefixes = [f[2][3] for f in found]
    if (len(set(coords)) != len(coords) or any(f[1][3] != prefix for f in found)
            or len(set(prefixes) | {prefix}) != len(found) + 1):
        return None
    columns = [block_columns(spec, name, shape) for name in [prefix] + prefixes]
    if any(c is None for c in columns) or len(spec.constants) != columns[0].size * len(columns):
        return None
    return HomogeneousStructure(inputs, families, shape, columns[0].ravel(), tuple(coords),
                                np.array([c.ravel() for c in columns[1:]]))


@dataclass(frozen=True)
class HomogeneousSolution:
    """``w`` (K,), ``N`` (K, d) (None: the data leave the weights free), the weighted RSS, the condition.

    ``condition`` is the 2-norm condition number of the weights' KKT matrix
    (the reduced ``A`` bordered by the gauge row), not that of the assembled rows.
    """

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
    factors = np.column_stack([np.ones(n)] + [f for k in range(d) for f in (X[:, k] - low[k],
                                                                           (X[:, k] - low[k]) ** 2)])
    grams = _grams(Bs, Bt, pw[:, None] * factors)
    G0 = grams[0]
    try:
        factor = scipy.linalg.cho_factor(G0)
    except np.linalg.LinAlgError:
        raise SingularSystemError(
            "The rational fit's normal equations are singular: a control point's functions are zero "
            "at every point (a knot cell, a span in s times a span in t, holds no points). Add points "
            "there, or use fewer control points or other knots.") from None
    K = G0.shape[0]
    c, g = (np.ones(K), float(K)) if gauge is None else (np.asarray(gauge[0], dtype=float), float(gauge[1]))
    A, G1 = np.zeros((K, K)), grams[1::2]
    for k in range(d):
        A += grams[2 + 2 * k] - G1[k] @ scipy.linalg.cho_solve(factor, G1[k])
    A = (A + A.T) / 2
    ev = np.linalg.eigvalsh(A)
    if K > 1 and ev[1] <= SINGULAR * max(ev[-1], 1e-300):  # two free directions: a polynomial fits
        return HomogeneousSolution(np.ones(K), None, float(np.nan), float(np.inf))
    kkt = np.block([[A, c[:, None]], [c[None, :], np.zeros((1, 1))]])
    w = np.linalg.solve(kkt, np.r_[np.zeros(K), g])[:K]
    N = np.column_stack([scipy.linalg.cho_solve(factor, G @ w) + low[k] * w for k, G in enumerate(G1)])
    return HomogeneousSolution(w, N, float(max(w @ A @ w, 0.0)), float(np.linalg.cond(kkt)))


def _grams(Bs, Bt, F):
    """The normal matrices ``B^T diag(F[:, r]) B`` ``(R, K, K)`` of the tensor rows, one per column of ``F >= 0``.

    Nets of at most :data:`DENSE` control points: one product of the dense
    rows with all the columns at once; larger ones: the scattered tensor
    path (:func:`~funcnets.learn.tensor._normal.tensor_normal_equations`, its
    compiled kernels where they pay), one call per column.
    """
    n = len(F)
    M, N = (B.n_basis if isinstance(B, SplineRows) else B.shape[1] for B in (Bs, Bt))
    if M * N > DENSE:
        return [tensor_normal_equations(Bs, Bt, np.zeros(n), f).G.toarray() for f in F.T]
    Bs, Bt = scattered_inputs(Bs, Bt, np.zeros(n), F[:, 0])[:2]  # checked as there
    B = face_splitting(*(B.matrix() if isinstance(B, SplineRows) else B for B in (Bs, Bt)))
    G = (B.T @ (B[:, :, None] * F[:, None, :]).reshape(n, -1)).reshape(M * N, M * N, -1)
    return list(np.moveaxis(G, -1, 0))
