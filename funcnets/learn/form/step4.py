"""The general Step 4: the directions the data leave free, and the constraints that fix exactly those.

A model linear in its unknowns determines its coefficients only up to the
directions its design ``A`` leaves free: ``z = f(x) + f(y) + g(w)`` leaves
``f + c, g - 2 c`` free, ``z = f(x) + g(y) + h(x + y)`` two levels and
``f + a x, g + a y, h - a (x + y)``.  Where a uniqueness theorem matched
(:mod:`funcnets.simplify.uniqueness`), its constraints fix that freedom; where
none did, this module does, for every linear model:

1. the gauge, an orthonormal basis ``N`` of the directions free on the data
   *and* on the data with every input and output permuted on its own (a gauge
   is free whatever the data; two inputs that happen to coincide leave more
   free, and that stays a SingularSystemError).  In memory :func:`free_rows`
   reads it from the SVD of the QR triangles of both designs
   (:func:`triangle`, chunk by chunk), the columns equilibrated, free below
   what the solver would trust; a streamed fit, which holds only summed normal
   matrices, uses :func:`free_directions` (equilibrated too, but the squared
   condition number resolves less: :data:`NULL_TOLERANCE`);
2. candidate constraints on named functions at named points: ``f(x_g) = 0``
   with ``x_g`` a data value at a quantile of ``f``'s training arguments
   (``0.5``, then ``0.25``, ``0.75``, ``0.125``, ...: the functions in turn),
   then ``c = 0`` for a constant, and, in a homogeneous system (every
   equation ``... = 0``, whose scale is free), one scale row ``k(x_b) -
   k(x_a) = 1`` on the inverted function of an implicit output (a difference,
   so it never stands in for a level);
3. :func:`select_rows`: the user's rows always, then the automatic ones in
   order (a theorem's first, then the candidates), each kept only where it
   raises ``rank(C N)``, and none once ``rank(C N) = dim N``.

Each row kept fixes one free direction and ``C N`` ends square and
nonsingular, so the constraints never restrict what the data determine: the
fit is the same whichever gauge is chosen, and a user's ``constraints=``
replace the automatic ones row for row.  A point is a data value, so a row
never fixes a coefficient that no data see (a B-spline span without data):
that is the coverage check's, or a penalty's, to determine.
:func:`funcnets.learn.solvers.gauge.gauge_rows` runs the same selection in
the solver, on the normal matrix.

Examples
--------
>>> import numpy as np
>>> A = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 1.0], [1.0, 1.0, 2.0]])  # columns 0 and 1 tied
>>> N = free_directions(A.T @ A)
>>> N.shape, bool(np.allclose(A @ N, 0))
((3, 1), True)
>>> C = np.eye(3)
>>> select_rows(C, np.zeros(3), (True, True, True), N)
([0], [1, 2])
>>> van_der_corput(5)
[0.5, 0.25, 0.75, 0.125, 0.625]
"""

from dataclasses import dataclass

import numpy as np
import sympy

from .._null_space import dense

__all__ = ["free_directions", "free_rows", "triangle", "rank", "select_rows", "van_der_corput", "data_points", "range_points",
           "complete", "Candidate", "NULL_TOLERANCE", "RANK_TOLERANCE", "GAUGE_PREFIX"]

#: The names of the general Step 4's points: ``x_g0``, ``x_g1``, ...
GAUGE_PREFIX = "x_g"

#: An eigenvalue of the equilibrated normal matrix below this fraction of its largest is a free
#: direction (a singular value below 1e-6 of the largest; a gauge direction is zero to rounding).
NULL_TOLERANCE = 1e-12

#: A singular value of the equilibrated design below this fraction of its largest is a free
#: direction (what the solver, at ``MAX_CONDITION = 1e12``, would refuse as singular).
ROW_TOLERANCE = 1e-12

#: Relative size of a singular value of ``C N`` below which a row fixes no further direction.
RANK_TOLERANCE = 1e-8


