"""Evaluate sympy expressions by walking their tree over a closed table of numpy operations.

Nothing is printed as source and nothing is compiled: :func:`plan` reads the
expression once into a flat list of steps (a numpy operation of
:data:`OPERATIONS`, the registers it reads, the register it writes), and the
resulting :class:`Plan` runs the steps on each call.  An argument is a
register bound by position, a number is a constant register, an applied
undefined function calls the caller's callable found by name in the mapping
the caller gave, and a ``Sum`` runs the plan of its body once per value of its
index (a register too).  No name in the expression -- a symbol, a ``Sum``'s
index, a function's name -- is ever looked up anywhere else, so no name can
reach Python's builtins, a module or a file.

>>> import numpy as np, sympy
>>> x, k = sympy.symbols("x k")
>>> p = plan((x,), sympy.Sum(x**k, (k, 0, 3)) + sympy.Max(x, 1), {})
>>> p(np.array([2.0]))
array([17.])
>>> p.cost, p.summed
(10, True)
"""

import functools
import operator

import numpy as np
import sympy
from sympy.core.function import AppliedUndef
from sympy.functions.elementary.piecewise import ExprCondPair

from ..errors import DataError
from .families import Member, member_name

__all__ = ["plan", "Plan", "OPERATIONS", "MAX_STEPS"]

#: Most steps one evaluation may run per point (a Sum counts its body once per term).
MAX_STEPS = 1_000_000


def _reduce(func):
    return lambda *values: functools.reduce(func, values)


def _piecewise(*values):
    """``Piecewise``: values and conditions alternate; the first true condition wins (else nan)."""
    shape = np.broadcast_shapes(*(np.shape(v) for v in values))
    values = [np.broadcast_to(v, shape) for v in values]
    return np.select(values[1::2], values[0::2], default=np.nan)


#: sympy class -> (numpy operation, number of arguments or None for any): the only operations run.
OPERATIONS = {
    sympy.Add: (_reduce(operator.add), None), sympy.Mul: (_reduce(operator.mul), None),
    sympy.Pow: (operator.pow, 2),
    sympy.exp: (np.exp, 1), sympy.log: (np.log, 1),
    sympy.sin: (np.sin, 1), sympy.cos: (np.cos, 1), sympy.tan: (np.tan, 1),
    sympy.cot: (lambda a: 1 / np.tan(a), 1), sympy.sec: (lambda a: 1 / np.cos(a), 1),
    sympy.csc: (lambda a: 1 / np.sin(a), 1),
    sympy.asin: (np.arcsin, 1), sympy.acos: (np.arccos, 1), sympy.atan: (np.arctan, 1),
    sympy.acot: (lambda a: np.arctan(1 / a), 1), sympy.atan2: (np.arctan2, 2),
    sympy.sinh: (np.sinh, 1), sympy.cosh: (np.cosh, 1), sympy.tanh: (np.tanh, 1),
    sympy.coth: (lambda a: 1 / np.tanh(a), 1), sympy.sech: (lambda a: 1 / np.cosh(a), 1),
    sympy.csch: (lambda a: 1 / np.sinh(a), 1),
    sympy.asinh: (np.arcsinh, 1), sympy.acosh: (np.arccosh, 1), sympy.atanh: (np.arctanh, 1),
    sympy.Abs: (np.abs, 1), sympy.sign: (np.sign, 1), sympy.floor: (np.floor, 1),
    sympy.ceiling: (np.ceil, 1), sympy.Heaviside: (lambda a, h0=0.5: np.heaviside(a, h0), None),
    sympy.Min: (_reduce(np.minimum), None), sympy.Max: (_reduce(np.maximum), None),
    sympy.Piecewise: (_piecewise, None),
    sympy.Equality: (np.equal, 2), sympy.Unequality: (np.not_equal, 2),
    sympy.StrictLessThan: (np.less, 2), sympy.LessThan: (np.less_equal, 2),
    sympy.StrictGreaterThan: (np.greater, 2), sympy.GreaterThan: (np.greater_equal, 2),
    sympy.And: (_reduce(np.logical_and), None), sympy.Or: (_reduce(np.logical_or), None),
    sympy.Not: (np.logical_not, 1),
}

