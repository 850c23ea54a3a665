"""Knots taken away again after the rounds: fewer coefficients that still meet the tolerance.

FITPACK only ever adds knots.  Once the rounds of a fit to a tolerance meet
it (:func:`funcnets.surface.tolerance.refine`: scattered points, and
unweighted grids, :func:`remove_grid_knots`), each interior
knot is tried for removal (knot removal, Lyche and Morken 1988, who remove
knots where the spline hardly changes; here the test is the exact residual).
The spline space without a knot is a subspace of the space with it: its
B-splines are the finer ones times the knot-insertion matrix ``T``
(Boehm 1980; ``B_coarse = B_fine T``).  The least-squares fit ``c`` with the
knots found has a residual orthogonal to its design ``A``, so the
least-squares fit in the coarser space has the residual energy

    ``fp' = fp + min_c' (c - T c')^T G (c - T c')``,  ``G = A^T W A``,

exactly, with ``c' = (T^T G T)^{-1} T^T G c``.  One pass over the points for
``G`` (:func:`funcnets.learn.tensor.tensor_normal_equations`, on the rows the
rounds hold; no pass at all where the rounds kept the ``G`` of their last solve,
``solve_scattered(keep_normal=True)``) prices every candidate with a small dense
solve, no refit.  The
knot that takes away the most coefficients (a knot in s takes one row of the
net, ``N`` coefficients) while ``fp'`` stays within the target goes, the one
of least ``fp'`` among equals; then the next, from the same ``G`` (every
coarser space is a subspace of the first), until none can go.  The learner
fits the knots left once, as it fits the rounds' knots.

Scattered points: only nets of at most :data:`REMOVAL_LIMIT` coefficients
are tried (the removal starts from a dense Cholesky factor and inverse of
``G``; each step after costs products of ``G``'s size, a rank update and a
projection).  On a grid ``G = Gs (x) Gt``, and the same price and the same
choice (:func:`_best`) need only each direction's banded ``B^T B`` and the
``M x N`` net (:func:`remove_grid_knots`): nets of any size are tried.

>>> import numpy as np
>>> U = np.r_[0, 0, 0, 0, 0.5, 1, 1, 1, 1]
>>> T = insertion_matrix(np.r_[0, 0, 0, 0, 1, 1, 1, 1.0], U, 3)   # the cubics in the cubic splines
>>> T.shape, bool(np.allclose(T.sum(axis=1), 1.0))                 # partition of unity kept
((5, 4), True)
"""

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.linalg import lapack

from .._blas import one_thread
from ..errors import ParameterError
from ..learn.tensor import tensor_normal_equations
from ..learn.tensor._grid import BandCholesky, lower_band

__all__ = ["remove_knots", "remove_grid_knots", "removable", "insertion_matrix", "REMOVAL_LIMIT", "MARGIN"]

#: Nets of more coefficients are not tried for removal.
REMOVAL_LIMIT = 400
#: A removal keeps ``fp'`` below ``(1 - MARGIN)`` times the target (rounding in ``G``).
MARGIN = 1e-9


def insertion_matrix(coarse, fine, degree):
    """``T`` with ``B_coarse = B_fine T`` (``(M_fine, M_coarse)``): ``fine`` holds every knot of ``coarse``.

    The product of one Boehm insertion (Boehm 1980) per knot of ``fine`` not in
    ``coarse``: inserting ``x`` into ``t`` (``t[k] <= x < t[k + 1]``) keeps the
    coefficients up to ``k - degree``, shifts those from ``k + 1`` on, and
    mixes the ones between as ``a Q_i + (1 - a) Q_{i-1}``, ``a = (x - t[i]) /
    (t[i + degree] - t[i])``.
    """
    t = np.asarray(coarse, dtype=float)
    T = np.eye(len(t) - degree - 1)
    extra = list(fine)
    for x in t:
        extra.remove(x)
    for x in extra:
        T = _boehm(t, x, degree) @ T
        t = np.insert(t, int(np.searchsorted(t, x, "right")), x)
    return T


