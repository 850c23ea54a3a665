"""Known invertible functions wrapped around a linear output, undone before learning.

An output ``z = g(S)`` whose inside ``S`` is linear in the unknowns but whose
known outer function ``g`` is not (``z = exp(f(x) + g(y))``, the Cauchy
exponential ``z = exp(c x + c y)``) is learned from ``g^-1(z) = S``: the
inverse is applied to the observed outputs, which keeps least squares linear.
:func:`peel` finds ``g`` one layer at a time, outside in:

- ``b + E`` and ``a * E`` with ``a``, ``b`` free of unknowns (numbers or data);
- ``exp(E)`` (inverse ``log``: the outputs must be > 0), ``log(E)`` (``exp``);
- ``E**p`` with a number ``p`` (inverse ``z**(1/p)``: the outputs must be >= 0
  unless ``p`` is an odd integer);
- ``d * exp(E)`` with ``d`` an unknown constant (Pexider's exponential and
  power families, ``d exp(c log(x y))``): ``log|z| = log|d| + E``, so the
  column of ``d`` holds ``log|d|`` while solving and the sign of ``d`` is the
  sign of the outputs (which must not change sign).

The least-squares criterion of that solve is the one of the inverted outputs,
``sum (g^-1(z) - S)^2``; ``fn.fit`` then refines it in the original space
(:func:`funcnets.learn.nonlinear.refine`, ``sum (g(S) - z)^2``), and the
errors the fitted network reports are those of its predictions ``g(S)`` in
the outputs' own units.

Examples
--------
>>> import sympy
>>> f, g = sympy.Function("f"), sympy.Function("g")
>>> x, y = sympy.symbols("x y")
>>> outer, inside = peel(2 * sympy.exp(f(x) + g(y)) + 1, {"f", "g"}, ())
>>> inside, outer.describe("z")
(f(x) + g(y), 'log(z/2 - 1/2)')
"""

from dataclasses import dataclass

import numpy as np
import sympy
from sympy.core.function import AppliedUndef

from ...errors import FitError
from ...network.functions import base_name
from ...network.numeric import lambdify

__all__ = ["OuterTransform", "peel"]

_Z = sympy.Symbol("_z")
_S = sympy.Symbol("_s")
#: Sign of the outputs, for layers ``d * exp(E)`` (+1 or -1, found on the training data).
SIGN = sympy.Symbol("_sign")


@dataclass(frozen=True)
class OuterTransform:
    """``z = forward(S)`` and ``S = inverse(z)``, as sympy expressions in ``_s`` and ``_z``.

    ``layers`` lists the peeled layers outside in (for messages); ``scaled``
    names the unknown constant whose column holds ``log|d|`` (or None);
    ``domain`` says what the outputs must satisfy ("> 0", ">= 0", "!= 0") or "".
    """

    forward: object
    inverse: object
    layers: tuple
    scaled: str | None = None
    domain: str = ""

    def describe(self, name):
        """The inverted output as text, e.g. ``log(z)``."""
        expr = self.inverse.xreplace({_Z: sympy.Symbol(name), SIGN: sympy.Integer(1)})
        return str(expr)

    def invert(self, observed, value, sign, name):
        """``g^-1(z)`` of the observed outputs; ``value`` evaluates data expressions."""
        out = _numeric(self.inverse, _Z, observed, value, sign)
        if not np.all(np.isfinite(out)):
            bad = int(np.sum(~np.isfinite(out)))
            raise FitError(
                f"Output '{name}' is learned through {self.describe(name)} (its known outer "
                f"function inverted), which is undefined at {bad} sample(s): the outputs must be "
                f"{self.domain or 'in the range of the outer function'} there. Remove those "
                "samples or model the output without the outer function.")
        return out

    def apply(self, inside, value, sign):
        """``g(S)``: the prediction from the inside values."""
        return _numeric(self.forward, _S, inside, value, sign)

    def derivative(self, inside, value, sign):
        """``g'(S)`` (for the Jacobian of a refinement in the original space)."""
        return _numeric(sympy.diff(self.forward, _S), _S, inside, value, sign)


