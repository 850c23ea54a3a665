"""Knots taken away again after the rounds: fewer coefficients that still meet the tolerance.

FITPACK only ever adds knots.  Once the rounds of a scattered fit to a
tolerance meet it (:func:`funcnets.surface.tolerance.refine`), each interior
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
rounds hold) prices every candidate with a small dense solve, no refit.  The
knot that takes away the most coefficients (a knot in s takes one row of the
net, ``N`` coefficients) while ``fp'`` stays within the target goes, the one
of least ``fp'`` among equals; then the next, from the same ``G`` (every
coarser space is a subspace of the first), until none can go.  The learner
fits the knots left once, as it fits the rounds' knots.

Only nets of at most :data:`REMOVAL_LIMIT` coefficients are tried (a
candidate costs a dense Cholesky of the net's size).

>>> import numpy as np
>>> U = np.r_[0, 0, 0, 0, 0.5, 1, 1, 1, 1]
>>> T = insertion_matrix(np.r_[0, 0, 0, 0, 1, 1, 1, 1.0], U, 3)   # the cubics in the cubic splines
>>> T.shape, bool(np.allclose(T.sum(axis=1), 1.0))                 # partition of unity kept
((5, 4), True)
"""

import numpy as np
from scipy.linalg import cho_factor, cho_solve, LinAlgError

from .._blas import one_thread
from ..learn.tensor import tensor_normal_equations

__all__ = ["remove_knots", "insertion_matrix", "REMOVAL_LIMIT", "MARGIN"]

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
        T = step @ T
        t = np.insert(t, k + 1, x)
    return T


def remove_knots(rows, values, weights, knots, degree, coefficients, fp, target, refine_t=True):
    """``(U, V, fp, removed)``: ``knots`` with knots taken away while the residual energy stays within ``target``.

    ``rows`` the two directions' :class:`~funcnets.bases.bspline_kernels.SplineRows`
    for ``knots`` at the points, ``coefficients`` ``(M, N, d)`` the least-squares
    fit with them and ``fp`` its residual energy (weighted like ``weights``).
    """
    (U, V), (M, N) = knots, coefficients.shape[:2]
    if M * N > REMOVAL_LIMIT:
        return U, V, fp, 0
    with one_thread():  # small dense products: threads only wait on each other
        G = tensor_normal_equations(rows[0], rows[1], values, weights).G.toarray()
        return _greedy(G, coefficients.reshape(M * N, -1), knots, degree, fp, target, refine_t)


def _greedy(G, c, knots, degree, fp, target, refine_t):
    """The removals of :func:`remove_knots`, from the normal matrix ``G`` and the fit ``c`` ``(M N, d)``."""
    (U, V), Gc = knots, G @ c
    M, N = (len(k) - p - 1 for k, p in zip(knots, degree))
    allowed = (1 - MARGIN) * target - fp
    hopeful = _hopeful(G, c.reshape(M, N, -1), knots, degree, allowed, refine_t)
    current, maps, cost, removed = [U, V], [np.eye(M), np.eye(N)], 0.0, 0
    while True:
        best = None
        for axis, candidate in ((a, k) for a, x in hopeful for k in _without(current[a], x)):
            T1 = insertion_matrix(candidate, knots[axis], degree[axis])
            T = np.kron(T1, maps[1]) if axis == 0 else np.kron(maps[0], T1)
            extra = _extra_energy(G, Gc, c, T)
            gone = maps[1 - axis].shape[1]  # one row (s) or column (t) of the net
            if extra is not None and extra <= allowed and (best is None or (-gone, extra) < (-best[0], best[1])):
                best = (gone, extra, axis, candidate, T1)
        if best is None:
            return current[0], current[1], fp + cost, removed
        _, cost, axis, current[axis], maps[axis] = best
        removed += 1


def _hopeful(G, C, knots, degree, allowed, refine_t):
    """``[(axis, x), ...]``: the knots whose removal alone costs at most ``allowed`` (:func:`_single_costs`);
    with other knots gone too a removal can only cost more, so no other knot is ever tried."""
    return [(axis, x) for axis, x, cost in _single_costs(G, C, knots, degree, refine_t) if cost <= allowed]


def _single_costs(G, C, knots, degree, refine_t):
    """``[(axis, x, extra energy), ...]`` of taking each interior knot away alone (``C`` ``(M, N, d)``).

    Alone, taking ``x`` away constrains the fine coefficients by ``a^T C = 0``
    along its direction (``a`` spans the left null space of the insertion
    matrix), which costs ``v^T S^{-1} v`` with ``v = a^T C`` and ``S`` the
    constraint's block of ``G^{-1}`` (all candidates of a direction at once).
    """
    try:
        H = cho_solve(cho_factor(G), np.eye(len(G))).reshape(C.shape[0], C.shape[1], C.shape[0], C.shape[1])
    except LinAlgError:
        return []
    out = []
    for axis in (0, 1) if refine_t else (0,):
        xs = np.unique(knots[axis][degree[axis] + 1: len(knots[axis]) - degree[axis] - 1])
        if not len(xs):
            continue
        T = np.stack([insertion_matrix(k, knots[axis], degree[axis]) for x in xs for k in _without(knots[axis], x)])
        A = np.linalg.svd(T)[0][:, :, -1].T  # (M or N, candidates): each removal's one null vector
        if axis == 0:
            v, S = np.einsum("ia,ijd->ajd", A, C), np.einsum("ia,ijkl,ka->ajl", A, H, A)
        else:
            v, S = np.einsum("ja,ijd->aid", A, C), np.einsum("ja,ijkl,la->aik", A, H, A)
        cost = np.einsum("ajd,ajd->a", v, np.linalg.solve(S, v))
        out += [(axis, x, extra) for x, extra in zip(xs.tolist(), cost.tolist())]
    return out


def _without(knots, x):
    """The knot vector with one copy of ``x`` taken away (none where ``x`` is not in it)."""
    at = int(np.searchsorted(knots, x, "left"))
    return [np.delete(knots, at)] if at < len(knots) and knots[at] == x else []


def _extra_energy(G, Gc, c, T):
    """``min_c' (c - T c')^T G (c - T c')`` (None where ``T^T G T`` is not positive definite)."""
    GT = G @ T
    try:
        factor = cho_factor(T.T @ GT)
    except LinAlgError:
        return None
    d = c - T @ cho_solve(factor, T.T @ Gc)
    return float(np.sum(d * (G @ d)))
