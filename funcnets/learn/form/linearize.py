"""Symbolic linearization: an output's expression as a sum linear in the coefficients.

Each output of a model becomes an :class:`OutputForm`: ``output = inner``
(explicit), ``output = k^-1(inner)`` (implicit in an unknown invertible ``k``),
or ``output = g(inner)`` with a known invertible ``g`` (undone by
:mod:`funcnets.learn.outer`); ``inner`` is a :class:`LinearExpression`, a sum
of :class:`Term` objects -- ``factor * f(argument)`` or ``factor * c`` -- that
:class:`~funcnets.learn.linear_form.LinearForm` turns into columns.
Compositions ``f(f^-1(v))`` and ``f^-1(f(v))`` cancel first
(:func:`cancel_inverses`).

Examples
--------
>>> import sympy
>>> x, y, c = sympy.symbols("x y c")
>>> f = sympy.Function("f")
>>> linearize(2 * f(x) + c * y + 1, {"f"}, ("c",), "z")
LinearExpression(terms=(Term(block='f', column=-1, argument=x, factor=2), Term(block='constants', column=0, argument=None, factor=y)), offset=1)
"""

import functools
from dataclasses import dataclass

import sympy
from sympy.core.function import AppliedUndef

from ...errors import FitError
from ..solution import CONSTANTS
from .outer import _Z, SIGN, peel
from ...network.functions import base_name, cancel_inverses, inverse_name, is_inverse_name

__all__ = ["Term", "LinearExpression", "OutputForm", "linearize", "cancel_inverses", "CONSTANTS"]

@dataclass(frozen=True)
class Term:
    """``factor * f(argument)`` (``block`` = f) or ``factor * c`` (constants column ``column``)."""

    block: str
    column: int
    argument: object
    factor: object


@dataclass(frozen=True)
class LinearExpression:
    """``sum(terms) + offset``, with ``offset`` free of unknowns."""

    terms: tuple
    offset: object

    def sympy(self, constants):
        """The expression back in sympy form (for messages)."""
        parts = [t.factor * (sympy.Function(t.block)(t.argument) if t.block != CONSTANTS
                             else sympy.Symbol(constants[t.column])) for t in self.terms]
        return sympy.Add(*parts, self.offset)


@dataclass(frozen=True)
class OutputForm:
    """One output: ``output = inner`` (explicit), ``output = outer^-1(inner)`` (implicit), or
    ``output = g(inner)`` with ``g`` a known invertible function (``transform``, an
    :class:`~funcnets.learn.outer.OuterTransform`: the residual is ``inner - g^-1(output)``).

    ``composites`` maps the name of a new unknown function of one variable to the
    composition it stands for (``"f(h(x))"`` -> ``f(h(x))``).  ``around`` is a known
    invertible function around the inverse of an implicit output, ``output =
    g(k^-1(inner))`` (an :class:`~funcnets.learn.outer.OuterTransform`): the residual is
    ``inner - k(g^-1(output))``, the prediction ``g(k^-1(inner))``.
    """

    name: str
    inner: LinearExpression
    outer: str | None
    expression: object
    transform: object = None
    composites: tuple = ()
    around: object = None

    @property
    def observed(self):
        """The argument of ``outer`` at the data: the output, or ``g^-1(output)`` (``around``)."""
        if self.around is None:
            return sympy.Symbol(self.name)
        return self.around.inverse.xreplace({_Z: sympy.Symbol(self.name), SIGN: sympy.Integer(1)})

    @property
    def explicit(self):
        """True when the output is the linear inside itself (no outer function to undo)."""
        return self.outer is None and self.transform is None

    def residual_terms(self):
        """Terms of the residual ``inner - output`` or ``inner - outer(output)``."""
        if self.outer is None:
            return self.inner.terms
        own = Term(self.outer, -1, self.observed, sympy.Integer(-1))
        return self.inner.terms + (own,)

    def __repr__(self):
        if self.transform is not None:
            kind = f"learned as {self.transform.describe(self.name)}"
        elif self.around is not None:
            kind = f"implicit in {self.outer} at {self.around.describe(self.name)}"
        else:
            kind = "explicit" if self.outer is None else f"implicit in {self.outer}"
        return f"OutputForm({self.name} = {self.expression}, {kind})"


def _unknown_atoms(expr, unknown, constants):
    funcs = {a for a in expr.atoms(AppliedUndef) if a.func.__name__ in unknown}
    consts = {s for s in expr.free_symbols if s.name in constants}
    return funcs | consts


