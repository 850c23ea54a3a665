"""Aczel's sum of products with every function unknown, learned as a rank-limited model.

The theorem ``aczel_bilinear`` leaves ``P(s, t) = sum_{k<r} p_k(s) q_k(t)``
with every ``p_k``, ``q_k`` to be learned: a product of unknowns, so not a
linear least-squares problem.  With ``p_k = sum_i B_ik phi_i`` and
``q_k = sum_j D_jk psi_j`` in the chosen bases, ``P = sum_ij C_ij phi_i(s)
psi_j(t)`` with ``C = B D^T`` of rank at most ``r`` (the paper's Step 4,
case 2).  :func:`fit_rank` fits the full tensor product ``C`` by linear least
squares (the structured tensor solver) and keeps the ``r`` leading singular
triples of ``C`` (exact on exact data: ``C`` then has rank ``r``).  On noisy
data that truncation is the best rank-``r`` approximation of ``C`` in the
Frobenius norm of the coefficients, not of the data errors, so it is only the
start of alternating least squares on the data: with the ``q_k`` fixed the
``p_k`` are a linear least-squares problem, and the other way round; each half
step lowers the (weighted) residual sum of squares, until it changes by less
than :data:`ALS_TOLERANCE` (at most :data:`ALS_ITERATIONS` rounds).  The gauge
``p -> p A``, ``q -> q A^-T`` is then fixed by the step's constraints
``p_k(s_l) = delta_kl``.  ``fn.fit`` hands such a model (least squares, no
penalty) to the learner :class:`RankLimited`, as :func:`fit_rank` does; a
fitted file reloads as the rank-``r`` tensor product (it predicts the same,
without the ``p_k``, ``q_k`` by name).

Examples
--------
>>> import numpy as np, funcnets as fn
>>> from funcnets.bases import Polynomial
>>> from funcnets.simplify import simplify
>>> from funcnets.simplify.aczel import AczelBilinear
>>> result = simplify(AczelBilinear.examples()[0])
>>> result.expressions["P"]
p_0(s)*q_0(t) + p_1(s)*q_1(t)
>>> s, t = np.random.default_rng(0).uniform(0, 1, (2, 200))
>>> data = {"s": s, "t": t, "P": (1 + s) * t**2 + s**2 * (1 - t)}
>>> fitted = fit_rank(result, data, bases=Polynomial(2), constraints={"s_0": 0.0, "s_1": 1.0})
>>> [round(float(v), 10) + 0.0 for v in fitted.function("p_0")(np.array([0.0, 1.0]))]
[1.0, 0.0]
>>> bool(fitted.training_errors["P"]["max"] < 1e-10)
True
"""

import operator

import numpy as np
import sympy
from sympy.core.function import AppliedUndef

from ...errors import FitError, ParameterError
from ..fitted import FittedNetwork, _vector
from .learners import Learner, TensorBlockLeastSquares
from .problem import check_problem, with_uniqueness
from ..form.linear_form import fresh_gauge_name
from ..form.spec import ModelSpec
from ..sources.arrays import ArraySource
from ..sources.quantile import gauge_point

__all__ = ["fit_rank", "rank_structure", "RankLimited", "RankFittedNetwork", "ALS_TOLERANCE", "ALS_ITERATIONS"]

#: Relative decrease of the residual sum of squares below which the alternation stops.
ALS_TOLERANCE = 1e-12
#: Most rounds (a p half step and a q half step each) of the alternation.
ALS_ITERATIONS = 200
#: Rows per block when the half steps' normal equations are summed (bounded memory).
_ALS_BLOCK = 20_000


