"""A basis of user-given sympy expressions of one variable.

Examples
--------
>>> import numpy as np, sympy
>>> from funcnets.bases import Custom
>>> c = Custom(["1", "log(x)", "x*log(x)"])
>>> c.n_basis
3
>>> c.symbolic(sympy.Symbol("t"))
[1, log(t), t*log(t)]
>>> np.round(c.design_matrix(np.array([np.e])), 6)
array([[1.      , 1.      , 2.718282]])
"""

import numpy as np
import sympy

from ..errors import ParameterError
from ..network.formula import as_sympy
from ..network.numeric import as_real, lambdify
from .base import Basis
from ..errors import FileFormatError
from ..network.srepr import parse_srepr

__all__ = ["Custom"]


class Custom(Basis):
    """Basis functions given as sympy expressions (or strings) in one symbol.

    Parameters
    ----------
    exprs : sequence of sympy expressions or str
        The basis functions.  Expressions without free symbols are constants.
    symbol : str or sympy.Symbol or None
        The variable; inferred when the expressions have one free symbol
        between them.
    domain : (a, b) or None
        Only needed for :meth:`penalty` and numeric inversion.
    """

    family = "custom"

    def __init__(self, exprs, symbol=None, domain=None):
        if isinstance(exprs, (str, sympy.Basic)) or not hasattr(exprs, "__iter__"):
            raise ParameterError(
                "The 'exprs' parameter of Custom must be a sequence of sympy expressions or "
                f"strings. Got {exprs!r} instead."
            )
        try:
            parsed = [as_sympy(e) for e in exprs]
        except (sympy.SympifyError, TypeError, ValueError) as err:
            raise ParameterError(
                f"The 'exprs' parameter of Custom must hold sympy expressions. Got {exprs!r} "
                f"instead ({err})."
            ) from None
        if not parsed:
            raise ParameterError("The 'exprs' parameter of Custom must not be empty. Got [] instead.")
        for e in parsed:
            if not isinstance(e, sympy.Expr) or isinstance(e, sympy.Tuple):
                raise ParameterError(
                    "The 'exprs' parameter of Custom must hold scalar expressions. Got "
                    f"{type(e).__name__} {str(e)[:60]!r} instead."
                )
        free = set().union(*(e.free_symbols for e in parsed))
        if symbol is None:
            if len(free) > 1:
                names = ", ".join(sorted(str(s) for s in free))
                raise ParameterError(
                    "The 'symbol' parameter of Custom must name the variable when the "
                    f"expressions use several symbols ({names}). Got None instead."
                )
            symbol = next(iter(free)) if free else sympy.Symbol("x")
        symbol = sympy.Symbol(str(symbol))
        if not free <= {symbol}:
            extra = ", ".join(sorted(str(s) for s in free - {symbol}))
            raise ParameterError(
                f"The 'exprs' parameter of Custom must depend on {symbol} only. "
                f"Got expressions that also use {extra} instead."
            )
        self.exprs = tuple(parsed)
        self.symbol = symbol
        self._functions = {}
        super().__init__(domain)

    @classmethod
    def example(cls):
        """A representative instance (used by the contract tests)."""
        return cls(["1", "x", "sin(x)", "x*exp(x)"])

    @property
    def n_basis(self):
        return len(self.exprs)

    def symbolic(self, x_symbol):
        return [e.subs(self.symbol, x_symbol) for e in self.exprs]

    def _params(self):
        return {"exprs": [sympy.srepr(e) for e in self.exprs], "symbol": str(self.symbol)}

    @classmethod
    def _from_dict(cls, data):
        """Rebuild from :meth:`to_dict` output without evaluating code from the file."""
        exprs = data.get("exprs")
        if not isinstance(exprs, list) or not all(isinstance(e, str) for e in exprs):
            raise FileFormatError("The custom basis entry 'exprs' must be a list of sympy srepr strings.")
        symbol = data.get("symbol")
        if symbol is not None and not isinstance(symbol, str):
            raise FileFormatError("The custom basis entry 'symbol' must be a name (a str).")
        try:
            parsed = [parse_srepr(e, symbols=None if symbol is None else (symbol,)) for e in exprs]
        except ValueError as err:
            raise FileFormatError(f"The custom basis entry 'exprs' is refused: {err}.") from None
        try:
            return cls(parsed, None if symbol is None else sympy.Symbol(symbol), data.get("domain"))
        except ParameterError as err:
            raise FileFormatError(f"The custom basis entry is invalid: {err}") from None

    def _design(self, x):
        return self._derivative(x, 0)

    def _derivative(self, x, order):
        if order not in self._functions:
            exprs = [sympy.diff(e, self.symbol, order) if order else e for e in self.exprs]
            self._functions[order] = [lambdify((self.symbol,), e, what=f"The custom basis function {e}")
                                      for e in exprs]
        out = np.empty((x.size, self.n_basis))
        for j, func in enumerate(self._functions[order]):
            out[:, j] = np.broadcast_to(as_real(func(x), f"The custom basis function {self.exprs[j]}"), x.shape)
        return out

    def __deepcopy__(self, memo):
        new = Custom(self.exprs, self.symbol, self.domain)
        new._functions = self._functions
        return new
