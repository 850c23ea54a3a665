"""The one solve of penalized, constrained normal equations, for every learner.

Solves ::

    minimize  |W^(1/2) (A c - b)|^2 + lam * c^T P c   subject to  C c = d

from the normal equations alone -- ``G = A^T W A``, ``h = A^T W b`` (one
column per right-hand side), summed over the chunks of any source -- by
:meth:`BackEnd.solve`, with one of two back-ends:

``"null-space"`` (:class:`NullSpace`: a dense ``G``, the general learner)
    The constraints by their null space (:func:`null_space`, the learner's
    one reduction: pivoted QR of ``C^T``, ``c = c0 + Z y``), the reduced ``Z^T (G + lam P) Z`` by dense
    Cholesky, its exact 2-norm condition number and rank from its
    eigenvalues (the messages name what the data leave free).
``"augmented"`` (:class:`Augmented`: the sparse ``G`` of a tensor block)
    The constraints by the augmented system ``G + lam P + rho C^T C``
    (exact for every feasible ``c``) and a Schur-complement projection onto
    ``C c = d``; dense Cholesky up to :data:`DENSE_LIMIT` unknowns, banded
    beyond in the narrower of a block's two orders; both with LAPACK's 1-norm
    condition estimate (``pocon``; for the band :func:`inverse_norm`, its
    algorithm, as scipy has no ``pbcon``).

Both share :func:`factorize`, the trust limit of the normal equations
(:data:`~funcnets.learn.solution.NORMAL_LIMIT`), and the one step of
iterative refinement :func:`refine` above
:data:`~funcnets.learn.solution.REFINE_ABOVE`.  A plain system the normal
equations cannot be trusted with is solved by pivoted QR of its rows
(:func:`~funcnets.learn.tensor._result.qr_lstsq`) where the caller holds
them and they fit (the ``rows`` argument of :meth:`BackEnd.solve`).

>>> import numpy as np
>>> A = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
>>> G, h = A.T @ A, A.T @ np.array([[1.0], [2.0], [3.0]])
>>> refuse, equal = (lambda factor, A: ValueError("singular")), (np.array([[1.0, -1.0]]), np.zeros(1))
>>> [np.round(back_end.solve(0.0, 1e6, refuse).coefficients.ravel(), 12) for back_end in
...  (NullSpace(G, h), NullSpace(G, h, None, equal), Augmented(G, h, equal))]
[array([1., 2.]), array([1.5, 1.5]), array([1.5, 1.5])]
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .._null_space import check_constraints, inconsistent, null_space, reduce_penalized

__all__ = ["BackEnd", "NullSpace", "Augmented", "Factor", "Solved", "factorize", "inverse_norm", "null_space",
           "refine", "DENSE_LIMIT"]

#: Unknowns up to which :func:`factorize` factorizes dense (then banded, for a sparse matrix).
DENSE_LIMIT = 400


@dataclass
class Factor:
    """A Cholesky factorization: ``solve(b) = A^-1 b`` (None where ``A`` is not definite), the
    condition number of the design ``A`` comes from (``sqrt(cond(A))``) and, where exact, the rank."""

    solve: object
    condition: float
    rank: int | None = None


@dataclass
class Solved:
    """The coefficients ``(p, d)`` of a solve, its factor, ``step(g)``: the correction
    ``c += step(g)`` of one refinement step for ``g = A^T W (b - A c)`` (:func:`refine`), and the
    matrix factorized."""

    coefficients: np.ndarray
    factor: Factor
    step: object
    matrix: object = None


def factorize(A, support=None, exact=False):
    """The :class:`Factor` of the symmetric positive definite ``A`` (dense or sparse).

    ``exact``: the condition number and rank from ``A``'s eigenvalues (dense
    ``A``).  Else LAPACK's ``pocon`` estimate for a dense ``A`` or up to
    :data:`DENSE_LIMIT` unknowns, and beyond a banded Cholesky (``support``: ``((ks, kt), (M, N))``
    of a tensor block, whose unknowns ``i * N + j`` are reordered t-major
    where that band is narrower) with the same estimate from the band
    (:func:`inverse_norm`, the algorithm of ``pocon``: a few solves).
    """
    K = A.shape[0]
    if exact:
        return _exact(np.asarray(A, dtype=float))
    order = None
    if support is not None:
        (ks, kt), (M, N) = support
        if (ks - 1) * N + kt > (kt - 1) * M + ks:
            order = np.arange(K).reshape(M, N).T.ravel()  # t-major position -> natural index
    if order is None and not sp.issparse(A):
        return _dense(A)
    if K > DENSE_LIMIT:
        return _banded(sp.csr_array(A), order)
    A = A.toarray() if sp.issparse(A) else np.asarray(A)
    return _dense(A) if order is None else _reordered(_dense(A[np.ix_(order, order)]), order)


def _exact(A):
    evals = np.linalg.eigvalsh(A)
    top = evals[-1]
    if top <= 0:
        return Factor(None, np.inf, 0)
    rank = int(np.count_nonzero(evals > top * A.shape[0] * np.finfo(float).eps))
    condition = float(np.sqrt(top / evals[0])) if evals[0] > 0 else np.inf
    try:
        factor = sla.cho_factor(A, check_finite=False)
    except np.linalg.LinAlgError:
        return Factor(None, np.inf, rank)
    return Factor(lambda b: sla.cho_solve(factor, b, check_finite=False), condition, rank)


def _reordered(inner, order):
    """The factor of ``A`` from ``inner``, that of ``A[order][:, order]``."""
    if inner.solve is None:
        return inner

    def solve(b):
        out = np.empty_like(b, dtype=float)
        out[order] = inner.solve(b[order])
        return out

    return Factor(solve, inner.condition)


def _dense(G):
    """Dense Cholesky by LAPACK directly (``potrf``, ``potrs``: what ``cho_factor`` and ``cho_solve`` run,
    without their wrappers' checks and copies, which cost more than a small system's factorization)."""
    L, info = sla.lapack.dpotrf(G, lower=1, clean=0)
    if info != 0:
        return Factor(None, np.inf)
    rcond, _ = sla.lapack.dpocon(L, np.abs(G).sum(axis=0).max(), uplo="L")  # (||G||_1: methods, not wrappers)
    if not rcond > 0:
        return Factor(None, np.inf)
    return Factor(lambda b: _potrs(L, b), float(np.sqrt(1.0 / rcond)))


def _potrs(L, b):
    """``A^-1 b`` from the lower Cholesky factor ``L`` of ``A`` (``b`` a vector or columns)."""
    x, info = sla.lapack.dpotrs(L, b, lower=1)
    if info != 0:
        raise ValueError(f"LAPACK potrs refused argument {-info}")  # a programming error: shapes disagree
    return x


def _banded(G, order=None):
    """Banded Cholesky of the sparse ``G`` (CSR), its unknowns in ``order`` (None: as they are).

    The lower band is filled straight from ``G``'s entries in LAPACK's
    column-major layout (one scatter by flat position, in ``G``'s row order),
    and factorized in place (no copy of the band); ``||G||_1`` comes from the
    same entries, summed by row (no copy of ``G``).
    """
    K = G.shape[0]
    G.sum_duplicates()  # (one entry per position: the band takes each once)
    if order is None:
        rows, cols = np.repeat(np.arange(K), np.diff(G.indptr)), G.indices
    else:
        position = np.argsort(order)
        rows, cols = np.repeat(position, np.diff(G.indptr)), position[G.indices]
    offset = rows - cols
    lower = offset >= 0
    width = int(np.max(offset, initial=0)) + 1
    ab = np.zeros((width, K), order="F")
    ab.reshape(-1, order="F")[(cols * width + offset)[lower]] = G.data[lower]  # ab[offset, col]: a view
    cb, info = sla.lapack.dpbtrf(ab, lower=1, overwrite_ab=1)
    if info != 0:
        return Factor(None, np.inf)

    def solve(b):
        return sla.cho_solve_banded((cb, True), b, check_finite=False)

    def column(j):  # A^-1 e_j: L^-1 e_j is zero above j, so the forward pass starts there
        y = np.zeros((K, 1))
        y[j] = 1.0
        y[j:] = sla.lapack.dtbtrs(cb[:, j:], y[j:], uplo="L")[0]
        return sla.lapack.dtbtrs(cb, y, uplo="L", trans="T", overwrite_b=1)[0][:, 0]

    # ||G||_1 (symmetric: rows = columns), summed row by row as scipy's abs(G).sum(axis=1) (every row
    # holds its diagonal: a factor exists)
    norm = float(np.max(np.add.reduceat(np.abs(G.data), G.indptr[:-1])))
    inverse = inverse_norm(solve, K, column=column)
    condition = float(np.sqrt(norm * inverse)) if np.isfinite(inverse) and inverse > 0 else np.inf
    factor = Factor(solve, condition)
    return factor if order is None else _reordered(factor, order)


def inverse_norm(solve, K, max_steps=5, column=None):
    """Hager and Higham's estimate of ``||A^-1||_1`` for a symmetric ``A``, from ``solve(b) = A^-1 b``.

    The algorithm of LAPACK's ``dlacn2`` (which ``pocon`` uses, Higham 1988,
    "FORTRAN codes for estimating the one-norm of a real or complex matrix"),
    with ``A^-T = A^-1``: a lower bound, nearly always within a factor 3 of
    the norm, from 4 to ``2 max_steps + 1`` solves (usually 5 or 6).  Where
    LAPACK's test for cycling stops the search, the larger of the last two
    estimates is kept (both are lower bounds).  ``column(j)``, where given,
    is ``solve(e_j)`` done more cheaply (a band's forward pass from ``j``).

    >>> import numpy as np
    >>> A = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 2.0]])
    >>> est = inverse_norm(lambda b: np.linalg.solve(A, b), 3)
    >>> bool(np.isclose(est, np.linalg.norm(np.linalg.inv(A), 1)))
    True
    """
    y = solve(np.full(K, 1.0 / K))
    if K == 1:
        return float(abs(y[0]))
    est = float(np.sum(np.abs(y)))
    signs = np.where(y >= 0, 1.0, -1.0)
    j = int(np.argmax(np.abs(solve(signs))))
    for _ in range(max_steps - 1):
        y = solve(np.eye(1, K, j).ravel()) if column is None else column(j)  # column j of A^-1
        previous, est = est, float(np.sum(np.abs(y)))
        new = np.where(y >= 0, 1.0, -1.0)
        if np.array_equal(new, signs) or est <= previous:  # converged, or cycling
            est = max(est, previous)
            break
        signs = new
        x = solve(signs)
        last, j = j, int(np.argmax(np.abs(x)))
        if x[last] == abs(x[j]):
            break
    alternating = np.where(np.arange(K) % 2 == 0, 1.0, -1.0) * (1.0 + np.arange(K) / (K - 1))
    return max(est, 2.0 * float(np.sum(np.abs(solve(alternating)))) / (3.0 * K))


def refine(solved, G, g, rss=None):
    """One step of iterative refinement: ``(c + dc, rss)`` with ``dc = step(g)``.

    ``g = A^T W (b - A c)`` from a pass over the data; ``rss``, where given (the
    exact residual's), is updated to the refined coefficients'.
    """
    dc = solved.step(g)
    if rss is not None:
        rss = np.maximum(rss - 2 * np.sum(dc * g, axis=0) + np.sum(dc * (G @ dc), axis=0), 0.0)
    return solved.coefficients + dc, rss


class BackEnd:
    """Summed normal equations ``(G, h)`` with constraints and a penalty ``P``: one back-end.

    :meth:`solve` is the one solve of every learner; a back-end says how it
    forms the system at a weight (:meth:`system`), meets the constraints
    (:meth:`coefficients`) and corrects a refinement step (:meth:`correction`);
    ``support`` and ``exact`` are :func:`factorize`'s.
    """

    support, exact = None, False

    def solve(self, weight, limit, refuse, rows=None, check=None):
        """The :class:`Solved` system at penalty weight ``weight``.

        ``check(A)``, where given, sees the system before it is factorized (and
        may refuse it).  A system whose factorization fails, whose condition
        number exceeds ``limit`` or whose exact rank is below its size is solved
        by ``rows(factor, A)`` where given (pivoted QR of the rows in memory;
        None where they do not fit), else refused: ``refuse(factor, A)``
        returns the error to raise.
        """
        A, b = self.system(weight)
        if check is not None:
            check(A)
        factor = factorize(A, self.support, self.exact)
        deficient = factor.rank is not None and factor.rank < A.shape[0]
        if factor.solve is None or not factor.condition <= limit or deficient:
            out = None if rows is None else rows(factor, A)
            if out is not None:
                return out
            raise refuse(factor, A)
        return Solved(self.coefficients(factor, b), factor, lambda g: self.correction(factor, g), A)


class NullSpace(BackEnd):
    """The dense back-end: the constraints' null space, ``c = c0 + Z y`` (module docstring).

    ``constraints``: ``(C, d)``, or the ``(c0, Z, rank)`` of :func:`null_space`
    already computed; ``bb = diag(b^T W b)`` for the reduced residual sum of
    squares :attr:`bb`; with ``P``, ``c0`` is taken P-orthogonal to the null
    space (:func:`~funcnets.learn._null_space.reduce_penalized`), so that the
    reduced problem is the penalized fit at every weight.
    """

    exact = True

    def __init__(self, G, h, bb=None, constraints=None, P=None):
        p, d = G.shape[0], h.shape[1]
        bb = np.zeros(d) if bb is None else bb
        if constraints is None or len(constraints) == 2:
            constraints = null_space(*(constraints or (None, None)), p, d)
        c0, self.Z, self.n_constraints = constraints
        self.G, self.h, self.bb, self.P, self.c0 = reduce_penalized(G, h, bb, P, c0, self.Z)
        self.n_free = self.G.shape[0]

    def system(self, weight=0.0):
        return (self.G if self.P is None else self.G + weight * self.P), self.h

    def coefficients(self, factor, b):
        return self.c0 + self.correction(factor, b, reduced=True)

    def correction(self, factor, g, reduced=False):
        y = factor.solve(g if self.Z is None or reduced else self.Z.T @ g)
        return y if self.Z is None else self.Z @ y


class Augmented(BackEnd):
    """The sparse back-end: constraints by augmentation and projection (module docstring).

    ``support``: ``((ks, kt), (M, N))`` of a tensor block, for the narrower band.
    """

    def __init__(self, G, h, constraints=None, P=None, support=None):
        self.G, self.h, self.P, self.support = G, h, P, support
        self.Kc = None
        if constraints is not None:
            Kc, kc = check_constraints(constraints, G.shape[0], h.shape[1])
            self.Kc, self.kc = (Kc, kc) if len(Kc) else (None, None)

    def system(self, weight=0.0):
        A, b = self.G, self.h
        if self.P is not None:
            A = A + weight * self.P
        if self.Kc is not None:
            rho = A.diagonal().sum() / max(float(np.sum(self.Kc * self.Kc)), np.finfo(float).tiny)
            A = A + rho * sp.csr_array(self.Kc.T @ self.Kc)  # exact for every feasible c; makes A definite
            b = b + rho * (self.Kc.T @ self.kc)
        return A, b

    def coefficients(self, factor, b):
        c = factor.solve(b)
        return c if self.Kc is None else _meet(c, factor.solve, self.Kc, self.kc)

    def correction(self, factor, g):
        return factor.solve(g)


def _meet(c, solve, Kc, kc):
    """Project the minimizer onto ``Kc c = kc`` through the Schur complement (A-inner product)."""
    Y = solve(Kc.T)  # A^-1 K^T, (K, m)
    S = Kc @ Y
    mult = np.linalg.lstsq(S, Kc @ c - kc, rcond=None)[0]
    c = c - Y @ mult
    miss = np.max(np.abs(Kc @ c - kc), initial=0.0)
    scale = max(np.max(np.abs(kc), initial=0.0), np.max(np.abs(c), initial=0.0), 1.0)
    if miss > 1e-8 * scale:  # refused by the one reduction, with its distance (as a search refuses them)
        null_space(Kc, kc, Kc.shape[1], kc.shape[1])
        raise inconsistent(Kc.shape[0], miss)
    return c