def free_directions(G):
    """An orthonormal basis ``(p, k)`` of the directions the normal matrix ``G`` leaves free.

    ``G`` is equilibrated first (``D^-1/2 G D^-1/2``, ``D`` its diagonal),
    so the tolerance :data:`NULL_TOLERANCE` does not depend on the units of
    the columns; a column of zeros is free.
    """
    G = np.asarray(G, dtype=float)
    p = G.shape[0]
    if p == 0:
        return np.zeros((0, 0))
    diag = np.clip(np.diag(G), 0.0, None)
    top = float(np.max(diag))
    if top <= 0:
        return np.eye(p)
    seen = diag > top * np.finfo(float).eps ** 2
    scale = np.where(seen, 1.0 / np.sqrt(np.where(seen, diag, 1.0)), 1.0)
    Gs = G * scale[:, None] * scale[None, :]
    Gs[~seen, :] = Gs[:, ~seen] = 0.0
    evals, evecs = np.linalg.eigh(Gs)
    free = evecs[:, evals <= max(float(evals[-1]), np.finfo(float).tiny) * NULL_TOLERANCE]
    return free if free.shape[1] == 0 else np.linalg.qr(scale[:, None] * free)[0]  # (columns' units)


def free_rows(R):
    """An orthonormal basis of the directions the rows ``R`` leave free (``R a = 0``), from their SVD.

    Accurate where :func:`free_directions` is not: a direction is free when
    its singular value, the columns equilibrated, is below
    :data:`ROW_TOLERANCE` of the largest -- below what the solver would trust
    (``MAX_CONDITION``) -- while on the normal matrix the squared condition
    leaves an ill-conditioned direction indistinguishable from a free one.
    """
    R = np.asarray(R, dtype=float)
    p = R.shape[1]
    norms = np.sqrt(np.einsum("ij,ij->j", R, R))
    top = float(np.max(norms, initial=0.0))
    if top <= 0:
        return np.eye(p)
    seen = norms > top * np.finfo(float).eps
    scale = np.where(seen, 1.0 / np.where(seen, norms, 1.0), 1.0)
    Rs = R * scale[None, :]
    Rs[:, ~seen] = 0.0
    _, sv, vt = np.linalg.svd(Rs, full_matrices=True)
    sv = np.concatenate([sv, np.zeros(p - len(sv))])
    free = vt[sv <= sv[0] * ROW_TOLERANCE].T
    return free if free.shape[1] == 0 else np.linalg.qr(scale[:, None] * free)[0]


def triangle(chunks):
    """The ``(p, p)`` triangle ``R`` with ``R^T R = A^T A``, by QR over ``(rows, A, b)`` chunks
    (each chunk stacked under the triangle so far: the design is never held whole)."""
    R = None
    for _, A, _ in chunks:
        A = dense(A)
        R = np.linalg.qr(A if R is None else np.vstack([R, A]), mode="r")
    return R


def rank(M):
    """The numerical rank of ``M`` (singular values above :data:`RANK_TOLERANCE` of the largest, or of 1)."""
    if M.size == 0:
        return 0
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.count_nonzero(s > RANK_TOLERANCE * max(1.0, float(s[0]))))


def select_rows(C, d, automatic, N, homogeneous=False):
    """The rows of ``C a = d`` to keep: ``(kept, dropped)``, indices in order.

    Every row with a false ``automatic`` flag (the user's) is kept; an
    automatic row is kept only where it raises ``rank(C N)``.  In a
    homogeneous system whose user rows fix no scale (all their ``d`` zero),
    the first automatic row with ``d != 0`` is the scale row: kept, outside
    the rank test (``N`` then holds the directions free on any data, which
    the scale is not).
    """
    C, d = np.asarray(C, dtype=float), np.asarray(d, dtype=float).reshape(len(C), -1)[:, 0]
    keep = [k for k, auto in enumerate(automatic) if not auto]
    scale = None
    if homogeneous and not np.any(d[keep] != 0):
        scale = next((k for k, auto in enumerate(automatic) if auto and d[k] != 0), None)
    full = N.shape[1]
    current = rank(C[keep] @ N)
    dropped = []
    for k in (k for k, auto in enumerate(automatic) if auto and k != scale):
        trial = current if current >= full else rank(C[keep + [k]] @ N)
        if trial > current:
            keep.append(k)
            current = trial
        else:
            dropped.append(k)
    if scale is not None:
        keep.append(scale)
    return sorted(keep), dropped


def van_der_corput(n):
    """The first ``n`` quantile levels of the candidate points: 1/2, 1/4, 3/4, 1/8, 5/8, ..."""
    out = []
    k = 1
    while len(out) < n:
        x, denom, j = 0.0, 1.0, k
        while j:
            denom *= 2.0
            x += (j % 2) / denom
            j //= 2
        out.append(x)
        k += 1
    return out