# Atoms without a value as a float of their own (compared by identity: they are singletons).
# Constants are numpy scalars, so arithmetic on them follows numpy (inf, nan), never raises.
_SPECIAL = ((sympy.S.ImaginaryUnit, np.complex128(1j)), (sympy.S.Infinity, np.float64("inf")),
            (sympy.S.NegativeInfinity, np.float64("-inf")), (sympy.S.NaN, np.float64("nan")),
            (sympy.S.true, np.True_), (sympy.S.false, np.False_))


class Plan:
    """A flat list of steps that evaluates one expression; call it with the arguments' values.

    Attributes
    ----------
    cost : int
        Steps run per point (a Sum counts its body once per term).
    summed : bool
        Whether the expression has a Sum (its cost is not bounded by its size).
    """

    __slots__ = ("n_inputs", "registers", "steps", "result", "cost", "summed", "what", "names")

    def __init__(self, n_inputs, what="The expression"):
        self.n_inputs, self.registers, self.steps = n_inputs, [None] * n_inputs, []
        self.result, self.cost, self.summed, self.what = None, 0, False, what
        self.names = {}  # step -> the table operation's sympy name (steps of the caller's callables: none)

    def constant(self, value):
        self.registers.append(value)
        return len(self.registers) - 1

    def step(self, op, inputs, cost=1, name=None):
        if name is not None:
            self.names[len(self.steps)] = name
        self.registers.append(None)
        self.steps.append((op, tuple(inputs), len(self.registers) - 1, ()))
        self.cost += cost
        return len(self.registers) - 1

    def finish(self, result):
        """Set the result register; free each intermediate after the step that reads it last."""
        self.result = result
        last = {}
        for k, (_, inputs, _, _) in enumerate(self.steps):
            for i in inputs:
                if i >= self.n_inputs and self.registers[i] is None and i != result:
                    last[i] = k
        frees = {}
        for i, k in last.items():
            frees.setdefault(k, []).append(i)
        self.steps = [(op, inputs, out, tuple(frees.get(k, ()))) for k, (op, inputs, out, _) in enumerate(self.steps)]
        return self

    def __call__(self, *values):
        if len(values) != self.n_inputs:
            raise TypeError(f"the expression takes {self.n_inputs} arguments ({len(values)} given)")
        registers = self.registers.copy()
        registers[:self.n_inputs] = values
        done = 0
        try:
            for op, inputs, out, frees in self.steps:
                registers[out] = op(*[registers[i] for i in inputs])
                for i in frees:  # an intermediate array read for the last time: numpy reuses its memory
                    registers[i] = None
                done += 1
        except (TypeError, ValueError, ArithmeticError) as err:
            if done not in self.names:  # the caller's own callable: its error is the caller's
                raise
            raise DataError(f"{self.what} cannot apply {self.names[done]} to these values "
                            f"({type(err).__name__}: {str(err)[:120]}).") from None
        return registers[self.result]


