"""Read ``sympy.srepr`` text back safely: nothing in a file runs, nothing computes for long.

``sympy.parse_expr`` evaluates its input with Python's ``eval``, so an edited
network file could run code on loading.  :func:`parse_srepr` reads only the
shape ``srepr`` writes -- nested calls of an explicit list of sympy classes
(:data:`CLASSES`) on literals -- and checks what the expression may contain:

- numbers are bounded before anything is built (:data:`MAX_DIGITS` digits,
  :data:`MAX_EXPONENT` for the exponent of a power, also through the factors
  of a product, :data:`MAX_PRECISION` bits and a decimal exponent of at most
  :data:`MAX_FLOAT_EXPONENT` for a float), so no file can make sympy compute
  for long (a power tower such as
  ``Pow(Integer(7), Pow(Integer(10), Integer(100000000)))`` is refused);
- the work of sympy's constructors is bounded before each call: at most
  :data:`MAX_ARGS` arguments to a node (:data:`MAX_MINMAX_ARGS` to ``Min`` and
  ``Max``, which compare theirs pairwise), counted after sympy flattens nested
  nodes of the same kind, and at most :data:`MAX_BUILD_COST` for the whole text;
- what was *built* is walked once more (sympy rewrites while it builds: a power
  of a product comes back as a product of powers, nested sums merge): every
  number (digits, exponents, finite floats; ``nan`` and ``zoo`` are refused),
  the arguments of every node, the depth (:data:`MAX_DEPTH`), the node count
  (:data:`MAX_NODES`) and the product of nested summation ranges
  (:data:`MAX_TERMS`);
- applied undefined functions (``Function('f')(x)``) must be among the names
  the caller allows (the network's own functions, or none at all);
- free symbols must be among the names the caller allows (the declared
  arguments, inputs and constants).

Whatever is refused raises :class:`ValueError` naming the offending class,
function or symbol; the readers of network and model files turn it into a
:class:`~funcnets.errors.FileFormatError` naming the field.

>>> import sympy
>>> x = sympy.Symbol("x")
>>> parse_srepr(sympy.srepr(sympy.sin(x)**2 + sympy.pi / 3)) == sympy.sin(x)**2 + sympy.pi / 3
True
>>> parse_srepr("__import__('os').getpid()")
Traceback (most recent call last):
...
ValueError: unexpected Attribute in a sympy expression
>>> parse_srepr("Function('exec')(Symbol('x'))", functions=("f",))
Traceback (most recent call last):
...
ValueError: the function 'exec' is not one of the functions allowed here (f)
"""

import ast
import importlib
import math
import re

import sympy
from sympy.core.function import AppliedUndef

from .families import Member

__all__ = ["parse_srepr", "read_tree", "build", "check_names", "check_built", "Budget", "CLASSES", "MAX_DIGITS",
           "MAX_EXPONENT", "MAX_PRECISION", "MAX_FLOAT_EXPONENT", "MAX_LENGTH", "MAX_TERMS", "MAX_ARGS",
           "MAX_MINMAX_ARGS", "MAX_BUILD_COST", "MAX_DEPTH", "MAX_NODES"]

#: Largest number of decimal digits of an integer, numerator or denominator.
MAX_DIGITS = 400
#: Largest magnitude of a numeric exponent (``x**e``).
MAX_EXPONENT = 1000
#: Largest binary precision of a ``Float`` (53 is double precision).
MAX_PRECISION = 1024
#: Largest magnitude of the decimal exponent of a ``Float`` (a double reaches 1e308).
MAX_FLOAT_EXPONENT = 308
#: Longest srepr text read (characters).
MAX_LENGTH = 2_000_000
#: Most arguments of one node (after sympy flattens nested Add, Mul, And, Or, ...).
MAX_ARGS = 10_000
#: Most arguments of one Min or Max (sympy compares them pairwise: quadratic, and slow per pair).
MAX_MINMAX_ARGS = 8
#: Most construction work for one text: an argument counts 1, a Piecewise pair 20, an And/Or
#: argument 10, a Min or Max of n arguments 100 n^2 (about 10 microseconds of sympy each).
MAX_BUILD_COST = 50_000
#: Deepest nesting of a built expression.
MAX_DEPTH = 250
#: Most nodes of a built expression (counted as a tree: shared subexpressions count each time).
MAX_NODES = 200_000

