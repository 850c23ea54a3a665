"""Turn sympy expressions back into a :class:`~funcnets.Network`.

A theorem says *what* the simplified network computes (one sympy expression
per solved output, and the general solutions of the functions it removed);
this module says *how* that becomes neurons, in one place, so that every
theorem builds networks the same way:

* an input symbol is the input unit;
* an applied function ``f(a, b)`` is a neuron of ``f`` (``f^-1(a)`` a neuron
  of ``f.inverse``); the function keeps its kind, family and index from the
  original network, or is declared from the theorem's list of new functions;
* a sum is a :data:`~funcnets.SUM` neuron whose link weights are the
  constant factors of its terms (unknown constants stay named weights); a
  constant term becomes a weighted link from the concrete function
  ``one(x) = 1`` (the network API has no bias);
* a product is a :data:`~funcnets.PRODUCT` neuron; an integer power a
  product of repeated links; ``a**c`` with a constant ``c`` is
  ``exp(c*log(a))``;
* ``exp``, ``log``, ``sqrt``, ``sin``, ``cos``, ``cosh`` are concrete functions; a number
  alone is a weighted link from ``one`` (and links of weight 0 from ``one`` of the other
  inputs, which stay linked).

Equal subexpressions become one neuron.  Unevaluated sums and products
(``sympy.Add(..., evaluate=False)``) keep their order, which is how the
tensor-product theorem lays out Fig. 2 in the paper's order.

Examples
--------
>>> import sympy, funcnets as fn
>>> from funcnets.simplify.rebuild import rebuild
>>> net = fn.models.associative()
>>> x, y, w = sympy.symbols("x y w")
>>> f, finv = sympy.Function("f"), sympy.Function("f^-1")
>>> new = rebuild(net, {"u": finv(f(x) + f(y) + f(w))}, {"F": None}, {"f": 1})
>>> new.expressions()
{'u': [f^-1(f(w) + f(x) + f(y))]}
"""

import sympy
from sympy.core.function import AppliedUndef

from ..errors import SimplificationError
from ..network import PRODUCT, SUM, Network
from ..network.functions import base_name, is_inverse_name
from .matching import link_expressions, unit_expressions

__all__ = ["rebuild", "substitute", "ONE", "CONCRETE"]

_t = sympy.Symbol("t")

CONCRETE = {
    sympy.exp: ("exp", sympy.Lambda(_t, sympy.exp(_t))),
    sympy.log: ("log", sympy.Lambda(_t, sympy.log(_t))),
    sympy.sin: ("sin", sympy.Lambda(_t, sympy.sin(_t))),
    sympy.cos: ("cos", sympy.Lambda(_t, sympy.cos(_t))),
    sympy.cosh: ("cosh", sympy.Lambda(_t, sympy.cosh(_t))),
}
"""sympy function -> (name, Lambda) of the concrete neural functions the rebuild may add."""

ONE = ("one", sympy.Lambda(_t, sympy.Integer(1)))
"""The concrete function that carries a constant term into a sum."""


def substitute(expr, solutions):
    """Replace every application of a solved function by its solution.

    ``solutions`` maps a function name to a ``sympy.Lambda``.  Inverses of
    solved functions cannot be substituted and raise SimplificationError.

    >>> import sympy
    >>> x, y = sympy.symbols("x y")
    >>> F = sympy.Function("F")
    >>> substitute(F(F(x, y), 1), {"F": sympy.Lambda((x, y), x + 2*y)})
    x + 2*y + 2
    """
    if not solutions:
        return expr

    def visit(node):
        if not node.args:
            return node
        args = [visit(a) for a in node.args]
        if isinstance(node, AppliedUndef):
            name = node.func.__name__
            if name in solutions:
                return solutions[name](*args)
            if is_inverse_name(name) and base_name(name) in solutions:
                raise SimplificationError(
                    f"Cannot substitute the solution of '{base_name(name)}' into its inverse '{name}'."
                )
            return node.func(*args)
        return node.func(*args)

    return visit(expr)


