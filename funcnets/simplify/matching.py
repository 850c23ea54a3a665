"""Structural matching helpers shared by the theorems.

Theorems look at the *shape* of the sympy expressions of a network's links,
never at the names or the provenance of the network: a term is "an unknown
univariate function applied to something", a link is "a sum of products",
two arguments are "independent" when they share no input.  Arguments may be
inputs or whole expressions computed upstream (``f(h(x))`` has argument
``h(x)``), so extra neurons before the matched part do not get in the way.

A :class:`Site` is a unit with coincident links: its links must agree, so
each extra link gives one functional equation.

Examples
--------
>>> import sympy
>>> x, y = sympy.symbols("x y")
>>> independent(x, y), independent(x + y, x)
(True, False)
>>> natural_key("f_10") > natural_key("f_9")
True
"""

import contextlib
import contextvars
import re
from dataclasses import dataclass

import sympy
from sympy.core.function import AppliedUndef
from ..network.families import FamilyRelations
from ..network.functions import inverse_name
from .base import Match

__all__ = [
    "Site",
    "sites",
    "function_of",
    "applied_unknown",
    "applied_known",
    "independent",
    "natural_key",
    "fresh_name",
    "fresh_invertible",
    "constrained_functions",
    "taken_names",
    "input_position",
    "uses_of",
    "product_pairs",
    "link_expressions",
    "unit_expressions",
    "memoized",
    "two_link_matches",
    "two_link_candidates",
]

_MEMO = contextvars.ContextVar("funcnets_simplify_expressions", default=None)


@contextlib.contextmanager
def memoized():
    """Within this block, :func:`link_expressions` computes each network's expressions once.

    :func:`funcnets.simplify` wraps a whole run in it: every theorem scans
    the same network, and the networks are not modified while it runs.
    """
    token = _MEMO.set({})
    try:
        yield
    finally:
        _MEMO.reset(token)


def link_expressions(net):
    """``net.expressions()``, computed once per network inside :func:`memoized`.

    Tensor neurons stay indexed (one ``sympy.Sum``, see
    :mod:`funcnets.network.families`): the theorems that concern them read
    the graph, and no other theorem applies to them.
    """
    memo = _MEMO.get()
    if memo is None:
        return net.expressions(indexed="tensors")
    if id(net) not in memo:
        memo[id(net)] = (net, net.expressions(indexed="tensors"))  # holding net keeps its id unique
    return memo[id(net)][1]


@dataclass(frozen=True)
class Site:
    """A unit with several coincident links: ``name`` and the sympy ``links``."""

    name: str
    links: tuple

    def equation(self, k=1):
        """The equation "first link = link k" at this site."""
        return sympy.Eq(self.links[0], self.links[k], evaluate=False)


def sites(net, n_links=None):
    """Yield a :class:`Site` for every output or storing unit of ``net`` with coincident links.

    Outputs first, then intermediate storing units; only those with exactly
    ``n_links`` links when it is given.
    """
    def wanted(count):
        return count >= 2 and (n_links is None or count == n_links)

    if not any(wanted(len(sources)) for sources in net._links.values()):
        return  # no coincident links: nothing to build
    for name, links in link_expressions(net).items():
        if wanted(len(links)):
            yield Site(name, tuple(links))
    for name, links in unit_expressions(net).items():
        if len(links) >= 2 and (n_links is None or len(links) == n_links):
            yield Site(name, tuple(links))


def unit_expressions(net):
    """For each intermediate storing unit, the sympy expression of each link into it."""
    memo = _MEMO.get()
    key = ("units", id(net))
    if memo is not None and key in memo:
        return memo[key][1]
    out = {name: [net.expression(src, indexed="tensors") for src in sources]
           for name, sources in net.units.items()}
    if memo is not None:
        memo[key] = (net, out)
    return out


def two_link_matches(net, match):
    """Yield ``(site, equation, data)`` where ``match(net, one_link, other_link)`` finds a form.

    Each site with two coincident links is tried both ways round (the first
    way that matches wins); ``data`` is what ``match`` returned, and the
    equation reads ``one_link = other_link`` in that order.
    """
    for site in sites(net, n_links=2):
        for left, right in (site.links, site.links[::-1]):
            found = match(net, left, right)
            if found is not None:
                yield site, sympy.Eq(left, right, evaluate=False), found
                break


def two_link_candidates(theorem, net, match):
    """Yield a :class:`~funcnets.simplify.base.Match` of ``theorem`` wherever ``match`` finds a form.

    The ``candidates`` of a theorem of one equation between two coincident
    links (:func:`two_link_matches`).
    """
    for site, equation, found in two_link_matches(net, match):
        yield Match(theorem.name, site.name, equation, found)