_MAX_BITS = int(MAX_DIGITS * 3.3219280948873626) + 1
_MAX_STRING = 1000

# What the library itself writes (sympy.srepr of concrete forms, weights, Custom
# bases, model expressions, constraints and solutions), and the elementary
# functions a user may give a concrete form: every other name is refused.
_CORE = ("Add", "Mul", "Pow", "Symbol", "Dummy", "Integer", "Rational", "Float", "Tuple",
         "Lambda", "Function")
# Families at family level (funcnets.network.families): Sum over an index, P[i, j], f_i(x).
_INDEXED = ("Sum", "Indexed", "IndexedBase")
_LOGIC = ("Equality", "Unequality", "StrictLessThan", "LessThan", "StrictGreaterThan",
          "GreaterThan", "And", "Or", "Not", "Piecewise", "ExprCondPair")
_ELEMENTARY = ("exp", "log", "sin", "cos", "tan", "cot", "sec", "csc", "asin", "acos", "atan",
               "acot", "atan2", "sinh", "cosh", "tanh", "coth", "sech", "csch", "asinh", "acosh",
               "atanh", "Abs", "sign", "Min", "Max", "floor", "ceiling", "Heaviside")
#: Name -> sympy class: the only callables a file may name.
CLASSES = {name: getattr(sympy, name) for name in _CORE + _INDEXED + _LOGIC + _ELEMENTARY
           if name != "ExprCondPair"}
CLASSES["ExprCondPair"] = sympy.functions.elementary.piecewise.ExprCondPair
CLASSES["Member"] = Member
#: Largest number of terms a Sum read from a file may stand for (nested sums: the product).
MAX_TERMS = 10**7
# Construction cost of one argument of these classes (see MAX_BUILD_COST); Min and Max are quadratic.
_WEIGHTS = {"Piecewise": 20, "And": 10, "Or": 10}
_MINMAX = ("Min", "Max")
_FLOAT_TEXT = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
# Singletons written as bare names (srepr(pi) is 'pi').
_NAMES = {"pi": sympy.pi, "E": sympy.E, "I": sympy.I, "oo": sympy.oo, "zoo": sympy.zoo,
          "nan": sympy.nan, "true": sympy.true, "false": sympy.false,
          "EulerGamma": sympy.EulerGamma, "GoldenRatio": sympy.GoldenRatio}
# The assumption keywords sympy knows (Symbol('x', positive=True)); sympy itself
# accepts any keyword, so unknown ones are refused here.
_ASSUMPTIONS = frozenset(getattr(importlib.import_module("sympy.core.assumptions"), "_assume_defined", ())
                         ) | {"commutative", "complex", "real", "extended_real", "integer", "rational",
                              "positive", "negative", "nonnegative", "nonpositive", "nonzero", "zero",
                              "finite", "infinite", "even", "odd", "prime", "composite", "imaginary"}


def _bits(value):
    if isinstance(value, sympy.Rational):
        return max(int(value.p).bit_length(), int(value.q).bit_length())
    return 0


def _check_literal(value):
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > _MAX_BITS:
        raise ValueError(f"an integer of more than {MAX_DIGITS} digits")
    if isinstance(value, float):
        raise ValueError("a bare float (srepr writes Float('digits', precision=bits))")
    if isinstance(value, str) and len(value) > _MAX_STRING:
        raise ValueError(f"a string of more than {_MAX_STRING} characters")
    return value


def _check_power(base, exponent):
    if not exponent.is_number:
        return
    if isinstance(base, sympy.Mul) and exponent.is_Rational:  # sympy distributes it over the factors
        for factor in base.args:
            _check_power(factor, exponent)
        return
    if isinstance(base, sympy.Pow) and exponent.is_Rational and base.exp.is_Rational:
        _check_power(base.base, base.exp * exponent)  # (x**a)**b may combine into x**(a*b)
    if exponent.is_Rational:
        too_big = max(abs(int(exponent.p)), int(exponent.q)) > MAX_EXPONENT
    else:
        too_big = not bool(abs(exponent) <= MAX_EXPONENT)
    if too_big:
        raise ValueError(f"a power with an exponent beyond {MAX_EXPONENT}")
    if base.is_Rational and exponent.is_Rational and _bits(base) * abs(int(exponent.p)) > _MAX_BITS:
        raise ValueError(f"a power whose value has more than {MAX_DIGITS} digits")