def _boehm(t, x, degree):
    """The insertion matrix of the one knot ``x`` into ``t`` (:func:`insertion_matrix` of ``t`` and ``t``
    with ``x``; the removals of :func:`_greedy` take one knot each, and this is their ``T``)."""
    k = int(np.searchsorted(t, x, "right")) - 1
    step = np.zeros((len(t) - degree, len(t) - degree - 1))
    i = np.arange(len(t) - degree)
    keep, mix = i <= k - degree, (i > k - degree) & (i <= k)
    step[i[keep], i[keep]] = 1.0
    step[i[i > k], i[i > k] - 1] = 1.0
    j = i[mix]
    a = (x - t[j]) / (t[j + degree] - t[j])
    step[j, j] = a
    step[j, j - 1] = 1.0 - a
    return step


def removable(n_coefficients):
    """Whether a net of ``n_coefficients`` is tried for removal (at most :data:`REMOVAL_LIMIT`)."""
    return n_coefficients <= REMOVAL_LIMIT


def remove_knots(rows, values, weights, knots, degree, coefficients, fp, target, refine_t=True, G=None):
    """``(U, V, fp, removed)``: ``knots`` with knots taken away while the residual energy stays within ``target``.

    ``rows`` the two directions' :class:`~funcnets.bases.bspline_kernels.SplineRows`
    for ``knots`` at the points, ``coefficients`` ``(M, N, d)`` the least-squares
    fit with them and ``fp`` its residual energy (weighted like ``weights``).
    ``G``, where given, is the normal matrix of those rows (sparse or dense;
    ``solve_scattered(keep_normal=True)`` keeps the fit's, a streamed round sums
    it from its cell blocks, :mod:`funcnets.surface.tolerance_streamed`): it is
    used as it is instead of accumulated again, and ``rows``, ``values`` and
    ``weights`` are not read (None will do).
    """
    (U, V), (M, N) = knots, coefficients.shape[:2]
    if not removable(M * N):
        return U, V, fp, 0
    with one_thread():  # small dense products: threads only wait on each other
        if G is None:
            G = tensor_normal_equations(rows[0], rows[1], values, weights).G
        G = G.toarray() if sp.issparse(G) else np.array(G, dtype=float)
        if G.shape != (M * N, M * N):
            raise ParameterError(f"The normal matrix G given to remove_knots must have shape ({M * N}, {M * N}) "
                                 f"for the {M} x {N} net of the knots. Got {G.shape} instead; pass G=None "
                                 "to accumulate it from the rows.")
        return _greedy(G, coefficients.reshape(M * N, -1), (U, V), degree, fp, target, refine_t)