class _Builder:
    """Reads one expression into a :class:`Plan`.

    ``slots`` maps each symbol to its input register, ``ranges`` each Sum index
    in scope to the values it takes; ``functions`` maps names to callables.
    """

    def __init__(self, slots, n_inputs, functions, what, ranges=None):
        self.slots, self.functions, self.what, self.ranges = slots, functions, what, ranges or {}
        self.plan = Plan(n_inputs, what)
        self.memo = {}

    def refuse(self, node, why):
        raise DataError(f"{self.what} {why}: {str(node)[:80]}.")

    def read(self, node):
        if node in self.memo:
            return self.memo[node]
        if node in self.slots:
            out = self.slots[node]
        elif node.is_Symbol:
            self.refuse(node, f"has the symbol {node} besides its arguments; give it a value first")
        elif node.is_Atom:
            out = self.plan.constant(self.number(node))
        else:
            out = self.apply(node)
        self.memo[node] = out
        return out

    def number(self, node):
        for special, value in _SPECIAL:
            if node is special:
                return value
        if not (node.is_Number or node.is_NumberSymbol) or node is sympy.S.ComplexInfinity:
            self.refuse(node, f"contains {type(node).__name__}, which funcnets does not evaluate numerically")
        try:
            return np.float64(float(node))
        except OverflowError:
            self.refuse(node, "has a number beyond double precision")

    def apply(self, node):
        cls = type(node)
        if isinstance(node, sympy.Sum):
            return self.sum(node)
        if isinstance(node, Member):
            return self.member(node)
        if isinstance(node, AppliedUndef):
            return self.plan.step(self.bound(node.func.__name__), [self.read(a) for a in node.args])
        if cls not in OPERATIONS:
            self.refuse(node, f"applies {cls.__name__}, which funcnets does not evaluate numerically")
        op, arity = OPERATIONS[cls]
        args = node.args
        if cls is sympy.Piecewise:
            if not all(isinstance(pair, ExprCondPair) for pair in args):
                self.refuse(node, "is a Piecewise whose arguments are not (expression, condition) pairs")
            args = [part for pair in args for part in pair.args]
        if arity is not None and len(args) != arity:
            self.refuse(node, f"applies {cls.__name__} to {len(args)} arguments instead of {arity}")
        return self.plan.step(op, [self.read(a) for a in args], name=cls.__name__)

    def sum(self, node):
        """A Sum: the plan of its body, with the index as one more input, run once per term."""
        body, limits = node.function, node.limits
        if len(limits) > 1:  # Sum(f, (i, ...), (j, ...)) is Sum(Sum(f, (i, ...)), (j, ...))
            body = sympy.Sum(body, *limits[:-1])
        index, low, high = limits[-1]
        if not (low.is_Integer and high.is_Integer):
            self.refuse(node, "sums between limits that are not integers")
        low, high = int(low), int(high)
        sign, values = 1, range(low, high + 1)
        if high < low - 1:  # sympy's (Karr's) convention: Sum(f, (k, a, b)) = -Sum(f, (k, b + 1, a - 1))
            sign, values = -1, range(high + 1, low)
        if len(values) > MAX_STEPS:
            self.refuse(node, f"is a sum of {len(values)} terms; funcnets evaluates at most {MAX_STEPS} "
                              f"steps per point. Write the sum in closed form")
        n = self.plan.n_inputs
        inner = _Builder({**self.slots, index: n}, n + 1, self.functions, self.what,
                         {**self.ranges, index: values})
        inner.plan.finish(inner.read(body))
        cost = max(len(values), 1) * (inner.plan.cost + 1)
        if cost > MAX_STEPS:
            self.refuse(node, f"would run {cost} steps per point (a sum of {len(values)} terms); "
                              f"funcnets evaluates at most {MAX_STEPS}. Write the sum in closed form")
        self.plan.summed = True
        terms = [np.float64(k) for k in values]
        return self.plan.step(functools.partial(_sum, inner.plan, terms, sign), range(n), cost)

    def member(self, node):
        """``f_k(x)``: the caller's function of that member, ``k`` a number or a Sum's index."""
        index, family = node.index, node.family
        inputs = [self.read(a) for a in node.arguments]
        if index.is_Integer:
            return self.plan.step(self.bound(member_name(family, int(index))), inputs)
        if index not in self.ranges:
            self.refuse(node, "applies a family member whose index is neither a number nor a Sum's index")
        table = {np.float64(k): self.bound(member_name(family, k)) for k in self.ranges[index]}
        return self.plan.step(functools.partial(_member, table), [self.slots[index], *inputs])

    def bound(self, name):
        if name not in self.functions:
            raise DataError(
                f"{self.what} calls the function {name!r}, which has no numeric value here. Give it "
                f"as a callable (functions={{{name!r}: ...}})."
            )
        return self.functions[name]


def _member(table, index, *args):
    return table[index](*args)


def _sum(body, terms, sign, *values):
    total = np.float64(0.0)
    for k in terms:
        total = total + body(*values, k)
    return -total if sign < 0 else total


def plan(args, expr, functions, what="The expression"):
    """The :class:`Plan` of ``expr`` in ``args`` (sympy symbols, bound by position).

    ``functions`` maps the names of the undefined functions ``expr`` applies
    to callables; the caller has checked that each is bound.  Raises a
    :class:`~funcnets.errors.DataError` naming what cannot be evaluated.
    """
    builder = _Builder({a: i for i, a in enumerate(args)}, len(args), functions, what)
    try:
        builder.plan.finish(builder.read(expr))
    except RecursionError:
        raise DataError(f"{what} is nested too deeply to evaluate: {str(expr)[:80]}.") from None
    if builder.plan.cost > MAX_STEPS:
        raise DataError(f"{what} would run {builder.plan.cost} steps per point; funcnets evaluates at "
                        f"most {MAX_STEPS}. Write its sums in closed form: {str(expr)[:80]}.")
    return builder.plan