def _check_call(name, args, kwargs):
    """Refuse, before building it, a call that could compute for long."""
    if name == "Float":
        precision = kwargs.get("precision", 53)
        if not isinstance(precision, int) or isinstance(precision, bool) or not 1 <= precision <= MAX_PRECISION:
            raise ValueError(f"Float precision {precision!r} is not an int in [1, {MAX_PRECISION}]")
        if set(kwargs) - {"precision"} or len(args) != 1 or not isinstance(args[0], str):
            raise ValueError("Float must read Float('digits', precision=bits)")
        _check_float_text(args[0])
        return
    if name in ("Integer", "Rational"):
        if kwargs or not 1 <= len(args) <= 2 or not all(isinstance(a, int) and not isinstance(a, bool)
                                                         for a in args):
            raise ValueError(f"{name} must read {name}(int) or Rational(int, int)")
        return
    if name in ("Symbol", "Dummy", "Function"):
        if not args or not isinstance(args[0], str) or len(args) != 1:
            raise ValueError(f"{name} must read {name}('name', ...)")
        extra = set(kwargs) - _ASSUMPTIONS - ({"dummy_index"} if name == "Dummy" else set())
        if extra:
            raise ValueError(f"{name} has unknown keyword(s) {sorted(extra)}")
        if not all(isinstance(v, bool) or (k == "dummy_index" and isinstance(v, int))
                   for k, v in kwargs.items()):
            raise ValueError(f"the assumptions of {name} must be True or False")
        return
    if kwargs:
        raise ValueError(f"{name} takes no keyword arguments in a funcnets file")
    if not all(isinstance(a, sympy.Basic) for a in args):
        raise ValueError(f"the arguments of {name} must be sympy expressions")
    if (name in ("Add", "Mul", "Pow") or name in _ELEMENTARY) and not all(
            isinstance(a, sympy.Expr) and not isinstance(a, sympy.Lambda) for a in args):
        raise ValueError(f"the arguments of {name} must be numbers or expressions (not tuples or relations)")
    if name == "Pow" and len(args) == 2:
        _check_power(*args)
    if name == "Sum":
        _check_sum(args)
    if name in ("Add", "Mul") and sum(_bits(a) for a in args) > 2 * _MAX_BITS:
        raise ValueError(f"a {name} of numbers with more than {MAX_DIGITS} digits in all")


def _check_float_text(text):
    """Refuse a Float's digits that sympy would take long to convert (``'1e99999999'``)."""
    match = _FLOAT_TEXT.fullmatch(text.strip())
    if match is None:
        raise ValueError(f"Float({text[:40]!r}) is not a decimal number (inf and nan are refused)")
    digits = match.group(1).lstrip("0").split(".")[0]
    exponent = int(match.group(2)[1:]) if match.group(2) else 0
    if abs(exponent) > MAX_FLOAT_EXPONENT + len(text) or exponent + len(digits) > MAX_FLOAT_EXPONENT + 1:
        raise ValueError(f"a Float beyond double precision (magnitude above 1e{MAX_FLOAT_EXPONENT})")


def _flat_count(name, func, args):
    """The number of arguments sympy's constructor of ``func`` handles (nested ones of its kind flattened)."""
    if name in ("Add", "Mul", "And", "Or", "Min", "Max"):
        return sum(len(a.args) if type(a) is func else 1 for a in args)
    return len(args)


#: Classes whose constructor (and every ordering or printing of the result) evaluates a numeric
#: argument's integer part: of a Sum, about 1.5 s each (found by the expression grammar); refused.
_ROUNDING = frozenset({"floor", "ceiling"})


class Budget:
    """The construction work left for one text (:data:`MAX_BUILD_COST`), spent call by call."""

    __slots__ = ("left",)

    def __init__(self, total=MAX_BUILD_COST):
        self.left = total

    def spend(self, name, func, args):
        n = _flat_count(name, func, args)
        limit = MAX_MINMAX_ARGS if name in _MINMAX else MAX_ARGS
        if n > limit:
            raise ValueError(f"a {name} of {n} arguments (at most {limit})")
        self.left -= 100 * n * n if name in _MINMAX else _WEIGHTS.get(name, 1) * max(n, 1)
        if self.left < 0:
            raise ValueError(f"an expression that takes sympy more than {MAX_BUILD_COST} steps to build "
                             f"(about {MAX_BUILD_COST // 100000 or 1} s); write it smaller")


