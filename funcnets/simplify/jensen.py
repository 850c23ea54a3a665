"""Jensen's equation f(w x + (1 - w) y) = w f(x) + (1 - w) f(y): affine functions.

Midpoint convexity with equality (w = 1/2) is Jensen's equation; any fixed
weight 0 < w < 1 gives the same continuous solutions, the affine functions
f(x) = c x + d, so the solved output is linear in its two constants.

Examples
--------
>>> from funcnets.simplify import simplify
>>> net = JensenEquation.examples()[0]
>>> net.equations()
[Eq(f(0.5*x + 0.5*y), 0.5*f(x) + 0.5*f(y))]
>>> simplify(net).expressions["z"]
c*(0.5*x + 0.5*y) + d
"""

import sympy

from ..network import SUM, Network
from ..network.mathtext import MathText
from .base import Theorem
from .matching import applied_unknown, fresh_name, independent, taken_names, two_link_candidates
from .rebuild import rebuild

__all__ = ["JensenEquation"]

_t = sympy.Symbol("t")


class JensenEquation(Theorem):
    """Jensen's equation (Jensen 1906; Aczel 1966).

    Equation
    --------
    f(w x + (1 - w) y) = w f(x) + (1 - w) f(y) for a fixed number 0 < w < 1
    (w = 1/2: f((x + y)/2) = (f(x) + f(y))/2)

    General solution
    ----------------
    f(x) = c x + d, so the output becomes z = c (w x + (1 - w) y) + d.

    Conditions
    ----------
    f continuous at a point (or bounded on an interval); x and y vary
    independently over an interval.  c and d are unique.

    Reference
    ---------
    J. L. W. V. Jensen, Sur les fonctions convexes et les inegalites entre les
    valeurs moyennes, Acta Math. 30 (1906) 175-193; J. Aczel, Lectures on
    Functional Equations and Their Applications, Academic Press, 1966.
    """

    name = "jensen"
    step = 3
    reference = "Jensen (1906); Aczel (1966)"

    def candidates(self, net):
        return two_link_candidates(self, net, _match)

    def apply(self, net, match):
        taken = taken_names(net)
        c, d = (sympy.Symbol(fresh_name(k, taken)) for k in ("c", "d"))
        solution = {match.data["f"]: sympy.Lambda(_t, c * _t + d)}
        result = c * match.equation.lhs.args[0] + d
        network = rebuild(net, {match.site: result}, solution, {})
        x, y = match.data["args"]
        return self.make_step(
            match,
            solution=solution,
            result=result,
            conditions=(MathText(f"${match.data['f']}$ continuous at a point (or bounded on an interval)"),
                        MathText(f"${x}$ and ${y}$ vary independently over an interval")),
            network=network,
            note=("The unknown function maps weighted means to the same weighted means of its "
                  "values: it is affine, and its two constants become link weights."),
        )

    @classmethod
    def examples(cls):
        return [_network(), _network(names=("g", "a", "b"), weight=sympy.Rational(1, 4), swap=True)]

    @classmethod
    def near_misses(cls):
        return [_network(label="weights that do not add up to one", outer_weight=sympy.Rational(1, 3)),
                _network(label="two functions", other=True),
                _network(label="weight outside (0, 1)", weight=sympy.Integer(2))]


def _match(net, left, right):
    f = applied_unknown(net, left, arity=1)
    inner = left.args[0] if f is not None else None
    if f is None or not isinstance(inner, sympy.Add) or len(inner.args) != 2:
        return None
    pairs = [a.as_coeff_Mul() for a in inner.args]  # (weight, variable)
    outer = [t.as_coeff_Mul() for t in sympy.Add.make_args(right)]
    if len(outer) != 2 or not independent(*(v for _, v in pairs)):
        return None
    weights = {v: float(w) for w, v in pairs}
    if abs(sum(weights.values()) - 1) > 1e-12 or not all(0 < w < 1 for w in weights.values()):
        return None
    for w, term in outer:
        g = applied_unknown(net, term, arity=1)
        if g is not f or term.args[0] not in weights or abs(weights[term.args[0]] - float(w)) > 1e-12:
            return None
    if {t.args[0] for _, t in outer} != set(weights):
        return None
    return {"f": f.name, "args": tuple(v for _, v in pairs)}


def _network(names=("f", "x", "y"), weight=sympy.Rational(1, 2), swap=False, label="jensen",
             outer_weight=None, other=False):
    """f(w x + (1 - w) y) = w f(x) + (1 - w) f(y) built with the public API."""
    fn_name, xn, yn = names
    net = Network(label if label != "jensen" or not swap else "user jensen")
    x, y = net.inputs(xn, yn)
    f = net.function(fn_name)
    g = net.function("g_other") if other else f
    left = net.neuron(f, net.neuron(SUM, x, y, weights=[_number(weight), _number(1 - weight)]))
    right = net.neuron(SUM, net.neuron(f, x), net.neuron(g, y),
                       weights=[_number(outer_weight if outer_weight is not None else weight),
                                _number(1 - weight)])
    net.output("z", *((right, left) if swap else (left, right)))
    return net


def _number(value):
    """A link weight: the exact rational as a float (the network stores floats)."""
    return float(value)