def data_points(values, n):
    """``n`` distinct data values at the quantile levels :func:`van_der_corput` (fewer if the data
    have fewer distinct values): points where every learned function is seen by the data."""
    distinct = np.unique(np.asarray(values, dtype=float))
    if distinct.size == 0:
        return []
    picked = dict.fromkeys(float(distinct[int(round(q * (distinct.size - 1)))])
                           for q in van_der_corput(n))
    return list(picked)


def range_points(lo, hi, n):
    """``n`` points of ``[lo, hi]`` at the levels :func:`van_der_corput` (a streamed fit knows the
    range of a function's arguments, not their quantiles)."""
    return list(dict.fromkeys(float(lo + q * (hi - lo)) for q in van_der_corput(n)))


@dataclass(frozen=True)
class Candidate:
    """One constraint the general Step 4 may add.

    ``function(points[0]) = 0`` (a level), ``function(points[1]) -
    function(points[0]) = 1`` (a homogeneous system's scale), or ``constant = 0``.
    """

    function: str = None
    points: tuple = ()
    constant: str = None

    @property
    def value(self):
        return 1.0 if len(self.points) == 2 else 0.0

    def relation(self, names):
        """The sympy relation, the points named ``names``."""
        if self.constant is not None:
            return sympy.Eq(sympy.Symbol(self.constant), 0)
        f = sympy.Function(self.function)
        at = [f(sympy.Symbol(n)) for n in names]
        return sympy.Eq(at[0], 0) if len(at) == 1 else sympy.Eq(at[1] - at[0], 1)


def _candidates(form, points, scale):
    """Level rows on the functions in turn (their points in order), the constants, the scale row."""
    out = []
    rounds = max((len(p) for p in points.values()), default=0)
    for k in range(rounds):
        out += [Candidate(name, (points[name][k],)) for name in form.functions if k < len(points[name])]
    out += [Candidate(constant=c) for c in form.spec.constants]
    if scale is not None and len(points.get(scale, ())) >= 3:
        low, high = sorted(points[scale][1:3])  # the quartiles
        out.append(Candidate(scale, (low, high)))
    return out


def _row(form, candidate):
    row = np.zeros(form.n_columns)
    if candidate.constant is not None:
        row[form.block("constants").start + form.spec.constants.index(candidate.constant)] = 1.0
        return row
    block = form.block(candidate.function)
    phi = block.basis.dense_design_matrix(np.array(candidate.points, dtype=float))
    row[block.columns] = phi[0] if len(phi) == 1 else phi[1] - phi[0]
    return row


def complete(form, C, d, N, points, homogeneous=False):
    """The candidates that fix what ``C a = d`` (``form.automatic`` flags) leaves free.

    Parameters
    ----------
    form : LinearForm
        With its bases attached.
    C, d : arrays
        Its constraint rows so far (the theorems' and the user's).
    N : array ``(p, k)``
        An orthonormal basis of the gauge: the directions free on these data
        and on the data with every input and output permuted on its own (a
        gauge is free on any data); in a homogeneous system, free on the
        permuted data (on exact data the solution itself is free on the data):
        :func:`free_rows` of the stacked triangles in memory,
        :func:`free_directions` of the summed normal matrices when streamed.
    points : dict
        Function name -> candidate points, in order (:func:`data_points`).
    homogeneous : bool
        Every equation reads ``... = 0``: the scale is free too.

    Returns
    -------
    list of Candidate
        Those kept, in order; each fixes one free direction.
    """
    C = np.asarray(C, dtype=float).reshape(-1, form.n_columns)
    d = np.asarray(d, dtype=float).reshape(len(C), -1)[:, 0] if len(C) else np.zeros(0)
    automatic = tuple(form.automatic)
    has_scale = bool(np.any(d != 0))
    if N.shape[1] == 0 and (has_scale or not homogeneous):
        return []
    scale = None
    if homogeneous and not has_scale and form.functions:
        implicit = [o.outer for o in form.outputs if o.outer is not None and o.outer in form.functions]
        scale = implicit[0] if implicit else form.functions[0]
    cands = _candidates(form, points, scale)
    if not cands:
        return []
    rows = np.array([_row(form, c) for c in cands])
    keep, _ = select_rows(np.vstack([C, rows]), np.concatenate([d, [c.value for c in cands]]),
                          automatic + (True,) * len(cands), N, homogeneous)
    return [cands[k - len(C)] for k in keep if k >= len(C)]