def _terms(low, high):
    """The number of terms of a sum from ``low`` to ``high`` (sympy's convention: b < a - 1 sums a - b - 1)."""
    return high - low + 1 if high >= low else low - high - 1


def _check_sum(args):
    if len(args) < 2 or not isinstance(args[0], sympy.Expr):
        raise ValueError("Sum must read Sum(expression, Tuple(index, low, high), ...)")
    terms = 1
    for limit in args[1:]:
        ok = isinstance(limit, sympy.Tuple) and len(limit) == 3 and isinstance(limit[0], sympy.Symbol)
        ok = ok and all(isinstance(v, sympy.Integer) for v in limit[1:])
        if not ok:
            raise ValueError("the limits of a Sum must be Tuple(index, low, high) with integer bounds")
        terms *= _terms(int(limit[1]), int(limit[2]))
    if terms > MAX_TERMS:
        raise ValueError(f"a Sum of more than {MAX_TERMS} terms")


def _callee(node, budget):
    if isinstance(node, ast.Name):
        if node.id not in CLASSES:
            raise ValueError(f"{node.id!r} is not a sympy class that funcnets files may contain")
        return node.id, CLASSES[node.id]
    if isinstance(node, ast.Call):  # Function('f')(x)
        func = _eval(node, budget)
        if not isinstance(func, sympy.core.function.UndefinedFunction):
            raise ValueError("only Function('name') may be called on arguments")
        return "applied function", func
    raise ValueError(f"unexpected {type(node).__name__} in a sympy expression")


def _eval(node, budget):
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, str, bool)):
        return _check_literal(node.value)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub) and isinstance(node.operand, ast.Constant):
        return -_check_literal(node.operand.value)
    if isinstance(node, ast.Name) and node.id in _NAMES:
        return _NAMES[node.id]
    if isinstance(node, (ast.Tuple, ast.List)):
        return tuple(_eval(e, budget) for e in node.elts)
    if isinstance(node, ast.Call):
        name, func = _callee(node.func, budget)
        args = [_eval(a, budget) for a in node.args]
        if any(k.arg is None for k in node.keywords):
            raise ValueError("** arguments are not allowed in a sympy expression")
        kwargs = {k.arg: _eval(k.value, budget) for k in node.keywords}
        return build(name, func, args, kwargs, budget)
    raise ValueError(f"unexpected {type(node).__name__} in a sympy expression")


def build(name, func, args, kwargs=None, budget=None):
    """``func(*args, **kwargs)`` after the bounds checks of the reader, and checked again after.

    ``name`` is the key of ``func`` in :data:`CLASSES`, or ``"applied function"``
    for an undefined function applied to ``args``; ``budget`` (a
    :class:`Budget`) is the construction work left for the whole text.
    """
    kwargs = kwargs or {}
    _check_call(name, args, kwargs)
    (budget or Budget()).spend(name, func, args)
    if name in _ROUNDING and any(isinstance(a, sympy.Basic) and a.has(sympy.Sum) for a in args):
        raise ValueError(f"a {name} of a Sum (sympy sums it numerically, for seconds, whenever it builds, "
                         "orders or prints it); take the rounding inside the sum")
    result = func(*args, **kwargs)
    for node in (result, *result.args) if isinstance(result, sympy.Basic) else ():
        _check_node(node)  # what sympy made of the call: x**a**b, (2*x)**n, ...
    return result


def _check_node(node):
    """Refuse one built node whose numbers, exponent or arguments are out of bounds."""
    if isinstance(node, sympy.Float):
        if not math.isfinite(float(node)):
            raise ValueError(f"a Float that is not a finite double ({str(node)[:40]})")
    elif _bits(node) > _MAX_BITS:
        raise ValueError(f"a number of more than {MAX_DIGITS} digits")
    elif node is sympy.nan or node is sympy.zoo:
        raise ValueError(f"{node} (not a number); funcnets refuses it as it refuses NaN weights")
    elif isinstance(node, sympy.Pow):
        _check_power(*node.args)
    limit = MAX_MINMAX_ARGS if isinstance(node, (sympy.Min, sympy.Max)) else MAX_ARGS
    if len(node.args) > limit:
        raise ValueError(f"a {type(node).__name__} of {len(node.args)} arguments (at most {limit})")