def _numeric(expr, inner, values, value, sign):
    """``expr`` evaluated with the symbol ``inner`` (the inside of the outer function) at
    ``values`` and its other symbols (data terms) given by ``value(symbol)``."""
    values = np.asarray(values, dtype=float)
    expr = expr.xreplace({SIGN: sympy.Integer(sign)})
    data = sorted(expr.free_symbols - {inner}, key=lambda s: s.name)
    columns = [np.asarray(value(s), dtype=float) for s in data]
    if values.ndim == 2:
        columns = [c[:, None] if np.ndim(c) == 1 else c for c in columns]
    func = lambdify((inner, *data), expr, what="The outer function of an output")
    with np.errstate(all="ignore"):
        return np.broadcast_to(func(values, *columns), values.shape).astype(float)


def peel(expr, unknown, constants, is_linear=None):
    """Split ``expr`` into a known invertible outer function and its inside.

    Returns ``(OuterTransform, inside)`` or None when no known outer layer can
    be removed.  ``unknown`` holds the learned function names, ``constants``
    the unknown constants; ``is_linear(inside)`` (optional) stops the peeling
    as soon as the inside is linear (``exp(c log(x))`` stops at ``c log(x)``
    instead of dividing by ``log(x)``).
    """
    forward, inverse, layers = _S, _Z, []
    scaled, domain = None, ""
    current = expr
    while not (layers and is_linear is not None and is_linear(current)):
        step = _layer(current, unknown, constants)
        if step is None:
            break
        kind, param, current = step
        # forward: the symbol _S stands for the inside still to be peeled
        fwd, inv, dom = _LAYERS[kind](param)
        forward = forward.xreplace({_S: fwd})
        inverse = inv.xreplace({_Z: inverse})
        layers.append(kind)
        domain = dom or domain
        if kind == "scaled exp":
            scaled = str(param)
            current = current + param
    if not layers:
        return None
    return OuterTransform(forward, inverse, tuple(layers), scaled, domain), current


_LAYERS = {
    "add": lambda b: (b + _S, _Z - b, ""),
    "mul": lambda a: (a * _S, _Z / a, ""),
    "exp": lambda _: (sympy.exp(_S), sympy.log(_Z), "> 0"),
    "log": lambda _: (sympy.log(_S), sympy.exp(_Z), ""),
    "pow": lambda p: (_S**p, _root(p), "" if _odd(p) else ">= 0"),
    "scaled exp": lambda d: (SIGN * sympy.exp(_S), sympy.log(SIGN * _Z), "of one sign"),
}


def _odd(p):
    return bool(p.is_integer and int(p) % 2)


def _root(p):
    """``z**(1/p)``, real for negative ``z`` when ``p`` is an odd integer."""
    if _odd(p):
        return sympy.sign(_Z) * sympy.Abs(_Z) ** (1 / p)
    return _Z ** (1 / p)


def _has_unknown(expr, unknown, constants):
    if any(base_name(a.func.__name__) in unknown for a in expr.atoms(AppliedUndef)):
        return True
    return any(s.name in constants for s in expr.free_symbols)


def _layer(expr, unknown, constants):
    """``(kind, parameter, inside)`` of the outermost removable layer of ``expr``, or None."""
    if isinstance(expr, (sympy.Add, sympy.Mul)):
        known = [a for a in expr.args if not _has_unknown(a, unknown, constants)]
        rest = [a for a in expr.args if _has_unknown(a, unknown, constants)]
        if not known:
            return _scaled_exp(expr, unknown, constants)
        param = expr.func(*known)
        if isinstance(expr, sympy.Mul) and param.is_zero:
            return None
        return ("add" if isinstance(expr, sympy.Add) else "mul"), param, expr.func(*rest)
    if isinstance(expr, sympy.exp):
        return "exp", None, expr.args[0]
    if isinstance(expr, sympy.log):
        return "log", None, expr.args[0]
    if isinstance(expr, sympy.Pow) and expr.exp.is_number and expr.exp.is_real and expr.exp != 0:
        if _has_unknown(expr.base, unknown, constants):
            return "pow", expr.exp, expr.base
    return None


def _scaled_exp(expr, unknown, constants):
    """``d * exp(E)`` with ``d`` an unknown constant that occurs nowhere in ``E``."""
    if not isinstance(expr, sympy.Mul) or len(expr.args) != 2:
        return None
    d = next((a for a in expr.args if isinstance(a, sympy.Symbol) and a.name in constants), None)
    e = next((a for a in expr.args if isinstance(a, sympy.exp)), None)
    if d is None or e is None or d in e.free_symbols:
        return None
    return "scaled exp", d, e.args[0]