def remove_grid_knots(grams, coefficients, knots, degree, fp, target, refine_t=True):
    """``(U, V, fp, removed)``: :func:`remove_knots` on an unweighted grid, from each direction's ``B^T B``.

    On a grid the normal matrix is the Kronecker product ``G = Gs (x) Gt``
    (``grams``, each direction's ``B^T B``, dense or sparse) and a coarser space
    in s is ``T (x) I`` (:func:`insertion_matrix`), so the least-squares fit
    without an s knot is ``C' = (T^T Gs T)^{-1} T^T Gs C`` along s alone, and
    the price of taking the knot away, :func:`_single_costs`'s ``v^T S^{-1} v``
    with ``S = (a^T Gs^{-1} a) Gt^{-1}``, is ``fp' - fp = tr(V^T Gt V) / (a^T
    Gs^{-1} a)``, ``V = a^T C`` ``(N, d)`` -- ``tr((C - T C')^T Gs (C - T C')
    Gt)`` without ``C'`` (:func:`_grid_costs`).  Every step works on the
    banded ``M x M`` and ``N x N`` matrices and the ``M x N`` net: no ``M N x
    M N`` matrix, so any grid net is tried (the DEM's 1e4-7e4 coefficients).
    The removals are :func:`remove_knots`'s (:func:`_best`): the knot that
    takes the most coefficients away within ``target``, then the next from the
    coarser space's ``T^T Gs T`` and fit (:func:`_grid_coarser`), until none
    can go.  ``coefficients`` ``(M, N, d)`` the least-squares fit with
    ``knots``, ``fp`` its residual energy.
    """
    (U, V), (M, N) = knots, coefficients.shape[:2]
    if [np.shape(G) for G in grams] != [(M, M), (N, N)]:
        raise ParameterError(f"The normal matrices given to remove_grid_knots must have shapes ({M}, {M}) and "
                             f"({N}, {N}) for the {M} x {N} net of the knots. Got {np.shape(grams[0])} and "
                             f"{np.shape(grams[1])} instead; pass each direction's B^T B for those knots "
                             "(GridRounds.grams).")
    bands, factors = _directions(grams, degree)
    C, current, removed, nulls = np.array(coefficients, dtype=float), [U, V], 0, {}
    if not all(f.definite for f in factors):
        return U, V, fp, 0
    with one_thread():  # small banded products: threads only wait on each other
        while True:
            best = _best(_grid_costs(C, bands, factors, current, degree, refine_t, nulls), C.shape, fp, target)
            if best is None:
                return current[0], current[1], fp, removed
            axis, x, cost, _ = best
            (smaller,) = _without(current[axis], x)
            coarser = _grid_coarser(bands[axis], C, _boehm(smaller, x, degree[axis]), axis)
            if coarser is None:
                return current[0], current[1], fp, removed
            bands[axis], factors[axis], C = coarser
            fp, removed, current[axis] = fp + cost, removed + 1, smaller


def _grid_costs(C, bands, factors, knots, degree, refine_t, nulls):
    """``[(axis, x, extra energy, a), ...]`` of taking each interior knot away alone from the grid fit
    ``C`` ``(M, N, d)`` with ``knots``, from each direction's normal matrix (``bands``, its lower band, and
    ``factors``, its :class:`~funcnets.learn.tensor._grid.BandCholesky` ``G = L L^T``):
    :func:`_single_costs` for ``H = Gs^{-1} (x) Gt^{-1}``, a candidate's block ``S = (a^T Gs^{-1} a)
    Gt^{-1}`` (in s), so ``v^T S^{-1} v = tr(V^T Gt V) / (a^T Gs^{-1} a)``, ``V = a^T C``, and
    ``a^T Gs^{-1} a = |L^{-1} a|^2``."""
    out = []
    for axis in (0, 1) if refine_t else (0,):
        key = (axis, knots[axis].tobytes())
        if key not in nulls:
            xs, A = _null_vectors(knots[axis], degree[axis])
            nulls[key] = xs, A, sp.csr_array(A.T)  # (p + 2 entries a row)
        xs, A, AT = nulls[key]
        if not len(xs):
            continue
        along = np.moveaxis(C, axis, 0)  # (m, n_other, d)
        V = (AT @ along.reshape(len(A), -1)).reshape(len(xs), *along.shape[1:])  # a^T C of each candidate
        VT = np.ascontiguousarray(V.transpose(1, 0, 2)).reshape(V.shape[1], -1)  # (n_other, K d)
        energy = np.sum((VT * _band_times(bands[1 - axis], VT)).reshape(V.shape[1], len(xs), -1), axis=(0, 2))
        cost = energy / np.sum(np.square(factors[axis].forward(A.copy())), axis=0)
        out += [(axis, x, extra, A[:, k]) for k, (x, extra) in enumerate(zip(xs.tolist(), cost.tolist()))]
    return out


def _directions(grams, degree):
    """``(bands, factors)``: each direction's lower band of ``B^T B`` (:func:`_band_of`) and its
    :class:`~funcnets.learn.tensor._grid.BandCholesky` (no condition estimate: ``definite`` is read)."""
    bands = [_band_of(G, p) for G, p in zip(grams, degree)]
    return bands, [BandCholesky.of_band(ab, estimate=False) for ab in bands]


