"""Neural functions: the functions that neurons of a functional network carry.

A neural function is *unknown* (to be learned), *given* (its concrete form is
supplied later, for example a basis function chosen at learning time, like the
families f_i and f*_j of Iglesias et al. 2004), or *concrete* (a sympy
``Lambda``).  The two built-in n-ary operators :data:`SUM` and :data:`PRODUCT`
are neural functions too.

Examples
--------
>>> import sympy
>>> import funcnets as fn
>>> net = fn.Network("demo")
>>> F = net.function("F", arity=2)
>>> F.is_unknown, F.arity
(True, 2)
>>> t = sympy.Symbol("t")
>>> g = net.function("g", known=sympy.Lambda(t, t**2))
>>> g.is_concrete
True
>>> g.inverse.name
'g^-1'
"""

from dataclasses import dataclass, field

import sympy

from ..errors import NetworkStructureError
from .families import MAX_WRITTEN_SIZE

__all__ = ["NeuralFunction", "InverseFunction", "Operator", "SUM", "PRODUCT", "TENSOR", "inverse_name",
           "is_inverse_name", "base_name", "cancel_inverses", "INVERSE_SUFFIX"]

#: What the name of an inverse adds to its function's name (``f`` -> ``f^-1``); the helpers
#: below are the one place that spells the convention out.
INVERSE_SUFFIX = "^-1"


def inverse_name(name):
    """The name under which the inverse of the function ``name`` is known.

    >>> inverse_name("f")
    'f^-1'
    """
    return name + INVERSE_SUFFIX


def is_inverse_name(name):
    """True when ``name`` names an inverse (``"f^-1"``).

    >>> is_inverse_name("f^-1"), is_inverse_name("f")
    (True, False)
    """
    return name.endswith(INVERSE_SUFFIX)


def base_name(name):
    """The function an inverse's name inverts (``"f^-1"`` -> ``"f"``); other names unchanged.

    >>> base_name("f^-1"), base_name("f")
    ('f', 'f')
    """
    return name.removesuffix(INVERSE_SUFFIX)


def cancel_inverses(expr, names=None):
    """Replace ``f(f^-1(v))`` and ``f^-1(f(v))`` by ``v``, for the functions in ``names`` (default: all).

    >>> import sympy
    >>> f, finv = sympy.Function("f"), sympy.Function("f^-1")
    >>> x, y = sympy.symbols("x y")
    >>> cancel_inverses(finv(f(finv(f(x) + f(y))) + f(x)), {"f"})
    f^-1(2*f(x) + f(y))
    >>> cancel_inverses(f(finv(x)) + finv(f(2 * x)))
    3*x
    """
    from sympy.core.function import AppliedUndef

    def cancels(outer, inner):
        pair = outer == inverse_name(inner) or inner == inverse_name(outer)
        return pair and (names is None or base_name(outer) in names)

    if not any(is_inverse_name(a.func.__name__) and (names is None or base_name(a.func.__name__) in names)
               for a in expr.atoms(AppliedUndef)):
        return expr

    def walk(e):
        if not e.args:
            return e
        e = e.func(*[walk(a) for a in e.args])
        while (isinstance(e, AppliedUndef) and len(e.args) == 1 and isinstance(e.args[0], AppliedUndef)
               and cancels(e.func.__name__, e.args[0].func.__name__)):
            e = e.args[0].args[0]
        return e

    return walk(expr)


def _as_lambda(name, arity, known):
    """Turn a concrete ``known`` (sympy Lambda or expression) into a Lambda of ``arity``."""
    if isinstance(known, sympy.Lambda):
        lam = known
    elif isinstance(known, sympy.Basic):
        free = sorted(known.free_symbols, key=lambda s: s.name)
        if len(free) != arity:
            raise NetworkStructureError(
                f"The concrete form of function '{name}' has free symbols "
                f"{[s.name for s in free]} but arity {arity}. Pass a sympy.Lambda to say "
                f"which symbol is which argument, e.g. sympy.Lambda((x, y), x*y)."
            )
        lam = sympy.Lambda(tuple(free), known)
    else:
        raise NetworkStructureError(
            f"The 'known' parameter of function '{name}' must be None (unknown), True (given "
            f"later) or a sympy expression / Lambda. Got {known!r} instead."
        )
    n_args = len(lam.variables)
    if n_args != arity:
        raise NetworkStructureError(
            f"The concrete form of function '{name}' takes {n_args} argument(s) but the "
            f"function was declared with arity {arity}. Make them agree."
        )
    return lam


