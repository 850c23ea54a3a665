"""Exponential basis ``exp(r_0 x), exp(r_1 x), ...`` for given rates.

A rate of 0 gives the constant function.  Exponentials are the natural
family for linear difference and differential equations (their solutions
are sums of exponentials).

Examples
--------
>>> import numpy as np, sympy
>>> from funcnets.bases import Exponential
>>> e = Exponential([0.0, 1.0, -2.0])
>>> e.symbolic(sympy.Symbol("x"))
[1, exp(x), exp(-2*x)]
>>> e.design_matrix(np.array([0.0]))
array([[1., 1., 1.]])
"""

import math

import numpy as np
import sympy

from ..errors import ParameterError
from .base import Basis

__all__ = ["Exponential"]


class Exponential(Basis):
    """``exp(rate * x)`` for each rate.

    Parameters
    ----------
    rates : sequence of float
        Distinct finite rates, one per basis function.
    domain : (a, b) or None
        Only needed for :meth:`penalty` and numeric inversion.
    """

    family = "exponential"

    def __init__(self, rates, domain=None):
        try:
            values = [float(r) for r in rates]
        except (TypeError, ValueError):
            raise ParameterError(
                f"The 'rates' parameter of Exponential must be a sequence of floats. "
                f"Got {rates!r} instead."
            ) from None
        if not values or not all(math.isfinite(r) for r in values) or len(set(values)) != len(values):
            raise ParameterError(
                "The 'rates' parameter of Exponential must be a non-empty sequence of distinct "
                f"finite floats. Got {rates!r} instead."
            )
        self.rates = tuple(values)
        super().__init__(domain)

    @classmethod
    def example(cls):
        """A representative instance (used by the contract tests)."""
        return cls([0.0, 0.5, -1.0])

    @property
    def n_basis(self):
        return len(self.rates)

    def symbolic(self, x_symbol):
        return [sympy.exp(sympy.nsimplify(r) * x_symbol) for r in self.rates]

    def _params(self):
        return {"rates": list(self.rates)}

    def _design(self, x):
        return np.exp(np.outer(x, self.rates))

    def _derivative(self, x, order):
        rates = np.asarray(self.rates)
        return np.exp(np.outer(x, rates)) * rates**order
