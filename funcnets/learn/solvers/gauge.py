"""Step 4 in the solver: keep a uniqueness constraint only where it fixes a free direction.

The uniqueness constraints of Step 4 (``f(x_0) = 0`` for an additive model,
``f(x_0) = 1`` for an associative one) fix the *gauge*: the directions of
coefficient space that the data leave free, the null space of the
unconstrained design ``A``.  The bases may fix some of them already (a basis
without constant term fixes the level of its function), and the user's own
constraints may fix the same freedom (``constraints=["g(0)"]`` for the Henon
map).  Adding a constraint that removes no free direction over-constrains
the fit: it then restricts what the data determine, and an exact fit turns
inexact.  :func:`gauge_rows` therefore keeps every user constraint and adds
the automatic ones one at a time, each only when it raises the rank of the
constraints restricted to the null space ``N`` of ``A`` (``rank(C N)``).

A homogeneous system (every right-hand side zero, as in ``f(x) + f(y) -
f(u) = 0``) has one more freedom, the scale, and trivial solutions (``c =
0``, or ``f`` constant where a level is free).  Two things differ there:

- the free directions are those of the design with the outputs *shuffled*
  (``null_system``): a gauge direction is free whatever the data, while on
  exact data the solution itself is a null direction too, and it must not
  count as gauge (it would let a level row through that the bases already
  fix; on inexact data it is not null, and a row fixing a level would then
  look redundant);
- the first automatic row with a nonzero right-hand side (``k(u_1) = a``)
  fixes the scale: it is always kept, and not counted in the rank test,
  unless the user's rows already fix a scale.  Without it the fit is zero;
  counting it would let it stand in for a level row and leave ``f``
  constant.

Where no theorem supplies a constraint, the linear form's general Step 4
(:mod:`funcnets.learn.form.step4`) adds the ones that fix what is left free;
the selection here and there is one function,
:func:`~funcnets.learn.form.step4.select_rows`.

Examples
--------
>>> import numpy as np
>>> from funcnets.learn.lstsq import MatrixSystem
>>> A = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 1.0], [1.0, 1.0, 2.0]])  # columns 0, 1 tied
>>> system = MatrixSystem(A, np.ones((3, 1)))
>>> C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
>>> kept, _, dropped = gauge_rows(system, C, np.zeros(3), (True, True, True))
>>> kept.tolist(), dropped
([[1.0, 0.0, 0.0]], [1, 2])
"""

import numpy as np

from .lstsq import normal_equations
from ..form.step4 import NULL_TOLERANCE, free_directions, select_rows

__all__ = ["gauge_rows", "free_directions", "NULL_TOLERANCE"]


def gauge_rows(system, C, d, automatic, weights=None, homogeneous=False, null_system=None):
    """The constraint rows to solve with: every user row, and the automatic rows that fix freedom.

    The selection is :func:`funcnets.learn.form.step4.select_rows` on the free
    directions of ``system``'s normal equations
    (:func:`~funcnets.learn.form.step4.free_directions`), the one the general
    Step 4 of the linear form uses to choose its constraints.

    Parameters
    ----------
    system : a row system (``chunks()``, ``n_columns``), see :mod:`funcnets.learn.lstsq`
    C, d : arrays ``(m, p)`` and ``(m,)``
        All constraints, in order.
    automatic : sequence of bool
        Which rows are automatic (Step 4's, the learner's own gauge).
    weights : array, optional
        Row weights of the least-squares problem.
    homogeneous : bool
        Every right-hand side is zero (the scale is free too).
    null_system : a row system, optional
        The system whose free directions are the gauge (default ``system``);
        for a homogeneous one, its design with the outputs shuffled.

    Returns
    -------
    C, d, dropped
        The rows kept, in their order, and the indices of the automatic rows left out.
    """
    C, d = np.asarray(C, dtype=float), np.asarray(d, dtype=float)
    if not any(automatic):
        return C, d, []
    G, _, _ = normal_equations(system if null_system is None else null_system, weights)
    keep, dropped = select_rows(C, d, automatic, free_directions(G), homogeneous)
    return C[keep], d[keep], dropped