def check_built(expr):
    """``expr`` after walking it once: every node checked, and its depth, size and sums bounded.

    Raises :class:`ValueError` naming the first bound that ``expr`` exceeds.
    """
    stack, count = [(expr, 1, 1)], 0
    while stack:
        node, depth, terms = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise ValueError(f"an expression of more than {MAX_NODES} nodes")
        if depth > MAX_DEPTH:
            raise ValueError(f"an expression nested more than {MAX_DEPTH} deep")
        _check_node(node)
        if isinstance(node, sympy.Sum):
            terms *= math.prod(_terms(int(low), int(high)) if low.is_Integer and high.is_Integer else 1
                               for _, low, high in node.limits)
            if terms > MAX_TERMS:
                raise ValueError(f"nested sums of more than {MAX_TERMS} terms in all")
        stack.extend((arg, depth + 1, terms) for arg in node.args)
    return expr


def _allowed(kind, names, allowed):
    bad = sorted(set(names) - set(allowed)) if allowed is not None else []
    if bad:
        names = sorted(allowed)
        listed = ", ".join(names[:12]) + (f", ... ({len(names)} names)" if len(names) > 12 else "") or "none"
        quoted = ", ".join(repr(n) for n in bad)
        raise ValueError(f"the {kind}{'s' if len(bad) > 1 else ''} {quoted} {'are' if len(bad) > 1 else 'is'} "
                         f"not one of the {kind}s allowed here ({listed})")


def read_tree(text, reader, what):
    """``reader(tree, budget)`` of the Python syntax tree of ``text``, checked; every failure a ValueError.

    The shared frame of :func:`parse_srepr` and
    :func:`funcnets.network.formula.parse_formula`: the text's length is
    bounded, it is parsed (never run), ``reader`` builds it within one
    :class:`Budget`, what it built passes :func:`check_built`, and whatever
    ``reader`` or the sympy constructors it calls raise becomes a one-line
    ValueError.
    """
    if not isinstance(text, str):
        raise ValueError(f"expected {what} (a str), got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ValueError(f"the text is longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text, mode="eval")
    except (SyntaxError, RecursionError, MemoryError, ValueError) as err:
        raise ValueError(f"not {what} ({type(err).__name__}: {getattr(err, 'msg', err)})"[:300]) from None
    try:
        result = reader(tree.body, Budget())
        return check_built(result) if isinstance(result, sympy.Basic) else result
    except ValueError:
        raise
    except RecursionError:
        raise ValueError("the expression is nested too deeply") from None
    except Exception as err:  # a whitelisted sympy constructor refused its arguments
        raise ValueError(f"sympy refused it: {type(err).__name__}: {err}"[:300]) from None


def parse_srepr(text, symbols=None, functions=()):
    """The sympy object that ``text`` (written by ``sympy.srepr``) describes, checked.

    Parameters
    ----------
    text : str
        ``sympy.srepr`` output.
    symbols : collection of str or None, default None
        The names the expression's free symbols may have (``None``: any name).
    functions : collection of str or None, default ()
        The names of the undefined functions it may apply (``()``: none;
        ``None``: any name).

    Raises
    ------
    ValueError
        If the text is anything but nested calls of :data:`CLASSES` on bounded
        literals, or names a symbol or function that is not allowed.
    """
    result = read_tree(text, _eval, "srepr text")
    if not isinstance(result, sympy.Basic):
        raise ValueError("the text does not describe a sympy expression")
    return check_names(result, symbols, functions)


def check_names(expr, symbols=None, functions=()):
    """``expr``, after checking its free symbols and applied functions against the allowed names.

    ``None`` allows any name; raises :class:`ValueError` naming the others.
    """
    applied = {app.func.__name__ for app in expr.atoms(AppliedUndef)}
    if functions is not None and not functions:  # nothing may be applied: no family member either
        applied |= {f"{m.family}_{m.index}" for m in expr.atoms(Member)}
    _allowed("function", applied, functions)
    _allowed("symbol", {s.name for s in expr.free_symbols if isinstance(s, sympy.Symbol)}, symbols)
    return expr
