"""Linear equality constraints on a model's constants, given as numbers.

``fn.fit(..., constraints=...)`` takes Step 4 constraints as sympy equations
(``["f(0) - 1"]``).  Constraints with many terms or vector right-hand sides --
a surface that must interpolate a curve: ``sum_a B_a(s_i) P[a, b] = g_b`` for
every b, in x, y and z at once -- are better given as a matrix over the
constants: :class:`CoefficientConstraints`.  They are the network's
constraints all the same (they are rows ``C a = d`` of the learner's system)
and keep a tensor-product model on its structured solver.

Examples
--------
>>> import numpy as np
>>> import funcnets as fn
>>> from funcnets import bases
>>> net = fn.simplify(fn.models.tensor_product_surface(1, 1))      # 2 x 2 control points
>>> rng = np.random.default_rng(0)
>>> s, t = rng.random(50), rng.random(50)
>>> data = {"s": s, "t": t, "P": 1 + s + t}
>>> fix = CoefficientConstraints([[1.0]], [0.5], constants=["P_0_0"])       # P_0_0 = 0.5
>>> fitted = fn.fit(net, data, bases=bases.BSpline(2, degree=1, domain=(0, 1)), constraints=fix)
>>> round(float(fitted.coefficients("P")[0, 0]), 12)
0.5
"""

import numpy as np
import scipy.sparse as sp

from ...errors import DataError

__all__ = ["CoefficientConstraints"]


class CoefficientConstraints:
    """``matrix @ a = values`` over named constants ``a`` of a model.

    Parameters
    ----------
    matrix : array_like or sparse, shape (k, p)
    values : array_like, shape (k,) or (k, d)
        One column per output coordinate (``d`` for an ``(n, d)`` output), or
        one column for all.
    constants : sequence of str, optional
        The names of the ``p`` columns; by default the model's constants in
        their order (``ModelSpec.constants``).
    description : str, optional
        What the constraints say, for messages.
    """

    def __init__(self, matrix, values, constants=None, description="equality constraints"):
        M = sp.csr_array(matrix, dtype=float) if sp.issparse(matrix) else np.asarray(matrix, dtype=float)
        v = np.asarray(values, dtype=float)
        v = v[:, None] if v.ndim == 1 else v
        if M.ndim != 2 or v.ndim != 2 or v.shape[0] != M.shape[0]:
            raise DataError(
                f"CoefficientConstraints needs a (k, p) matrix and (k,) or (k, d) values. "
                f"Got shapes {M.shape} and {np.shape(values)}.")
        dense = M.toarray() if sp.issparse(M) else M
        if not (np.all(np.isfinite(dense)) and np.all(np.isfinite(v))):
            raise DataError("CoefficientConstraints contain non-finite numbers.")
        if constants is not None:
            constants = [str(c) for c in constants]
            if len(constants) != M.shape[1]:
                raise DataError(f"CoefficientConstraints: {len(constants)} constant names for "
                                f"{M.shape[1]} matrix columns.")
        self.matrix, self.values, self.constants, self.description = dense, v, constants, description

    def __len__(self):
        return self.matrix.shape[0]

    def over(self, names, n_outputs):
        """``(C, d)``: the matrix over the constants ``names`` (in that order) and ``(k, n_outputs)`` values."""
        names = list(names)
        C = np.zeros((len(self), len(names)))
        if self.constants is None:
            if self.matrix.shape[1] != len(names):
                raise DataError(
                    f"The {self.description} have {self.matrix.shape[1]} columns; the model has "
                    f"{len(names)} constants. Pass constants=[...] to name the columns.")
            C[:] = self.matrix
        else:
            position = {n: k for k, n in enumerate(names)}
            unknown = [c for c in self.constants if c not in position]
            if unknown:
                raise DataError(f"The {self.description} name constants the model does not have: "
                                f"{unknown[:5]}. Its constants are {names[:5]}{' ...' if len(names) > 5 else ''}.")
            for col, name in enumerate(self.constants):
                C[:, position[name]] += self.matrix[:, col]
        d = self.values
        if d.shape[1] == 1 and n_outputs > 1:
            d = np.repeat(d, n_outputs, axis=1)
        elif d.shape[1] != n_outputs:
            raise DataError(f"The {self.description} have {d.shape[1]} value columns; the output has "
                            f"{n_outputs} coordinates.")
        return C, d