def rank_structure(spec):
    """``(output, s, t, p_names, q_names)`` when the spec's one output is ``sum_k p_k(s) q_k(t)``
    with every function unknown and distinct and ``s != t`` inputs; else None."""
    if len(spec.outputs) != 1 or spec.constants:
        return None
    out = spec.outputs[0]
    pairs = []
    for term in sympy.Add.make_args(spec.expressions[out]):
        factors = sympy.Mul.make_args(term)
        if len(factors) != 2 or not all(_unknown_of_input(f, spec) for f in factors):
            return None
        pairs.append(sorted(factors, key=lambda f: spec.inputs.index(f.args[0].name)))
    sides = {p[0].args[0] for p in pairs}, {p[1].args[0] for p in pairs}
    if len(sides[0]) != 1 or len(sides[1]) != 1 or sides[0] == sides[1]:
        return None
    p_names = [p[0].func.__name__ for p in pairs]
    q_names = [p[1].func.__name__ for p in pairs]
    if len(set(p_names + q_names)) != 2 * len(pairs):
        return None
    s, t = next(iter(sides[0])).name, next(iter(sides[1])).name
    return out, s, t, p_names, q_names


def _unknown_of_input(f, spec):
    return (isinstance(f, AppliedUndef) and f.func.__name__ in spec.unknown and len(f.args) == 1
            and isinstance(f.args[0], sympy.Symbol) and f.args[0].name in spec.inputs)


def fit_rank(model, data, bases, constraints=None, weights=None):
    """Fit ``P(s, t) = sum_{k<r} p_k(s) q_k(t)`` (all functions unknown) as a rank-``r`` model.

    Parameters
    ----------
    model : Simplification, Network or ModelSpec
        A model whose one output is a sum of ``r`` products of unknown
        functions of two inputs (what ``aczel_bilinear`` leaves).
    data : dict
        Input and output name -> 1-D array.
    bases : Basis or dict
        One basis for every ``p_k`` and ``q_k``, or a dict by function name
        (every ``p_k`` the same basis, every ``q_k`` the same basis).
    constraints : dict, optional
        Values of the gauge points ``s_l`` of the constraints ``p_k(s_l) =
        delta_kl`` (default: quantiles of ``s``).
    weights : array, optional
        Per-sample weights of the least-squares fit of the full tensor product.

    Returns
    -------
    RankFittedNetwork
    """
    spec = ModelSpec.coerce(with_uniqueness(model))
    if rank_structure(spec) is None:
        raise FitError(
            f"fit_rank needs a model whose one output is sum_k p_k(s) q_k(t) with every function "
            f"unknown, such as what aczel_bilinear leaves; '{spec.name}' is not of that form.")
    return RankLimited().fit(check_problem(spec, data, bases, constraints=constraints, weights=weights))


class RankLimited(Learner):
    """Aczel's sum of products of unknown functions, as a rank-limited tensor product.

    Matches least squares without a penalty on a model whose one output is
    ``sum_k p_k(s) q_k(t)`` with every function unknown
    (:func:`rank_structure`).  Its full tensor product is solved by
    :class:`~funcnets.learn.learners.TensorBlockLeastSquares` on the same
    checked data, then truncated and refined by alternating least squares.
    """

    name = "rank_limited"
    streams = False

    def matches(self, problem):
        return (problem.method == "lstsq" and problem.penalty is None
                and rank_structure(problem.spec) is not None)

    def fit(self, problem, source=None):
        spec, data = problem.spec, problem.data
        found = rank_structure(spec)
        out, s, t, p_names, q_names = found
        bp, bq = _side_basis(problem.bases, p_names, "p"), _side_basis(problem.bases, q_names, "q")
        tensor = _tensor_spec(spec, out, s, t, bp.n_basis, bq.n_basis)
        full = TensorBlockLeastSquares().fit(problem.derive(
            spec=tensor, data={s: data[s], t: data[t], out: data[out]}, bases={"rows": bp, "cols": bq},
            constraints=None))
        return RankFittedNetwork(full, spec, found, data, problem.constraints, problem.weights)

    def learned_as(self, problem):
        return ("as a rank-limited model (its output is a sum of products of unknown functions: "
                "funcnets.learn.rank.fit_rank)")