def linearize(expr, unknown, constants, where):
    """Split ``expr`` into ``sum(factor * unknown) + offset``, or raise FitError.

    ``unknown`` is the set of learned function names, ``constants`` the
    ordered unknown constants; ``where`` names the output for messages.

    >>> import sympy
    >>> f = sympy.Function("f")
    >>> x, y, c = sympy.symbols("x y c")
    >>> lin = linearize(y * f(x) + c + 3, {"f"}, ("c",), "z")
    >>> [(t.block, t.argument, t.factor) for t in lin.terms], lin.offset
    ([('constants', None, 1), ('f', x, y)], 3)
    """
    index = {name: k for k, name in enumerate(constants)}
    terms, offset = [], []
    for part in sympy.Add.make_args(expr):
        atoms = _unknown_atoms(part, unknown, constants)
        if not atoms:
            offset.append(part)
            continue
        simple = _split_product(part, atoms, unknown, constants)
        if simple is not None:
            pairs = [simple]
        else:
            pairs, rest = _split_general(part, atoms, where, expr)
            offset.append(rest)  # c (a + b w) with w unknown: c a is known
        for atom, factor in pairs:
            terms.append(_term(atom, factor, unknown, constants, index, where))
    return LinearExpression(tuple(terms), sympy.Add(*offset))


@functools.lru_cache(maxsize=256)
def _output_form(name, expr, unknown, constants, model):
    """The :class:`OutputForm` of output ``name`` = ``expr`` (memoized: refits reuse it)."""
    expr = cancel_inverses(expr, unknown)
    original = expr
    outer, around = None, None
    if not _is_unknown_inverse(expr, unknown):  # g(k^-1(S)), g known and invertible: k(g^-1(z)) = S
        peeled = peel(expr, unknown, constants, lambda e: _is_unknown_inverse(e, unknown))
        if peeled is not None and peeled[0].scaled is None and _is_unknown_inverse(peeled[1], unknown):
            around, expr = peeled
    if _is_unknown_inverse(expr, unknown):
        outer, expr = base_name(expr.func.__name__), expr.args[0]
    inverses = [a for a in expr.atoms(AppliedUndef) if is_inverse_name(a.func.__name__)]
    if inverses:
        raise FitError(
            f"Output '{name}' of '{model}' uses {inverses[0]} inside its expression; the "
            "learner inverts an unknown function only where the rest of the output is known and "
            "invertible around it (u = g(k^-1(...)), g known: exp, log, powers, constant factors "
            "and offsets). Simplify the network or restructure it."
        )
    whole = original if outer is not None else expr
    expr, composites = reparameterize_composites(expr, unknown, constants)
    unknown = unknown | {c for c, _ in composites}
    transform = None
    try:
        inner = _linearize_cached(expr, unknown, constants, name)
    except FitError:
        peeled = None if outer is not None else peel(
            expr, unknown, constants, lambda e: _is_linear(e, unknown, constants, name))
        if peeled is None:
            raise
        try:
            inner = _linearize_cached(peeled[1], unknown, constants, name)
        except FitError:
            raise FitError(
                f"Output '{name}' of '{model}' is {whole}: its known outer function was undone "
                f"({peeled[0].describe(name)} = {peeled[1]}), but what it wraps is still not linear "
                "in the unknown functions and constants, so least squares cannot learn it.") from None
        transform = peeled[0]
    return OutputForm(name, inner, outer, whole, transform, composites, around)


def _is_unknown_inverse(expr, unknown):
    """``k^-1(S)`` with ``k`` a learned function."""
    return (isinstance(expr, AppliedUndef) and is_inverse_name(expr.func.__name__)
            and base_name(expr.func.__name__) in unknown)


def _is_linear(expr, unknown, constants, name):
    try:
        _linearize_cached(expr, unknown, constants, name)
    except FitError:
        return False
    return True


def reparameterize_composites(expr, unknown, constants):
    """Replace an unknown applied to an expression with unknowns by a new unknown of its input.

    ``f(h(x))`` with ``f`` and ``h`` unknown is any function of ``x`` (when its
    argument depends on the one input ``x``), learned as the new function
    ``"f(h(x))"``.  Returns the new expression and the pairs ``(name, composition)``.

    >>> import sympy
    >>> f, h, finv = sympy.Function("f"), sympy.Function("h"), sympy.Function("f^-1")
    >>> x, y = sympy.symbols("x y")
    >>> new, pairs = reparameterize_composites(f(h(x)) + f(y), {"f", "h"}, ())
    >>> new.atoms(sympy.core.function.AppliedUndef) == {f(y), sympy.Function("f(h(x))")(x)}, pairs
    (True, (('f(h(x))', f(h(x))),))
    """
    found = {}
    for app in sorted(expr.atoms(AppliedUndef), key=lambda a: len(str(a)), reverse=True):
        if app.func.__name__ not in unknown or len(app.args) != 1 or _is_inside(app, found):
            continue
        argument = app.args[0]
        inner = _unknown_atoms(argument, unknown, constants) | {
            a for a in argument.atoms(AppliedUndef) if is_inverse_name(a.func.__name__)}
        variables = {v for v in argument.free_symbols if v.name not in constants}
        if inner and len(variables) == 1:
            found[app] = sympy.Function(str(app))(next(iter(variables)))
    if not found:
        return expr, ()
    return expr.xreplace(found), tuple((new.func.__name__, old) for old, new in found.items())


