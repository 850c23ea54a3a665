"""Run the theorems again on what a substitution leaves: generalize its known terms, then specialize.

A theorem that solves one equation of a chained system substitutes its
solution into the others, and what is left may no longer match any theorem:
Cauchy's ``g(x + y) = g(x) + g(y)`` gives ``g(t) = c t``, and the Pexider
equation ``f(x + y) = g(x) + h(y)`` beside it becomes ``f(x + y) = c x +
h(y)``, which Pexider's pattern (three unknown functions) does not match.

:func:`generalized_step` solves such an equation by the method of
generalizing and specializing:

1. every additive term of a side that holds no unknown function and depends
   on exactly one input (``c x``) is replaced by a new unknown function of
   that input (``G(x)``), and the theorems run on that equation alone (its
   network: :func:`funcnets.simplify.equation.equation_network`);
2. the general solution found must give every new function back as the term
   it replaced, for every value of its argument (``G(t) = a + C t`` with
   ``G(t) = c t``: ``a = 0``, ``C = c``): the theorem's free constants are
   solved for from that identity (sympy, checked symbolically); where no
   choice satisfies it the equation has no solution of that family and the
   step is declined;
3. the specialized solutions of the original functions (``f(t) = c t + d``,
   ``h(t) = c t + d``) replace the equation's links, as a theorem's do.

The step is recorded under the inner theorem's name with `` (generalized)``,
its equation the one left by the substitution, its conditions and reference
those of the inner theorem.

Examples
--------
>>> import funcnets as fn
>>> net = fn.Network("chained")
>>> x, y = net.inputs("x", "y")
>>> f, g, h = net.function("f"), net.function("g"), net.function("h")
>>> s = net.neuron(fn.SUM, x, y)
>>> _ = net.output("u", net.neuron(g, s), net.neuron(fn.SUM, net.neuron(g, x), net.neuron(g, y)))
>>> _ = net.output("v", net.neuron(f, s), net.neuron(fn.SUM, net.neuron(g, x), net.neuron(h, y)))
>>> result = fn.simplify(net)
>>> [step.theorem for step in result.steps], result.unsolved
(['cauchy_additive', 'pexider_additive (generalized)'], ())
>>> result.solutions["f"], result.solutions["h"]
(Lambda(t, c*t + d), Lambda(t, c*t + d))
"""

import sympy
from sympy.core.function import AppliedUndef

from ..errors import FuncNetError
from ..network.functions import base_name
from .base import Step
from .equation import equation_network
from .matching import fresh_name, taken_names
from .rebuild import rebuild, substitute

__all__ = ["generalized_step", "SAMPLE_POINTS"]

#: Values of the argument at which a specialization's identity is first solved (then checked symbolically).
SAMPLE_POINTS = (0, 1, 2, 3, -1, sympy.Rational(1, 2))

_T = sympy.Symbol("t")


def generalized_step(net, run):
    """The first step that solves an equation of ``net`` once its known terms are generalized, or None.

    ``run(network)`` simplifies a network with the Step-3 theorems and
    returns its :class:`~funcnets.simplify.result.Simplification`.
    """
    inputs = {sympy.Symbol(n) for n in net.input_names}
    unknown = {name for name, func in net.neural_functions.items() if func.is_unknown}
    for site, links in net.expressions().items():
        if len(links) != 2:
            continue
        step = _solve(net, site, sympy.Eq(*links), inputs, unknown, run)
        if step is not None:
            return step
    return None


def _solve(net, site, equation, inputs, unknown, run):
    taken = taken_names(net)
    known = {}  # new function name -> (variable, the term it stands for)

    def general(side):
        terms = []
        for term in sympy.Add.make_args(side):
            variables = term.free_symbols & inputs
            if not _has_unknown(term, unknown) and len(variables) == 1:
                var = next(iter(variables))
                name = fresh_name("G", taken | set(known))
                known[name] = (var, term)
                term = sympy.Function(name)(var)
            terms.append(term)
        return sympy.Add(*terms)

    generalized = sympy.Eq(general(equation.lhs), general(equation.rhs))
    if not known:
        return None
    try:
        inner = run(equation_network(generalized, name=f"{net.name}: {site} generalized"))
    except FuncNetError:
        return None
    if not inner.applied or inner.unsolved or not all(name in inner.solutions for name in known):
        return None
    solutions = _renamed(inner.solutions, net, known)
    fixed = _specialize(solutions, known)
    if fixed is None:
        return None
    solutions = {name: sympy.Lambda(lam.variables, lam.expr.xreplace(fixed))
                 for name, lam in solutions.items() if name not in known}
    original = {a.func.__name__ for a in equation.atoms(AppliedUndef)} & unknown
    if not original <= set(solutions) or any(lam.expr.atoms(AppliedUndef) for lam in solutions.values()):
        return None  # the solution names new functions: a theorem's own step, not this one's
    result = sympy.expand(substitute(equation.lhs, solutions))
    if sympy.simplify(result - substitute(equation.rhs, solutions)) != 0:
        return None
    try:
        network = rebuild(net, {site: result}, solutions, {})
    except FuncNetError:
        return None
    first = next(s for s in inner.steps if s.step == 3)
    return Step(theorem=f"{first.theorem} (generalized)", site=site, equation=equation,
                solution=solutions, result=result, conditions=first.conditions,
                reference=first.reference, network=network,
                note=(f"No theorem matched {equation}; with its known terms "
                      f"{', '.join(str(t) for _, t in known.values())} taken as unknown functions "
                      f"({', '.join(known)}), {first.theorem} solved it, and its general solution "
                      "was specialized to give those terms back."))


def _has_unknown(expr, unknown):
    return any(base_name(a.func.__name__) in unknown for a in expr.atoms(AppliedUndef))


def _renamed(solutions, net, known):
    """The inner solutions with their free constants renamed apart from ``net``'s names."""
    taken = taken_names(net) | {str(s) for _, t in known.values() for s in t.free_symbols}
    free = set()
    for lam in solutions.values():
        free |= lam.expr.free_symbols - set(lam.variables)
    swap = {s: sympy.Symbol(fresh_name(s.name, taken)) for s in sorted(free, key=str) if s.name in taken}
    return {name: sympy.Lambda(lam.variables, lam.expr.xreplace(swap)) for name, lam in solutions.items()}


def _specialize(solutions, known):
    """Values of the solutions' free constants for which each new function is its term, or None."""
    outer = {s for _, t in known.values() for s in t.free_symbols}
    free = set()
    for name in known:
        lam = solutions[name]
        free |= lam.expr.free_symbols - set(lam.variables) - outer
    identities = []
    for name, (var, term) in known.items():
        lam = solutions[name]
        identities.append(lam(_T) - term.xreplace({var: _T}))
    equations = [e.xreplace({_T: p}) for e in identities for p in SAMPLE_POINTS]
    try:
        found = sympy.solve(equations, sorted(free, key=str), dict=True) if free else [{}]
    except (NotImplementedError, TypeError, ValueError):
        # sympy cannot solve these identities for the constants (its NotImplementedError says so):
        # no specialization is found, and the caller leaves the equation unsolved, saying so
        return None
    for fixed in found:
        if all(sympy.simplify(e.xreplace(fixed)) == 0 for e in identities):
            return fixed
    return None