def _band_of(G, degree):
    """The lower band (LAPACK's, ``ab[o, j] = G[j + o, j]``, ``o <= degree``) of a B-spline direction's
    ``B^T B`` (dense or sparse): its B-splines ``degree + 1`` or more apart have supports that meet in a
    point at most, so the entries beyond are 0 (or rounding, in a product such as ``T^T G T``)."""
    ab = lower_band(sp.csr_array(G))
    out = np.zeros((degree + 1, ab.shape[1]), order="F")
    out[: min(len(ab), degree + 1)] = ab[: degree + 1]
    return out


def _band_times(ab, X):
    """``G X`` for the symmetric ``G`` of the lower band ``ab`` and ``X`` ``(m, r)``."""
    out = ab[0][:, None] * X
    for o in range(1, len(ab)):
        w = ab[o, : len(X) - o, None]
        out[o:] += w * X[:-o]
        out[:-o] += w * X[o:]
    return out


def _grid_coarser(ab, C, T1, axis):
    """``(band, factor, C')``: the normal matrix ``T1^T G T1`` of direction ``axis`` in the coarser space
    ``T1`` (one knot fewer, :func:`_boehm`; ``ab`` the band of ``G``), its lower band and banded factor,
    and the least-squares fit there, ``C' = (T1^T G T1)^{-1} T1^T G C`` along that axis (the other
    direction's factor of the Kronecker product cancels); None where ``T1^T G T1`` is not positive
    definite."""
    TT = sp.csr_array(T1.T)
    coarse = TT @ _band_times(ab, T1)  # (m - 1, m - 1), dense
    band = np.zeros((len(ab), len(coarse)), order="F")
    for o in range(len(ab)):
        band[o, : len(coarse) - o] = np.diagonal(coarse, -o)
    factor = BandCholesky.of_band(band, estimate=False)
    if not factor.definite:
        return None
    along = np.moveaxis(C, axis, 0)
    fit = factor.solve(TT @ _band_times(ab, along.reshape(len(T1), -1)))
    return band, factor, np.ascontiguousarray(np.moveaxis(fit.reshape(-1, *along.shape[1:]), 0, axis))


def _greedy(G, c, knots, degree, fp, target, refine_t):
    """The removals of :func:`remove_knots`, from the normal matrix ``G`` and the fit ``c`` ``(M N, d)``.

    One Cholesky factor of ``G`` gives the fit and ``H = G^{-1}``
    (:func:`_solve_and_invert`).  Each step prices every single removal from
    the current knots at once (:func:`_single_costs`, from the fit and ``H``),
    takes the best, and carries the fit and ``H`` into the smaller space
    without a factorization (:func:`_constrain`, then :func:`_coarser`): the
    fit there is again the least-squares fit and ``H`` the inverse of its
    normal matrix ``T^T G T``, so the next step's prices are exact too.
    """
    solved = _solve_and_invert(G, G @ c)
    if solved is None:
        return knots[0], knots[1], fp, 0
    (c, H), current, removed, nulls = solved, list(knots), 0, {}
    while True:
        shape = tuple(len(k) - p - 1 for k, p in zip(current, degree))
        best = _best(_single_costs(c, H, current, degree, refine_t, nulls), shape, fp, target)
        if best is None:
            return current[0], current[1], fp, removed
        axis, x, cost, a = best
        (smaller,) = _without(current[axis], x)
        T1 = _boehm(smaller, x, degree[axis])
        H, c = _coarser(*_constrain(c, H, a, shape, axis), np.linalg.solve(T1.T @ T1, T1.T).T, shape, axis)
        fp, removed = fp + cost, removed + 1
        current[axis] = smaller


def _best(candidates, shape, fp, target):
    """The removal to take of ``candidates`` ``[(axis, x, extra energy, a), ...]`` from the net ``shape``:
    the one that takes the most coefficients away (a knot in s one row of the net, ``N`` of them; in t a
    column) while ``fp`` plus its extra energy stays below ``(1 - MARGIN) target``, the cheapest among
    equals; None where none can go.  One rule for the scattered and the grid removals."""
    best, key = None, None
    for candidate in candidates:
        gone, cost = shape[1 - candidate[0]], candidate[2]
        if fp + cost <= (1 - MARGIN) * target and (key is None or (-gone, cost) < key):
            best, key = candidate, (-gone, cost)
    return best