def _is_inside(app, found):
    return any(app != outer and app in outer.atoms(AppliedUndef) for outer in found)


@functools.lru_cache(maxsize=256)
def _linearize_cached(expr, unknown, constants, where):
    """:func:`linearize`, memoized: refitting a model (model selection, surfaces) reuses it."""
    return linearize(expr, unknown, constants, where)


def _split_product(part, atoms, unknown, constants):
    """``(atom, factor)`` when ``part`` is ``factor * atom`` with an unknown-free factor."""
    if len(atoms) != 1:
        return None
    atom = next(iter(atoms))
    if part == atom:
        return atom, sympy.Integer(1)
    if isinstance(part, sympy.Mul) and atom in part.args:
        rest = list(part.args)
        rest.remove(atom)
        factor = sympy.Mul(*rest)
        if not _unknown_atoms(factor, unknown, constants):
            return atom, factor
    return None


def _split_general(part, atoms, where, whole):
    dummies = {a: sympy.Dummy() for a in atoms}
    linear = part.xreplace(dummies)
    zero = {d: 0 for d in dummies.values()}
    pairs = []
    for atom, d in dummies.items():
        factor = sympy.diff(linear, d)
        if factor.free_symbols & set(dummies.values()):
            raise FitError(_nonlinear_message(part, atoms, where, whole))
        pairs.append((atom, factor.xreplace(zero)))
    rest = sympy.simplify(linear.xreplace(zero))  # the part of ``part`` free of the atoms
    return pairs, rest


def _nonlinear_message(part, atoms, where, whole):
    """Why ``part`` (a term of ``whole``) is not linear: a product of unknowns, or a nonlinear
    function of them."""
    factors = [f for f in sympy.Mul.make_args(part) if f.atoms(AppliedUndef) & atoms
               or f.free_symbols & atoms]
    listed = ", ".join(sorted(map(str, atoms)))
    if len(factors) > 1 and all(isinstance(f, AppliedUndef) for f in factors):
        why = f"the term {part} multiplies the unknowns {listed} together "
        why += ("(a sum of products of unknown functions of two inputs, as aczel_bilinear leaves, "
                "is fitted by funcnets.learn.rank.fit_rank, by least squares without a penalty)"
                if all(_product_pair(p) for p in sympy.Add.make_args(whole)) else
                "(products of unknown functions are learned only in an output that is nothing "
                "but a sum of them, sum_k p_k(s) q_k(t), as aczel_bilinear leaves)")
    elif len(factors) > 1:
        why = f"the term {part} multiplies the unknowns {listed} together"
    else:
        head = factors[0].func.__name__ if factors and factors[0].args else str(part)
        why = f"the term {part} applies the nonlinear function {head} to the unknowns {listed}"
    return (f"The expression of output '{where}' is not linear in the unknowns: {why}. "
            "Learning needs outputs linear in the unknown functions and constants, of the form "
            "k^-1(linear) with k unknown, or a known invertible function (exp, log, a power, "
            "a constant factor) of something linear.")


def _product_pair(term):
    """Whether ``term`` is ``p(s) * q(t)``: two functions of two different symbols (Aczel's terms)."""
    factors = sympy.Mul.make_args(term)
    return len(factors) == 2 and all(isinstance(f, AppliedUndef) and len(f.args) == 1
                                     and isinstance(f.args[0], sympy.Symbol) for f in factors) and (
        factors[0].args[0] != factors[1].args[0])


def _term(atom, factor, unknown, constants, index, where):
    if isinstance(atom, sympy.Symbol):
        return Term(CONSTANTS, index[atom.name], None, factor)
    if len(atom.args) != 1:
        raise FitError(
            f"Output '{where}' uses the unknown function {atom.func.__name__} with "
            f"{len(atom.args)} arguments ({atom}). Only functions of one variable can be learned "
            "from a basis: simplify the network first (fn.simplify) or model it with "
            "functions of one variable."
        )
    argument = atom.args[0]
    inner = _unknown_atoms(argument, unknown, constants) | {
        a for a in argument.atoms(AppliedUndef) if is_inverse_name(a.func.__name__)}
    if inner:
        raise FitError(
            f"Output '{where}' applies the unknown function {atom.func.__name__} to {argument}, "
            "which itself contains unknowns; that is not linear in the coefficients. Simplify "
            "the network or restructure it so that learned functions act on data."
        )
    return Term(atom.func.__name__, -1, argument, factor)
