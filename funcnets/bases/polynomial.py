"""Monomial basis ``1, x, x**2, ..., x**degree``.

The plain monomials keep the learned coefficients interpretable (they *are*
the coefficients of the polynomial), which is what the paper's exactly
representable examples need: the associative operator
``F(x, y) = sqrt(x**2 + y**2)`` has generator ``f(x) = x**2``, one coefficient
of a cubic basis.

Examples
--------
>>> import numpy as np, sympy
>>> from funcnets.bases import Polynomial
>>> p = Polynomial(3)
>>> p.n_basis
4
>>> p.symbolic(sympy.Symbol("x"))
[1, x, x**2, x**3]
>>> p.design_matrix(np.array([2.0]))
array([[1., 2., 4., 8.]])
>>> Polynomial(2, constant=False).symbolic(sympy.Symbol("x"))
[x, x**2]
"""

import math

import numpy as np

from .._validation import MAX_BASIS, check_int
from ..errors import ParameterError
from .base import Basis

__all__ = ["Polynomial"]


class Polynomial(Basis):
    """Monomials up to ``degree``; ``constant=False`` drops the constant ``1``.

    Parameters
    ----------
    degree : int >= 0
        Highest power.
    constant : bool, default True
        Include the constant function.  Dropping it removes the additive gauge
        freedom of implicit models (``f`` and ``f + c`` fit equally well).
    domain : (a, b) or None
        Learned from training data if None; monomials do not need it except
        for :meth:`penalty` and numeric inversion.
    """

    family = "polynomial"

    def __init__(self, degree, constant=True, domain=None):
        self.degree = check_int(degree, "degree", "Polynomial", minimum=0, limit=MAX_BASIS)
        if not isinstance(constant, bool):
            raise ParameterError(
                f"The 'constant' parameter of Polynomial must be a bool. Got {constant!r} instead."
            )
        if not constant and self.degree == 0:
            raise ParameterError(
                "The 'degree' parameter of Polynomial must be an int >= 1 when constant=False. "
                "Got 0 instead."
            )
        self.constant = constant
        super().__init__(domain)

    @classmethod
    def example(cls):
        """A representative instance (used by the contract tests)."""
        return cls(3)

    @property
    def powers(self):
        """The exponents of the columns, in order."""
        return np.arange(0 if self.constant else 1, self.degree + 1)

    @property
    def n_basis(self):
        return self.degree + (1 if self.constant else 0)

    def symbolic(self, x_symbol):
        return [x_symbol**int(k) for k in self.powers]

    def _params(self):
        return {"degree": self.degree, "constant": self.constant}

    def _design(self, x):
        out = np.empty((x.size, self.degree + 1))
        out[:, 0] = 1.0
        for k in range(1, self.degree + 1):
            np.multiply(out[:, k - 1], x, out=out[:, k])
        return out if self.constant else out[:, 1:]

    def _derivative(self, x, order):
        full = np.zeros((x.size, self.degree + 1))
        if order <= self.degree:
            powers = self._design_full(x)
            for k in range(order, self.degree + 1):
                full[:, k] = math.perm(k, order) * powers[:, k - order]
        return full if self.constant else full[:, 1:]

    def _design_full(self, x):
        return Polynomial(self.degree)._design(x)
