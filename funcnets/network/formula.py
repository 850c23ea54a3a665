"""Read formulas that users type (``"x*log(x)"``, ``"g(0) == 1"``) without ``eval``.

``sympy.sympify`` of a string runs it through Python's ``eval``: a string
that reaches it from a configuration file or a command line runs as code.
:func:`parse_formula` reads the same arithmetic from a syntax tree instead,
building each node with the checks of the file reader
(:func:`funcnets.network.srepr.build`: bounded numbers and powers, only the
elementary functions of :data:`~funcnets.network.srepr.CLASSES`).

Accepted: numbers, names (symbols, or the constants ``pi``, ``E``, ``I``),
``+ - * / **`` (and ``^`` for ``**``), unary minus, calls of the elementary
functions (and ``sqrt``) and of other names (undefined functions, ``g(0)``), ``a == b`` and
``Eq(a, b)`` for an equation.

Examples
--------
>>> parse_formula("x*log(x) + 2^3")
x*log(x) + 8
>>> parse_formula("Eq(g(0), 1)")
Eq(g(0), 1)
>>> parse_formula("__import__('os').getpid()")
Traceback (most recent call last):
...
ValueError: only a name can be called in a formula (__import__('os').getpid is not one)
"""

import ast

import sympy

from .srepr import _ELEMENTARY, _NAMES, CLASSES, build, check_names, read_tree

__all__ = ["parse_formula", "as_sympy"]

_BINARY = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_FUNCTIONS = {name: CLASSES[name] for name in _ELEMENTARY}


def _number(value, budget):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"unexpected constant {value!r} in a formula")
    if isinstance(value, float):
        return build("Float", sympy.Float, [repr(value)], {"precision": 53}, budget)
    return build("Integer", sympy.Integer, [value], budget=budget)


def _binary(op, left, right, budget):
    if op == "+":
        return build("Add", sympy.Add, [left, right], budget=budget)
    if op == "-":
        negated = build("Mul", sympy.Mul, [sympy.S.NegativeOne, right], budget=budget)
        return build("Add", sympy.Add, [left, negated], budget=budget)
    if op == "*":
        return build("Mul", sympy.Mul, [left, right], budget=budget)
    if op == "/":
        inverse = build("Pow", sympy.Pow, [right, sympy.S.NegativeOne], budget=budget)
        return build("Mul", sympy.Mul, [left, inverse], budget=budget)
    return build("Pow", sympy.Pow, [left, right], budget=budget)


def _read(node, budget):
    if isinstance(node, ast.Constant):
        return _number(node.value, budget)
    if isinstance(node, ast.Name):
        if node.id in _NAMES:
            return _NAMES[node.id]
        return build("Symbol", sympy.Symbol, [node.id], budget=budget)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        value = _read(node.operand, budget)
        if isinstance(node.op, ast.UAdd):
            return value
        return build("Mul", sympy.Mul, [sympy.S.NegativeOne, value], budget=budget)
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        return _binary(_BINARY[type(node.op)], _read(node.left, budget), _read(node.right, budget), budget)
    if isinstance(node, ast.Compare) and len(node.ops) == 1 and isinstance(node.ops[0], ast.Eq):
        sides = [_read(node.left, budget), _read(node.comparators[0], budget)]
        return build("Equality", sympy.Eq, sides, budget=budget)
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
        args = [_read(a, budget) for a in node.args]
        name = node.func.id
        if name == "Eq":
            return build("Equality", sympy.Eq, args, budget=budget)
        if name == "sqrt" and len(args) == 1:
            return build("Pow", sympy.Pow, [args[0], sympy.S.Half], budget=budget)
        if name in _FUNCTIONS:
            return build(name, _FUNCTIONS[name], args, budget=budget)
        func = build("Function", sympy.Function, [name], budget=budget)
        return build("applied function", func, args, budget=budget)
    if isinstance(node, ast.Call):
        raise ValueError(f"only a name can be called in a formula ({ast.unparse(node.func)[:40]} is not one)")
    raise ValueError(f"unexpected {type(node).__name__} in a formula")


def parse_formula(text, symbols=None, functions=None):
    """The sympy expression (or equation) that ``text`` writes, read without ``eval``.

    Parameters
    ----------
    text : str
        The formula, in Python syntax.
    symbols, functions : collection of str or None, default None
        The names its free symbols and applied undefined functions may have
        (``None``: any name).

    Raises
    ------
    ValueError
        If the text is not such a formula, its numbers are out of bounds, or
        it uses a name that is not allowed.
    """
    text = text.strip().replace("^", "**") if isinstance(text, str) else text
    return check_names(read_tree(text, _read, "a formula"), symbols, functions)


def as_sympy(value):
    """``value`` as a sympy object: strings read by :func:`parse_formula`, others strictly sympified.

    ``sympy.sympify`` would ``eval`` a string (or the ``str`` of an object it does
    not know); this never does.

    Raises
    ------
    ValueError
        If a string is not a formula; ``sympy.SympifyError`` if another value
        is not a sympy object or a number.
    """
    if isinstance(value, str):
        return parse_formula(value)
    return sympy.sympify(value, strict=True)