def alternate(Phi, Psi, z, w, B, D, iterations=None, tolerance=None):
    """Alternating least squares for ``z ~ sum_k (Phi B)[:, k] (Psi D)[:, k]``.

    ``Phi`` (n, M) and ``Psi`` (n, N) are the two bases at the data, ``B``
    (M, r) and ``D`` (N, r) the start, ``w`` (n,) weights or None.  Returns
    ``(B, D, rss_start, rss, rounds)``.
    """
    iterations = ALS_ITERATIONS if iterations is None else iterations
    tolerance = ALS_TOLERANCE if tolerance is None else tolerance
    w = np.ones(len(z)) if w is None else np.asarray(w, dtype=float)
    start = current = _rss(Phi, Psi, z, w, B, D)
    rounds = 0
    while rounds < iterations and current > 1e-28 * max(float(np.sum(w * z * z)), 1e-300):
        B = _half_step(Phi, Psi @ D, z, w)
        D = _half_step(Psi, Phi @ B, z, w)
        rounds += 1
        new = _rss(Phi, Psi, z, w, B, D)
        done = current - new <= tolerance * current
        current = min(current, new)
        if done:
            break
    return B, D, start, current, rounds


def _rss(Phi, Psi, z, w, B, D):
    r = z - np.sum((Phi @ B) * (Psi @ D), axis=1)
    return float(np.sum(w * r * r))


def _half_step(X, other, z, w):
    """The least-squares ``B`` (M, r) of ``z ~ sum_k (X B)[:, k] other[:, k]``, other side fixed."""
    M, r = X.shape[1], other.shape[1]
    G, h = np.zeros((M * r, M * r)), np.zeros(M * r)
    for a in range(0, len(z), _ALS_BLOCK):
        rows = slice(a, a + _ALS_BLOCK)
        A = (X[rows, :, None] * other[rows, None, :]).reshape(-1, M * r)  # column i r + k
        Aw = A * w[rows, None]
        G += A.T @ Aw
        h += Aw.T @ z[rows]
    return np.linalg.lstsq(G, h, rcond=None)[0].reshape(M, r)


def _side_basis(bases, names, side):
    if not isinstance(bases, dict):
        return bases
    chosen = [bases.get(n) for n in names]
    if any(b is None for b in chosen):
        raise ParameterError(
            f"The 'bases' parameter of fit_rank must give a basis for every function "
            f"{', '.join(names)}. Missing: {', '.join(n for n, b in zip(names, chosen) if b is None)}.")
    if any(b != chosen[0] for b in chosen):
        raise ParameterError(
            f"The 'bases' parameter of fit_rank must give the same basis to {', '.join(names)} "
            f"(the {side} side of the rank-limited model shares one basis).")
    return chosen[0]


def _tensor_spec(spec, out, s, t, M, N):
    """``sum_ij C_i_j rows_i(s) cols_j(t)`` with the two bases as given families."""
    S, T = sympy.Symbol(s), sympy.Symbol(t)
    rows = [sympy.Function(f"rows_{i}") for i in range(M)]
    cols = [sympy.Function(f"cols_{j}") for j in range(N)]
    expr = sympy.Add(*[sympy.Symbol(f"C_{i}_{j}") * rows[i](S) * cols[j](T)
                       for i in range(M) for j in range(N)])
    given = {f"rows_{i}": ("rows", i) for i in range(M)}
    given.update({f"cols_{j}": ("cols", j) for j in range(N)})
    constants = tuple(f"C_{i}_{j}" for i in range(M) for j in range(N))
    return ModelSpec.from_expressions({out: expr}, inputs=spec.inputs, given=given,
                                      constants=constants, name=f"{spec.name} (full tensor product)")