@dataclass(frozen=True, eq=False)
class NeuralFunction:
    """A neural function of a functional network.

    Do not build these directly; use :meth:`Network.function` or
    :meth:`Network.functions`, which register the function with its network.

    Parameters
    ----------
    name : str
        The function's name, used in equations (``sympy.Function(name)``).
    arity : int
        Number of arguments.
    known : None, True or sympy.Lambda
        ``None``: unknown, to be learned.  ``True``: given, concrete form
        supplied later.  A Lambda: concrete.
    family, index : str or None, int or None
        For members of a family made with :meth:`Network.functions`.
    """

    name: str
    arity: int
    known: object = None
    family: str | None = None
    index: int | None = None
    network: object = field(default=None, repr=False, compare=False)

    @property
    def is_unknown(self):
        """True when the function is to be learned."""
        return self.known is None

    @property
    def is_given(self):
        """True when the function is given but its form is supplied later."""
        return self.known is True

    @property
    def is_concrete(self):
        """True when the function has a concrete sympy form."""
        return isinstance(self.known, sympy.Lambda)

    @property
    def is_operator(self):
        """False: only :data:`SUM` and :data:`PRODUCT` are operators."""
        return False

    @property
    def is_inverse(self):
        return False

    @property
    def inverse(self):
        """The inverse of this (arity-1) function, usable as a neuron's function."""
        if self.arity != 1:
            raise NetworkStructureError(
                f"Function '{self.name}' has arity {self.arity}; only functions of one "
                f"argument have an inverse usable in a neuron."
            )
        return InverseFunction(self)

    def sympy(self):
        """The sympy ``Function`` class named as this function."""
        return sympy.Function(self.name)

    def apply(self, *args):
        """The sympy expression of this function applied to ``args``.

        Concrete functions are substituted; the others stay applied
        ``sympy.Function`` objects.
        """
        if self.is_concrete:
            return self.known(*args)
        return self.sympy()(*args)

    def __repr__(self):
        kind = "unknown" if self.is_unknown else "given" if self.is_given else f"= {self.known}"
        return f"<NeuralFunction {self.name}/{self.arity} {kind}>"


@dataclass(frozen=True, eq=False)
class InverseFunction:
    """The inverse f^-1 of a one-argument neural function f."""

    function: NeuralFunction

    @property
    def name(self):
        return inverse_name(self.function.name)

    arity = 1
    family = None
    index = None

    @property
    def network(self):
        return self.function.network

    @property
    def known(self):
        return self.function.known

    @property
    def is_unknown(self):
        return self.function.is_unknown

    @property
    def is_given(self):
        return self.function.is_given

    @property
    def is_concrete(self):
        return False

    @property
    def is_operator(self):
        return False

    @property
    def is_inverse(self):
        return True

    @property
    def inverse(self):
        return self.function

    def sympy(self):
        return sympy.Function(self.name)

    def apply(self, arg):
        return self.sympy()(arg)

    def __eq__(self, other):
        return isinstance(other, InverseFunction) and other.function is self.function

    def __hash__(self):
        return hash(("inverse", id(self.function)))

    def __repr__(self):
        return f"<InverseFunction {self.name}>"


@dataclass(frozen=True)
class Operator:
    """A built-in n-ary operator neuron: :data:`SUM` or :data:`PRODUCT`."""

    name: str
    arity = None
    known = "operator"
    family = None
    index = None
    network = None

    is_unknown = False
    is_given = False
    is_concrete = False
    is_operator = True
    is_inverse = False

    def apply(self, *args, weights=None):
        """The sympy expression of the operator on ``args`` (with link ``weights``)."""
        if self.name == "tensor":  # weights: a TensorWeights; args: the M rows, then the N columns

            M, N = weights.shape
            if M * N > MAX_WRITTEN_SIZE:
                raise NetworkStructureError(
                    f"A tensor neuron of {M} x {N} = {M * N} members is not written out term by term "
                    f"(at most {MAX_WRITTEN_SIZE}); ask for its indexed form (indexed=True).")
            rows, cols = args[:M], args[M:]
            return sympy.Add(*(sympy.Symbol(weights.name(i, j)) * rows[i] * cols[j]
                               for i in range(M) for j in range(N)))
        if weights is not None:
            args = [w * a for w, a in zip(weights, args)]
        if self.name == "+":
            return sympy.Add(*args)
        return sympy.Mul(*args)

    def __repr__(self):
        return {"+": "fn.SUM", "x": "fn.PRODUCT"}.get(self.name, "fn.TENSOR")


SUM = Operator("+")
"""The n-ary sum neuron ``+``; links into it may carry weights."""

PRODUCT = Operator("x")
"""The n-ary product neuron ``x``."""

TENSOR = Operator("tensor")
"""The tensor-product neuron ``sum_ij P_ij r_i c_j`` of rows r and columns c
(:meth:`Network.tensor`): Fig. 2 of Iglesias et al. (2004) as one neuron whose
``M x N`` link weights are unknown constants."""
