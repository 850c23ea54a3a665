"""Numeric callables of sympy expressions, through an explicit namespace.

``sympy.lambdify`` prints an expression as Python source and runs it in a
namespace that falls back on Python's builtins: an undefined function named
``exec`` or ``open`` would call the builtin, and a free symbol is looked up by
name.  :func:`lambdify` closes every such door before compiling:

- each applied undefined function must be bound by the caller (``functions``,
  name -> callable: the user's own code, bound by name, never looked up);
- every other function must be one of the elementary functions of
  :data:`funcnets.network.srepr.CLASSES`, which numpy evaluates;
- every free symbol must be an argument;
- the generated code runs with no builtins.

Examples
--------
>>> import numpy as np, sympy
>>> x = sympy.Symbol("x")
>>> f = lambdify((x,), sympy.sin(x) + sympy.Function("g")(x), {"g": np.square})
>>> float(np.round(f(np.array([2.0]))[0], 6))
4.909297
>>> lambdify((x,), sympy.Function("exec")(x))
Traceback (most recent call last):
...
funcnets.errors.DataError: The expression calls the function 'exec', which has no numeric value here. Give it as a callable (functions={'exec': ...}).
"""

import numpy as np
import sympy
from sympy.core.function import AppliedUndef

from ..errors import DataError
from .srepr import CLASSES

__all__ = ["lambdify", "as_real", "NUMERIC_FUNCTIONS"]

#: The sympy function classes that compiled expressions may apply (numpy evaluates them).
NUMERIC_FUNCTIONS = frozenset(cls for cls in CLASSES.values()
                              if isinstance(cls, sympy.FunctionClass) and cls is not sympy.Function)


def lambdify(args, expr, functions=None, what="The expression"):
    """A numpy callable of ``expr`` in ``args`` that can reach nothing but numpy and ``functions``.

    Parameters
    ----------
    args : sequence of sympy.Symbol
        The arguments, in order.
    expr : sympy expression
    functions : mapping of str to callable, optional
        The numeric values of the undefined functions that ``expr`` applies.
    what : str
        How messages name ``expr``.

    Raises
    ------
    DataError
        If ``expr`` applies a function that is neither bound nor elementary, or
        has a free symbol that is not an argument.
    """
    expr = sympy.sympify(expr)
    if not isinstance(expr, sympy.Expr) or expr.has(sympy.Lambda):
        raise DataError(f"{what} is a {type(expr).__name__}, not a scalar expression: {str(expr)[:80]}.")
    functions = functions or {}
    namespace = {"__builtins__": {}}
    renames = {}
    for app in sorted(expr.atoms(AppliedUndef), key=str):
        name = app.func.__name__
        if name not in functions:
            raise DataError(
                f"{what} calls the function {name!r}, which has no numeric value here. Give it "
                f"as a callable (functions={{{name!r}: ...}})."
            )
        if name not in renames:
            renames[name] = sympy.Function(f"_fn{len(renames)}")
            namespace[renames[name].__name__] = functions[name]
    if renames:
        expr = expr.replace(lambda e: isinstance(e, AppliedUndef), lambda e: renames[e.func.__name__](*e.args))
    for app in sorted(expr.atoms(sympy.Function), key=str):
        cls = type(app)
        if not isinstance(app, AppliedUndef) and cls not in NUMERIC_FUNCTIONS:
            raise DataError(
                f"{what} applies {cls.__name__}, which funcnets does not evaluate numerically. "
                f"Use the elementary functions ({', '.join(sorted(c.__name__ for c in NUMERIC_FUNCTIONS))})."
            )
    free = expr.free_symbols - set(args)
    if free:
        raise DataError(
            f"{what} has the symbol(s) {', '.join(sorted(s.name for s in free))} besides its "
            f"arguments ({', '.join(str(a) for a in args)}). Give them values first."
        )
    try:
        return sympy.lambdify(tuple(args), expr, modules=[namespace, "numpy"], dummify=True)
    except Exception as err:  # the printer refused a value (zoo, ...): nothing was run
        raise DataError(f"{what} cannot be evaluated numerically ({type(err).__name__}: {err}): "
                        f"{str(expr)[:80]}.") from None


def as_real(value, what):
    """``value`` as a float array, or a DataError saying that ``what`` gave complex or non-numbers.

    >>> as_real(np.array([1 + 0j, 2]), "f")
    array([1., 2.])
    """
    value = np.asarray(value)
    if np.iscomplexobj(value):
        if np.any(value.imag != 0):
            raise DataError(
                f"{what} gives complex values on these data (e.g. a negative number to a "
                f"fractional power). Keep the inputs in its real domain."
            )
        value = value.real
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise DataError(f"{what} gives non-numeric values ({err}).") from None