class RankFittedNetwork(FittedNetwork):
    """A fitted ``sum_{k<r} p_k(s) q_k(t)``: the truncated tensor fit, with ``p_k``, ``q_k`` by name.

    Predictions use the rank-``r`` coefficient matrix; ``function``,
    ``coefficients`` and ``functions`` know the ``p_k``, ``q_k`` and the
    original network's functions (their solutions); ``rank_inputs`` is ``(s, t)``, the
    inputs of the ``p_k`` and of the ``q_k``.  ``diagnostics["rank_limited"]``
    holds the rank, the singular values of the full fit and the gauge points.
    """

    def __init__(self, full, spec, found, data, constraints, weights=None):
        super().__init__(full._form, full._coef, full.diagnostics, full.vector_outputs)
        self.rank_spec = spec
        out, s, t, self._p_names, self._q_names = found
        self.rank_inputs = (s, t)
        r = len(self._p_names)
        C = full.coefficients("C")
        if C.ndim != 2:
            raise FitError("fit_rank needs a scalar output (one column of data).")
        U, sigma, Vt = np.linalg.svd(C)
        if len(sigma) < r or sigma[r - 1] <= 1e-12 * max(sigma[0], 1e-300):
            raise FitError(
                f"The full tensor fit of '{spec.name}' has rank below {r} (singular values "
                f"{np.array2string(sigma[:r + 1], precision=3)}): the data are of lower rank than "
                "the model; simplify a network with fewer products.")
        B, D = U[:, :r] * sigma[:r], Vt[:r].T
        basis_s, basis_t = self._form.given_bases["rows"], self._form.given_bases["cols"]
        S, T = _vector(data[s]), _vector(data[t])
        Phi, Psi = basis_s.dense_design_matrix(S), basis_t.dense_design_matrix(T)
        B, D, rss_truncated, rss, rounds = alternate(Phi, Psi, _vector(data[out]), weights, B, D)
        points = _gauge_points(spec, s, data[s], constraints, r)
        Pm = basis_s.dense_design_matrix(np.array(points)) @ B  # [l, k] = p_k(s_l)
        if np.linalg.cond(Pm) > 1e12:
            raise FitError(
                f"The gauge points {points} do not fix p: the matrix [p_k(s_l)] is singular there. "
                "Pass other points with constraints={'s_0': ..., ...}.")
        self._B = np.linalg.solve(Pm.T, B.T).T  # B Pm^-1
        self._D = D @ Pm.T
        truncated = self._B @ self._D.T
        start = self._form.block("constants").start
        tensor = self._form.tensor
        for (i, j), col in np.ndenumerate(tensor.order):
            self._coef[start + col, 0] = truncated[i, j]
        self.diagnostics["rank_limited"] = {"rank": r, "singular_values": sigma.tolist(),
                                            "gauge_points": list(points),
                                            "rss_truncated": rss_truncated, "rss": rss,
                                            "als_rounds": rounds}
        self.training_errors = self.errors(data)

    @property
    def _model(self):
        return self.rank_spec

    def _learned(self):
        """The ``p_k`` and ``q_k`` by name, each ``(basis, coefficients (n_basis, 1))``."""
        rows, cols = self._form.given_bases["rows"], self._form.given_bases["cols"]
        return {**{name: (rows, self._B[:, [k]]) for k, name in enumerate(self._p_names)},
                **{name: (cols, self._D[:, [k]]) for k, name in enumerate(self._q_names)}}


def gauge_names(spec, s, r):
    """The names of the ``r`` gauge points ``s_l`` of ``p_k(s_l) = delta_kl``: the
    simplification's (``aczel_bilinear``), else fresh ones after ``s`` (a sum of products
    built directly has no equation, so no Step 4 of its own: the gauge is the learner's)."""
    names = sorted((str(k) for k in spec.gauge), key=str)[:r]
    while len(names) < r:
        names.append(fresh_gauge_name(names, spec, f"{s}_"))
    return names


def _gauge_points(spec, s, values, constraints, r):
    names = gauge_names(spec, s, r)
    if constraints is not None and not isinstance(constraints, dict):
        raise ParameterError(
            "The 'constraints' parameter of fit must be None or a dict of gauge points "
            f"({', '.join(names)}) for a rank-limited model (its gauge p_k(s_l) = delta_kl is "
            f"fixed after the fit). Got {type(constraints).__name__} instead.")
    given = dict(constraints or {})
    unknown = [k for k in given if k not in names]
    if unknown:
        raise ParameterError(
            f"The 'constraints' parameter of fit_rank must map the gauge points {names} to values. "
            f"Got the unknown key(s) {unknown} instead.")
    source = ArraySource({s: values}, chunk_rows=max(len(values), 1))  # in memory: one chunk
    return [float(given[n]) if n in given else gauge_point(source, operator.itemgetter(s), (l + 1) / (r + 1))
            for l, n in enumerate(names)]
