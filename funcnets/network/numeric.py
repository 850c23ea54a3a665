"""Numeric callables of sympy expressions, with no code generated from them.

:func:`lambdify` keeps the interface of ``sympy.lambdify`` but never prints an
expression as source: it walks the expression tree once into a plan of numpy
operations (:mod:`funcnets.network._plan`), from a closed table with one
entry per node type, and runs that plan on each call.  What the callable can
reach is exactly

- numpy's operations of :data:`funcnets.network._plan.OPERATIONS` (the
  elementary functions of :data:`funcnets.network.srepr.CLASSES`, arithmetic,
  relations, logic, ``Piecewise``, ``Min``/``Max``, and ``Sum`` over integer
  ranges);
- the callables of the undefined functions the expression applies, which the
  caller binds by name (``functions``: the user's own code, never looked up);
- its arguments, bound by position.

A name in the expression -- a symbol, a ``Sum``'s index, a function's name --
is never looked up in any namespace, so none can reach Python's builtins.
Every free symbol must be an argument.  An evaluation whose sums would run more
than :data:`MAX_WORK` element operations is refused before it starts.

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

import math

import numpy as np
import sympy
from sympy.core.function import AppliedUndef

from ..errors import DataError
from ._plan import OPERATIONS, plan
from .families import Member

__all__ = ["lambdify", "as_real", "NUMERIC_FUNCTIONS", "MAX_WORK"]

#: The sympy function classes that expressions may apply (numpy evaluates them).
NUMERIC_FUNCTIONS = frozenset({Member} | {cls for cls in OPERATIONS if isinstance(cls, sympy.FunctionClass)})
#: Most element operations (steps x points) one evaluation of an expression with sums may run.
MAX_WORK = 10**9


def lambdify(args, expr, functions=None, what="The expression"):
    """A numpy callable of ``expr`` in ``args`` that can reach nothing but numpy and ``functions``.

    Parameters
    ----------
    args : sequence of sympy.Symbol
        The arguments, in order.
    expr : sympy expression
    functions : mapping of str to callable, optional
        The numeric values of the undefined functions that ``expr`` applies
        (and of the members ``f_k`` of the families it sums over).
    what : str
        How messages name ``expr``.

    Raises
    ------
    DataError
        If ``expr`` applies a function that is neither bound nor elementary,
        has a free symbol that is not an argument, or sums more terms than
        funcnets evaluates; the callable raises it when its sums would run
        more than :data:`MAX_WORK` element operations on the points given.
    """
    try:
        expr = sympy.sympify(expr, strict=True)
    except sympy.SympifyError:
        raise DataError(f"{what} is not a sympy expression: {str(expr)[:80]}.") from None
    if not isinstance(expr, sympy.Expr) or expr.has(sympy.Lambda):
        raise DataError(f"{what} is a {type(expr).__name__}, not a scalar expression: {str(expr)[:80]}.")
    functions = functions or {}
    for app in sorted(expr.atoms(AppliedUndef), key=str):
        name = app.func.__name__
        if name not in functions:
            raise DataError(
                f"{what} calls the function {name!r}, which has no numeric value here. Give it "
                f"as a callable (functions={{{name!r}: ...}})."
            )
    for app in sorted(expr.atoms(sympy.Function), key=str):
        cls = type(app)
        if not isinstance(app, AppliedUndef) and cls not in NUMERIC_FUNCTIONS:
            raise DataError(
                f"{what} applies {cls.__name__}, which funcnets does not evaluate numerically. "
                f"Use the elementary functions ({', '.join(sorted(c.__name__ for c in NUMERIC_FUNCTIONS))})."
            )
    families = {m.args[0] for m in expr.atoms(Member)}  # f of f_k(x) names the callables f_0, f_1, ...
    free = expr.free_symbols - set(args) - families
    if free:
        raise DataError(
            f"{what} has the symbol(s) {', '.join(sorted(s.name for s in free))} besides its "
            f"arguments ({', '.join(str(a) for a in args)}). Give them values first."
        )
    steps = plan(tuple(args), expr, functions, what)
    if not steps.summed:
        return steps
    return lambda *values: steps(*_bounded(steps.cost, values, what, expr))


def _bounded(cost, values, what, expr):
    """``values``, after checking that ``cost`` steps on their points stay within :data:`MAX_WORK`."""
    points = math.prod(np.broadcast_shapes(*(np.shape(v) for v in values))) if values else 1
    if cost * points > MAX_WORK:
        raise DataError(
            f"{what} would run {cost} steps on each of {points} points ({cost * points:.2g} operations; "
            f"funcnets evaluates at most {MAX_WORK:.0e}). Evaluate fewer points at a time or write "
            f"its sums in closed form: {str(expr)[:80]}."
        )
    return values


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