def function_of(net, expr):
    """Return the NeuralFunction applied at the top of ``expr``, or None.

    Inverses (sympy name ``"f^-1"``) are not returned: a theorem that needs an
    inverse asks for it explicitly.
    """
    if not isinstance(expr, AppliedUndef):
        return None
    return net.neural_functions.get(expr.func.__name__)


def applied_unknown(net, expr, arity=None):
    """The unknown NeuralFunction applied at the top of ``expr`` (of ``arity``), or None."""
    fn = function_of(net, expr)
    if fn is None or not fn.is_unknown:
        return None
    if arity is not None and len(expr.args) != arity:
        return None
    return fn


def applied_known(net, expr, arity=None):
    """The given or concrete NeuralFunction applied at the top of ``expr``, or None."""
    fn = function_of(net, expr)
    if fn is None or fn.is_unknown:
        return None
    if arity is not None and len(expr.args) != arity:
        return None
    return fn


def independent(*exprs):
    """True when every expression depends on some input and no two share an input.

    Functional equations hold for all values of their variables; when the
    variables are expressions computed upstream they can only vary freely if
    they are built from disjoint sets of inputs.
    """
    seen = set()
    for expr in exprs:
        free = sympy.sympify(expr).free_symbols
        if not free or free & seen:
            return False
        seen |= free
    return True


def natural_key(name):
    """Sort key that orders ``f_2`` before ``f_10``."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", str(name))]


def taken_names(net):
    """Every name already used in ``net``: units, functions and constants (a new set)."""
    names = set(net._kinds)  # inputs, outputs, neurons and storing units
    names.update(net._functions)
    names.update(str(c) for c in net.constants)
    return names


def constrained_functions(relations):
    """The names of the functions applied in ``relations`` (a sequence of sympy relations).

    A :class:`~funcnets.network.families.FamilyRelations` (the constraints
    of a step taken at family level) answers without writing its relations
    out.

    >>> x = sympy.Symbol("x")
    >>> f, g = sympy.Function("f"), sympy.Function("g")
    >>> sorted(constrained_functions([sympy.Eq(f(x), 0), sympy.Eq(g(f(x)), 1)]))
    ['f', 'g']
    """
    if isinstance(relations, FamilyRelations):
        return set(relations.functions)
    names = set()
    for rel in relations:
        names |= {f.func.__name__ for f in sympy.sympify(rel).atoms(AppliedUndef)}
    return names


def fresh_name(base, taken):
    """``base`` if it is free, else ``base_1``, ``base_2``, ... ; records the choice in ``taken``.

    >>> taken = {"f", "f_1"}
    >>> fresh_name("f", taken), fresh_name("f", taken), fresh_name("g", taken)
    ('f_2', 'f_3', 'g')
    """
    name, k = base, 0
    while name in taken:
        k += 1
        name = f"{base}_{k}"
    taken.add(name)
    return name


def fresh_invertible(taken, base="f"):
    """A new invertible function of a solution: ``(name, f, f^-1)`` (sympy function classes).

    >>> name, f, finv = fresh_invertible({"f"})
    >>> name, finv(f(1))
    ('f_1', f_1^-1(f_1(1)))
    """
    name = fresh_name(base, taken)
    return name, sympy.Function(name), sympy.Function(inverse_name(name))


def input_position(net, expr):
    """Position of the first input ``expr`` depends on, in ``net.input_names`` order."""
    order = {name: k for k, name in enumerate(net.input_names)}
    free = [order.get(s.name, len(order)) for s in sympy.sympify(expr).free_symbols]
    return min(free, default=len(order))


def uses_of(net, name):
    """How many neurons of ``net`` apply the function ``name`` (or its inverse)."""
    count = 0
    for neuron in net.neurons.values():
        fn = neuron.function
        base = getattr(fn, "function", fn)
        if getattr(base, "name", None) == name:
            count += 1
    return count


def product_pairs(link):
    """Split a link into terms ``a(u) * b(v)`` of two univariate applications.

    Returns a list of pairs ``((a_expr, u), (b_expr, v))`` or None when some
    term has another shape (a coefficient, one factor, three factors, a
    multivariate function).  Factors keep no particular order: callers sort
    them by argument.
    """
    pairs = []
    for term in sympy.Add.make_args(link):
        factors = sympy.Mul.make_args(term)
        if len(factors) != 2:
            return None
        if not all(isinstance(f, AppliedUndef) and len(f.args) == 1 for f in factors):
            return None
        pairs.append(tuple((f, f.args[0]) for f in factors))
    return pairs