class _Builder:
    """Builds neurons of ``net`` for sympy expressions, sharing equal subexpressions."""

    def __init__(self, net, source, new_functions):
        self.net = net
        self.source = source
        self.new_functions = dict(new_functions)
        self.memo = {}
        self.inputs = {}

    def function(self, name):
        if name in self.net.neural_functions:
            return self.net.neural_functions[name]
        if name in self.new_functions:
            spec = self.new_functions[name]
            spec = spec if isinstance(spec, dict) else {"arity": spec}
            return self.net.function(
                name, spec.get("arity", 1), spec.get("known"),
                _family=spec.get("family"), _index=spec.get("index"),
            )
        old = self.source.neural_functions.get(name)
        if old is None:
            raise SimplificationError(
                f"The simplified network uses a function '{name}' that neither the network "
                f"'{self.source.name}' nor the theorem declares."
            )
        return self.net.function(name, old.arity, old.known, _family=old.family, _index=old.index)

    def concrete(self, name, lam):
        existing = self.net.neural_functions.get(name)
        if existing is not None:
            if existing.known != lam:
                raise SimplificationError(
                    f"The simplified network needs a concrete function '{name}' = {lam}, but the "
                    f"network already has a function of that name."
                )
            return existing
        return self.net.function(name, 1, lam)

    def unit(self, expr):
        if expr in self.memo:
            return self.memo[expr]
        handle = self._make(expr)
        self.memo[expr] = handle
        return handle

    def _make(self, expr):
        if isinstance(expr, sympy.Symbol) and expr.name in self.inputs:
            return self.inputs[expr.name]
        if isinstance(expr, AppliedUndef):
            name = expr.func.__name__
            args = [self.unit(a) for a in expr.args]
            if is_inverse_name(name):
                return self.net.neuron(self.function(base_name(name)).inverse, *args)
            return self.net.neuron(self.function(name), *args)
        if expr.func in CONCRETE and len(expr.args) == 1:
            return self.net.neuron(self.concrete(*CONCRETE[expr.func]), self.unit(expr.args[0]))
        if isinstance(expr, sympy.Add):
            return self._sum(expr.args)
        if isinstance(expr, sympy.Mul):
            weight, rest = self._split(expr)
            if weight != 1:
                return self._sum([expr])
            return self.net.neuron(PRODUCT, *(self.unit(f) for f in rest))
        if isinstance(expr, sympy.Pow):
            return self._power(expr)
        if expr.is_number:  # a constant output (d'Alembert's f = 1): the number times one(x), and
            # one(y), ... of weight 0, so that every input stays linked (the network is a constant
            # function of them, not a network with unused inputs)
            one = self.concrete(*ONE)
            links = [self.net.neuron(one, handle) for handle in self.inputs.values()]
            return self.net.neuron(SUM, *links, weights=[_weight(expr)] + [0] * (len(links) - 1))
        raise SimplificationError(
            f"The simplified network cannot represent the expression {expr} with neurons."
        )

    def _power(self, expr):
        base, exponent = expr.args
        if exponent.is_Integer and exponent >= 2:
            b = self.unit(base)
            return self.net.neuron(PRODUCT, *([b] * int(exponent)))
        if self._is_constant(exponent) and not exponent.is_number:
            return self.unit(sympy.exp(sympy.Mul(exponent, sympy.log(base), evaluate=False)))
        if exponent.is_Rational or exponent.is_Float:  # x**-1, x**(1/2): a known power neuron
            label = str(exponent).replace("-", "m").replace("/", "_").replace(".", "p")
            power = self.concrete(f"pow_{label}", sympy.Lambda(_t, _t**exponent))
            return self.net.neuron(power, self.unit(base))
        raise SimplificationError(
            f"The simplified network cannot represent the power {expr} with neurons."
        )

    def _is_constant(self, expr):
        return not (expr.free_symbols & set(self.inputs_symbols)) and not expr.atoms(AppliedUndef)

    @property
    def inputs_symbols(self):
        return [sympy.Symbol(n) for n in self.inputs]

    def _split(self, term):
        """(weight, factors): the constant factor of a term and the rest, in order."""
        weight, rest = sympy.Integer(1), []
        for factor in sympy.Mul.make_args(term):
            if self._is_constant(factor):
                weight = weight * factor
            else:
                rest.append(factor)
        return weight, rest

    def _sum(self, terms):
        links, weights = [], []
        for term in terms:
            weight, rest = self._split(term)
            if not (weight.is_number or isinstance(weight, sympy.Symbol)):
                raise SimplificationError(
                    f"The weight {weight} of the term {term} is not a single constant; the "
                    f"network API takes one constant or one number per link."
                )
            if not rest:
                links.append(self._one())
            elif len(rest) == 1:
                links.append(self.unit(rest[0]))
            else:
                links.append(self.unit(sympy.Mul(*rest, evaluate=False)))
            weights.append(weight)
        if all(w == 1 for w in weights):
            return self.net.neuron(SUM, *links)
        return self.net.neuron(SUM, *links, weights=[_weight(w) for w in weights])

    def _one(self):
        key = ("one",)
        if key not in self.memo:
            first = next(iter(self.inputs.values()))
            self.memo[key] = self.net.neuron(self.concrete(*ONE), first)
        return self.memo[key]


def _weight(w):
    if isinstance(w, sympy.Symbol):
        return w.name
    return float(w) if not w.is_Integer else int(w)


def rebuild(source, replacements, solutions, new_functions, name=None, first=()):
    """The network equivalent to ``source`` once ``replacements`` and ``solutions`` hold.

    Parameters
    ----------
    source : Network
    replacements : dict
        Output or storing-unit name -> the single sympy expression that
        replaces its links (a storing unit's value is then that expression
        wherever the unit is used downstream).
    solutions : dict
        Function name -> ``sympy.Lambda`` (or None when the function simply
        disappears); substituted into every other link of the network.
    new_functions : dict
        Function name -> arity, or a dict with ``arity``, ``known``,
        ``family``, ``index``, for the functions the theorem introduces.
    name : str, optional
        The new network's name (default: the source's).
    first : sequence of sympy expressions, optional
        Subexpressions to make neurons for first, in this order (the layout
        of the drawing follows the creation order).

    Returns
    -------
    Network
        Same inputs (in order) and outputs (in order) as ``source``.

    Raises
    ------
    SimplificationError
        When ``source`` has other coincident intermediate units (their
        equations would be lost), or an expression cannot be written with
        neurons.
    """
    units = unit_expressions(source)
    coincident = [u for u, links in units.items() if len(links) > 1 and u not in replacements]
    if coincident:
        raise SimplificationError(
            f"The network '{source.name}' has coincident intermediate units {coincident}; "
            f"rewriting it would drop their equations. Make them outputs to simplify them."
        )
    values = {units[u][0]: expr for u, expr in replacements.items() if u in units}
    lambdas = {k: v for k, v in solutions.items() if v is not None}
    net = Network(name or source.name)
    builder = _Builder(net, source, new_functions)
    for input_name in source.input_names:
        builder.inputs[input_name] = net.input(input_name)
    for expr in first:
        builder.unit(expr)
    for out, links in link_expressions(source).items():
        if out in replacements:
            exprs = [replacements[out]]
        else:
            exprs = [substitute(link.xreplace(values), lambdas) for link in links]
        handles = []
        for expr in exprs:
            handle = builder.unit(expr)
            if handle not in handles:
                handles.append(handle)
        net.output(out, *handles)
    return net

