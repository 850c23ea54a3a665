"""Trigonometric basis ``1, cos(w x'), sin(w x'), ..., cos(n w x'), sin(n w x')``.

``x' = x - a`` is measured from the left end of the domain ``(a, b)`` and
``w = 2 pi / period``; the period defaults to the domain length ``b - a``
(learned from the training values), so the functions are periodic on the
data's range.  Pass ``period=2*math.pi`` and ``domain=(0, 2*math.pi)`` for
Castillo's classic family ``1, cos x, sin x, ...``.

Examples
--------
>>> import numpy as np, sympy
>>> from funcnets.bases import Fourier
>>> f = Fourier(1, domain=(0.0, 1.0))
>>> f.n_basis
3
>>> f.symbolic(sympy.Symbol("x"))
[1, cos(2*pi*x), sin(2*pi*x)]
>>> np.round(f.design_matrix(np.array([0.25])), 12)
array([[1., 0., 1.]])
"""

import math

import numpy as np
import sympy

from .._validation import MAX_BASIS, check_int
from ..errors import ParameterError
from .base import Basis

__all__ = ["Fourier"]


class Fourier(Basis):
    """Constant plus ``n`` cosine/sine pairs; ``n_basis = 2 n + 1``.

    Parameters
    ----------
    n : int >= 0
        Number of harmonics.
    period : float > 0 or None
        Period of the first harmonic; None uses the domain length.
    domain : (a, b) or None
        Learned from training data if None.
    """

    family = "fourier"
    requires_domain = True

    def __init__(self, n, period=None, domain=None):
        self.n = check_int(n, "n", "Fourier", minimum=0, limit=MAX_BASIS)
        if period is not None:
            ok = isinstance(period, (int, float)) and not isinstance(period, bool)
            if not ok or not (math.isfinite(period) and period > 0):
                raise ParameterError(
                    f"The 'period' parameter of Fourier must be a float > 0 or None. "
                    f"Got {period!r} instead."
                )
            period = float(period)
        self.period = period
        super().__init__(domain)

    @classmethod
    def example(cls):
        """A representative instance (used by the contract tests)."""
        return cls(2)

    @property
    def n_basis(self):
        return 2 * self.n + 1

    def _omega_origin(self):
        lo, hi = self.domain
        period = self.period if self.period is not None else hi - lo
        return 2.0 * math.pi / period, lo

    def symbolic(self, x_symbol):
        self._require_domain()
        lo, hi = self.domain
        if self.period is None:
            period = sympy.nsimplify(hi - lo)
        else:
            period = sympy.nsimplify(self.period, [sympy.pi])
        arg = 2 * sympy.pi * (x_symbol - sympy.nsimplify(lo)) / period
        out = [sympy.Integer(1)]
        for k in range(1, self.n + 1):
            out += [sympy.cos(k * arg), sympy.sin(k * arg)]
        return out

    def _params(self):
        return {"n": self.n, "period": self.period}

    def _design(self, x):
        return self._derivative(x, 0)

    def _derivative(self, x, order):
        omega, lo = self._omega_origin()
        out = np.empty((x.size, self.n_basis))
        out[:, 0] = 1.0 if order == 0 else 0.0
        for k in range(1, self.n + 1):
            w = k * omega
            phase = w * (x - lo) + order * math.pi / 2.0
            scale = w**order
            out[:, 2 * k - 1] = scale * np.cos(phase)
            out[:, 2 * k] = scale * np.sin(phase)
        return out