def _constrain(c, H, a, shape, axis):
    """``(H', c')``: the inverse normal matrix ``H`` and the fit ``c`` of the net ``shape`` under the
    constraints ``a^T C = 0`` along ``axis`` (``K = kron(a, I)`` or ``kron(I, a)``): ``c' = c - H K
    S^{-1} K^T c`` and ``H' = H - H K S^{-1} K^T H``, ``S = K^T H K`` -- the constrained least-squares fit
    and its covariance, which live in the coarser space (``T (T^T G T)^{-1} T^T`` for ``H'``)."""
    M, N = shape
    if axis == 0:
        HK = np.tensordot(H.reshape(M * N, M, N), a, axes=(1, 0))  # (M N, N)
        S, v = np.tensordot(a, HK.reshape(M, N, N), axes=(0, 0)), np.tensordot(a, c.reshape(M, N, -1), axes=(0, 0))
    else:
        HK = H.reshape(M * N, M, N) @ a  # (M N, M)
        S, v = HK.reshape(M, N, M).transpose(0, 2, 1) @ a, c.reshape(M, N, -1).transpose(0, 2, 1) @ a
    X = np.linalg.solve(S, np.concatenate([v, HK.T], axis=1))
    d = c.shape[1]
    return H - HK @ X[:, d:], c - HK @ X[:, :d]


def _coarser(G, h, T1, shape, axis):
    """``(T^T G T, T^T h)`` for ``T`` the matrix ``T1`` along ``axis`` of the net ``shape``
    (``kron(T1, I)`` or ``kron(I, T1)``), applied along that axis alone (no Kronecker product formed).

    :func:`_greedy` applies it to ``H'`` and ``c'`` with ``T1 = W = T (T^T T)^{-1}`` (``T`` the
    insertion matrix, ``W^T T = I``): the constrained fit ``c' = T c_coarse`` gives ``W^T c' =
    c_coarse``, and ``H' = T (T^T G T)^{-1} T^T`` gives ``(T^T G T)^{-1}``."""
    M, N = shape
    m = T1.shape[1]
    if axis == 0:  # G[i, j, k, l] (rows (i, j), columns (k, l)): T1 on i and on k
        X = (T1.T @ G.reshape(M, -1)).reshape(m * N, M, N)  # [a, j, k, l] as ((a, j), k, l)
        X = (X.transpose(0, 2, 1) @ T1).transpose(0, 2, 1)  # ((a, j), b, l)
        return X.reshape(m * N, m * N), (T1.T @ h.reshape(M, -1)).reshape(m * N, -1)
    X = (G.reshape(-1, N) @ T1).reshape(M, N, M, m)  # T1 on l and on j: [i, j, k, b]
    X = (X.transpose(0, 2, 3, 1) @ T1).transpose(0, 3, 1, 2)  # [i, k, b, a] -> [i, a, k, b]
    return X.reshape(M * m, M * m), (h.reshape(M, N, -1).transpose(0, 2, 1) @ T1).transpose(0, 2, 1).reshape(M * m, -1)


