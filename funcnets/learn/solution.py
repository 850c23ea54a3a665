"""What every solver of the learner returns, and the one set of tolerances they work to.

A leaf module (it imports nothing of funcnets), so that the linear form
(:mod:`funcnets.learn.form`), the tensor-block solver (:mod:`funcnets.learn.tensor`) and
the general solvers (:mod:`funcnets.learn.solvers`) share them without importing one
another: :class:`Solution`, the condition limits, :data:`CHUNK_ROWS`, the coefficient
key :data:`CONSTANTS` of a model's constants and :func:`found_once`, the one cache of
what a spec's or a form's structure is.  :mod:`funcnets.learn.solvers.lstsq` exports
them too (their documented home before).

>>> from funcnets.learn.solution import MAX_CONDITION, NORMAL_LIMIT
>>> NORMAL_LIMIT < MAX_CONDITION
True
"""

from dataclasses import dataclass

import numpy as np

__all__ = ["Solution", "found_once", "CONSTANTS", "CHUNK_ROWS", "QR_LIMIT", "NORMAL_LIMIT",
           "QR_FALLBACK_LIMIT", "REFINE_ABOVE", "MAX_CONDITION"]

#: Name of the block that holds the unknown constants.
CONSTANTS = "constants"

#: Rows the in-memory learner assembles, multiplies or predicts at once (its temporary matrices
#: hold this many rows).  The streamed fit reads its own, larger chunks
#: (:data:`funcnets.learn.chunked.CHUNK_ROWS`).
CHUNK_ROWS = 65536

#: Largest number of design-matrix entries solved by dense QR.
QR_LIMIT = 4_000_000
#: Above this condition number of A Z the normal equations are not trusted (QR fallback).
NORMAL_LIMIT = 1e6
#: Largest design matrix (entries) assembled densely for the QR fallback of the normal equations.
QR_FALLBACK_LIMIT = 100_000_000
#: Above this condition number the Cholesky solution gets one refinement step.
REFINE_ABOVE = 1e2
#: Default largest acceptable condition number of A Z.
MAX_CONDITION = 1e12


def found_once(owner, key, find):
    """``find(owner)``, computed once per ``owner`` and kept in its ``__dict__`` under ``key``.

    For the structure of a :class:`~funcnets.learn.spec.ModelSpec` or a
    :class:`~funcnets.learn.linear_form.LinearForm` (a tensor block, a homogeneous
    form, the projected constants): it does not change once they are built, and
    ``fn.fit`` asks for it on every call.  None is kept as found.

    >>> class Spec: pass
    >>> spec, calls = Spec(), []
    >>> [found_once(spec, "_n", lambda s: calls.append(1)) for _ in range(2)], len(calls)
    ([None, None], 1)
    """
    cache = owner.__dict__
    if key not in cache:
        cache[key] = find(owner)
    return cache[key]


@dataclass
class Solution:
    """A solved linear learning problem.

    Attributes
    ----------
    coefficients : ndarray, shape (p, d)
        One column per right-hand side.
    rank : int
        Numerical rank of the reduced matrix ``A Z``.
    condition : float
        Its 2-norm condition number.
    n_free : int
        Number of free coefficients (columns of ``A Z``).
    n_constraints : int
        Rank of the constraint matrix.
    method : str
        ``"qr"``, ``"cholesky"``, ``"cholesky+refined"``, ``"penalized-cholesky"``,
        ``"tensor-..."`` or ``"highs-..."``.
    rss : ndarray, shape (d,)
        Weighted residual sum of squares of each column.
    n_rows : int
        Number of equations (samples times outputs).
    penalty : float or None
        Smoothing weight used.
    gcv : float or None
        Generalized cross-validation score at that weight
        (:func:`funcnets.learn.smoothing.gcv_score`); ``None`` where it is not
        defined (``n - edf <= 0.5``: the fit interpolates).
    edf : float or None
        Effective degrees of freedom (trace of the hat matrix).
    objective : ndarray or None
        LP objective per column (max or sum of absolute residuals).
    errors : dict or None
        Errors at the data, where the solver already summarized its residual
        (the tensor grid path), else None.
    curve : dict or None
        The GCV curve searched (``weights``, ``scores``) when the weight was
        chosen by GCV on the tensor path.
    roughness : str or None
        The thin-plate energy of a tensor block's penalty
        (:mod:`funcnets.learn.roughness`), the chosen one for ``"auto"``.
    roughness_gcv : dict or None
        ``{energy: GCV score}`` of the candidates ``"auto"`` chose among.
    gcv_weight : float or None
        GCV's own weight, where it left the system too ill-conditioned and the
        ``penalty`` used is the first larger searched weight that solves.
    """

    coefficients: np.ndarray
    rank: int
    condition: float
    n_free: int
    n_constraints: int
    method: str
    rss: np.ndarray
    n_rows: int
    penalty: float | None = None
    gcv: float | None = None
    edf: float | None = None
    objective: np.ndarray | None = None
    errors: dict | None = None
    curve: dict | None = None
    roughness: str | None = None
    roughness_gcv: dict | None = None
    gcv_weight: float | None = None
