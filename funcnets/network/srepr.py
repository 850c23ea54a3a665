"""Read ``sympy.srepr`` text back without running arbitrary code.

``sympy.parse_expr`` evaluates its input with Python's ``eval``, so an edited
network file could run code on loading.  :func:`parse_srepr` accepts only the
shape ``srepr`` writes: nested calls of sympy classes (``Add``, ``Symbol``,
``Integer``, ``sin``, ``Function('f')`` ...) whose arguments are such calls,
numbers, strings or booleans.

>>> import sympy
>>> x = sympy.Symbol("x")
>>> parse_srepr(sympy.srepr(sympy.sin(x)**2 + sympy.Rational(1, 3))) == sympy.sin(x)**2 + sympy.Rational(1, 3)
True
>>> parse_srepr("__import__('os').getpid()")
Traceback (most recent call last):
...
ValueError: unexpected Attribute in a sympy expression
"""

import ast

import sympy

__all__ = ["parse_srepr"]

_LITERALS = (ast.Constant,)


def _callee(node):
    if isinstance(node, ast.Name):
        obj = getattr(sympy, node.id, None)
        ok = isinstance(obj, type) and issubclass(obj, sympy.Basic)
        ok = ok or isinstance(obj, sympy.FunctionClass) or obj is sympy.Function
        if not ok:
            raise ValueError(f"{node.id!r} is not a sympy class")
        return obj
    if isinstance(node, ast.Call):  # Function('f')(x)
        return _eval(node)
    raise ValueError(f"unexpected {type(node).__name__} in a sympy expression")


def _eval(node):
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, str, bool)):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub) and isinstance(node.operand, ast.Constant):
        return -node.operand.value
    if isinstance(node, (ast.Tuple, ast.List)):
        return tuple(_eval(e) for e in node.elts)
    if isinstance(node, ast.Call):
        func = _callee(node.func)
        args = [_eval(a) for a in node.args]
        kwargs = {k.arg: _eval(k.value) for k in node.keywords if k.arg is not None}
        if len(kwargs) != len(node.keywords):
            raise ValueError("** arguments are not allowed in a sympy expression")
        return func(*args, **kwargs)
    raise ValueError(f"unexpected {type(node).__name__} in a sympy expression")


def parse_srepr(text):
    """The sympy object that ``text`` (written by ``sympy.srepr``) describes.

    Raises
    ------
    ValueError
        If the text is anything but nested calls of sympy classes on literals.
    """
    try:
        tree = ast.parse(text, mode="eval")
    except (SyntaxError, RecursionError, MemoryError) as err:
        raise ValueError(type(err).__name__) from err
    try:
        result = _eval(tree.body)
    except (TypeError, AttributeError, RecursionError) as err:
        raise ValueError(f"sympy refused it: {err}") from err
    if not isinstance(result, sympy.Basic):
        raise ValueError("the text does not describe a sympy expression")
    return result