def _single_costs(c, H, knots, degree, refine_t, nulls):
    """``[(axis, x, extra energy, a), ...]`` of taking each interior knot away alone, from the
    least-squares fit ``c`` ``(M N, d)`` with ``knots`` and the inverse ``H`` of its normal matrix.

    Taking ``x`` away constrains the coefficients ``C`` ``(M, N, d)`` by
    ``a^T C = 0`` along its direction (``a`` spans the left null space of the
    insertion matrix): the least-squares fit under it costs ``v^T S^{-1} v``
    more, ``v = a^T C`` and ``S`` the constraint's block of ``H = G^{-1}`` (all
    candidates of a direction at once).
    """
    M, N = (len(k) - p - 1 for k, p in zip(knots, degree))
    C, H = c.reshape(M, N, -1), H.reshape(M, N, M, N)
    out = []
    for axis in (0, 1) if refine_t else (0,):
        key = (axis, knots[axis].tobytes())  # ``nulls``: a direction whose knots stayed keeps its vectors
        if key not in nulls:
            nulls[key] = _null_vectors(knots[axis], degree[axis])
        xs, A = nulls[key]
        if not len(xs):
            continue
        pairs = (A.T[:, :, None] * A.T[:, None, :]).reshape(len(xs), -1)  # a_i a_k of each candidate
        if axis == 0:  # S_a = sum_ik a_i a_k H[i, :, k, :]
            v, S = np.einsum("ia,ijd->ajd", A, C), pairs @ H.transpose(0, 2, 1, 3).reshape(M * M, N * N)
        else:
            v, S = np.einsum("ja,ijd->aid", A, C), pairs @ H.transpose(1, 3, 0, 2).reshape(N * N, M * M)
        n = v.shape[1]
        cost = np.einsum("ajd,ajd->a", v, np.linalg.solve(S.reshape(len(xs), n, n), v))
        out += [(axis, x, extra, A[:, k]) for k, (x, extra) in enumerate(zip(xs.tolist(), cost.tolist()))]
    return out


def _solve_and_invert(G, h):
    """``(G^{-1} h, G^{-1})`` of the symmetric positive definite ``G`` from one Cholesky factor (LAPACK
    ``potrf``, ``potrs``, ``potri``: the inverse at half the work of solving for the identity), or None
    where ``G`` is not positive definite."""
    L, info = lapack.dpotrf(G, lower=True, clean=True)  # (its upper triangle zero, and so potri's)
    if info != 0:
        return None
    c, _ = lapack.dpotrs(L, h, lower=True)
    H, info = lapack.dpotri(L, lower=True)
    if info != 0:
        return None
    full = H + H.T
    np.fill_diagonal(full, np.diagonal(H))
    return c, full


def _null_vectors(knots, degree):
    """``(xs, A)``: the distinct interior knots and, per column, the vector ``a`` whose constraint
    ``a^T c = 0`` takes that knot away (the left null space of its insertion matrix).

    For a simple knot ``x = t[r]``, ``a^T c`` is the jump of the spline's
    ``degree``-th derivative at ``x`` (zero exactly where the knot can go): the
    ``B_i``, ``r - degree - 1 <= i <= r``, jump by ``(t[i + degree + 1] - t[i]) /
    prod_j (x - t[j])`` (``j`` over ``B_i``'s other knots, up to a common
    factor), the divided-difference form of a B-spline; a knot of higher
    multiplicity takes the null vector of its insertion matrix (an SVD).
    """
    p, t = degree, np.asarray(knots, dtype=float)
    xs = np.unique(t[p + 1: len(t) - p - 1])
    A = np.zeros((len(t) - p - 1, len(xs)))
    r = np.searchsorted(t, xs, "left")
    simple = np.searchsorted(t, xs, "right") - r == 1
    cols, at = np.flatnonzero(simple), r[simple]
    i = at[:, None] + np.arange(-p - 1, 1)  # (simple knots, p + 2): the B_i whose support holds x
    gaps = xs[cols, None, None] - t[i[:, :, None] + np.arange(p + 2)]
    gaps[gaps == 0.0] = 1.0  # B_i's own knot x left out of the product
    a = (t[i + p + 1] - t[i]) / gaps.prod(axis=2)
    A[i, cols[:, None]] = a / np.abs(a).max(axis=1, keepdims=True)
    for col in np.flatnonzero(~simple):
        (smaller,) = _without(t, xs[col])
        A[:, col] = np.linalg.svd(insertion_matrix(smaller, t, p))[0][:, -1]
    return xs, A


def _without(knots, x):
    """The knot vector with one copy of ``x`` taken away (none where ``x`` is not in it)."""
    at = int(np.searchsorted(knots, x, "left"))
    return [np.delete(knots, at)] if at < len(knots) and knots[at] == x else []
