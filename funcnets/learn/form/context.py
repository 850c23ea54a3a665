"""The numeric values of a linear form's data expressions, for one chunk of samples.

:class:`Context` evaluates what a :class:`~funcnets.learn.linear_form.LinearForm`
multiplies its columns by (data, products and powers of data, given
functions): arithmetic without compiling where it can, else through
:func:`funcnets.network.numeric.lambdify`, with a cache per chunk.
"""

import numpy as np
import sympy
from sympy.core.function import AppliedUndef

from ...errors import DataError

__all__ = ["Context"]


def _n_samples(data, spec, outputs=True):
    names = list(spec.inputs) + (list(spec.outputs) if outputs else [])
    lengths = {n: len(data[n]) for n in names if n in data}
    if not lengths:
        raise DataError(f"The data for '{spec.name}' hold none of its inputs {list(spec.inputs)}.")
    return next(iter(lengths.values()))


class Context:
    """Numeric values of data expressions for one chunk of samples (with caches)."""

    def __init__(self, form, data, n=None):
        self.form, self.data = form, data
        self.n = n if n is not None else _n_samples(data, form.spec)
        self.cache = {}

    def value(self, expr):
        """Scalar float or ``(n,)`` array."""
        if expr is None:
            return None
        if expr.is_number:
            return float(expr)
        if isinstance(expr, sympy.Symbol):
            return self._data(expr.name)
        if expr in self.cache:
            return self.cache[expr]
        value = self._arithmetic(expr)
        self.cache[expr] = value
        return value

    def _arithmetic(self, expr):
        """Products, sums and powers of data and given functions, without compiling."""
        if isinstance(expr, AppliedUndef) and expr.func.__name__ in self.form.spec.given:
            return self._given(expr)
        if isinstance(expr, (sympy.Mul, sympy.Add)):
            parts = [self.value(a) for a in expr.args]
            out = parts[0]
            for part in parts[1:]:
                out = out * part if isinstance(expr, sympy.Mul) else out + part
            return out
        if isinstance(expr, sympy.Pow):
            return self.value(expr.base) ** self.value(expr.exp)
        return self._compiled(expr)

    def _compiled(self, expr):
        apps = sorted((a for a in expr.atoms(AppliedUndef) if a.func.__name__ in self.form.spec.given), key=str)
        dummies = [sympy.Dummy() for _ in apps]
        body = expr.xreplace(dict(zip(apps, dummies)))
        symbols = sorted(body.free_symbols - set(dummies), key=lambda s: s.name)
        func = self.form._lambdify(tuple(symbols) + tuple(dummies), body)
        args = [self._data(s.name) for s in symbols] + [self._given(a) for a in apps]
        return func(*args)

    def vector(self, expr):
        value = self.value(expr)
        return np.broadcast_to(np.asarray(value, dtype=float), (self.n,))

    def _data(self, name):
        if name not in self.data:
            raise DataError(
                f"The data for '{self.form.spec.name}' have no entry '{name}'. Give arrays for "
                f"the inputs {list(self.form.spec.inputs)} and outputs {list(self.form.spec.outputs)}."
            )
        value = np.asarray(self.data[name], dtype=float)
        if value.ndim != 1:
            raise DataError(
                f"The data entry '{name}' is used as a scalar variable and must be 1-D. Got shape "
                f"{value.shape} instead (only explicit outputs may be (n, d))."
            )
        return value

    def _given(self, app):
        name = app.func.__name__
        key = self.form.spec.given_key(name)
        cache_key = ("given", key, app.args[0])
        if cache_key not in self.cache:
            self.cache[cache_key] = self.form.given_bases[key].dense_design_matrix(self.vector(app.args[0]))
        family, index = self.form.spec.given[name]
        return self.cache[cache_key][:, index if family is not None else 0]
