"""The translation equation F(F(x, s), t) = F(x, s + t): a one-parameter flow.

A network that applies an unknown F of two arguments twice, once with the
time steps s and t one after the other and once with their sum, states the
translation equation.  Its continuous solutions (with F(x, 0) = x and F
strictly monotone in the time) are the flows F(x, s) = f^-1(f(x) + s) of one
strictly monotone function f; the simplified output is learned linearly from
``f(x) + s + t - f(u) = 0``, the level of f fixed by f(x_0) = 0.

Examples
--------
>>> from funcnets.simplify import simplify
>>> net = TranslationEquation.examples()[0]
>>> net.equations()
[Eq(F(F(x, s), t), F(x, s + t))]
>>> result = simplify(net)
>>> result.expressions["u"], result.solutions["F"]
(f^-1(s + t + f(x)), Lambda((x, y), f^-1(y + f(x))))
"""

import sympy

from ..network import SUM, Network
from ..network.mathtext import MathText
from .base import Theorem
from .matching import (applied_unknown, fresh_invertible, fresh_name, independent, taken_names,
                       two_link_candidates)
from .rebuild import rebuild

__all__ = ["TranslationEquation"]

_x, _y = sympy.symbols("x y")


class TranslationEquation(Theorem):
    """The translation equation (Aczel 1966; Aczel and Dhombres 1989).

    Equation
    --------
    F(F(x, s), t) = F(x, s + t)

    General solution
    ----------------
    F(x, s) = f^-1(f(x) + s) with f continuous and strictly monotone, so the
    output becomes u = f^-1(f(x) + s + t).

    Conditions
    ----------
    x, s and t vary independently (s and t over an interval containing 0);
    F continuous, F(x, 0) = x, and F strictly monotone in its second
    argument.  f is unique up to an additive constant (the time scale is
    fixed by s): fix f(x_0) = 0.

    Reference
    ---------
    J. Aczel, Lectures on Functional Equations and Their Applications,
    Academic Press, 1966 (the translation equation); J. Aczel and J. Dhombres,
    Functional Equations in Several Variables, Cambridge University Press,
    1989.
    """

    name = "translation_equation"
    step = 3
    reference = "Aczel (1966); Aczel & Dhombres (1989)"

    def candidates(self, net):
        return two_link_candidates(self, net, _match)

    def apply(self, net, match):
        taken = taken_names(net)
        f_name, f, finv = fresh_invertible(taken)
        x, s, t = match.data["args"]
        result = finv(sympy.Add(f(x), s, t))
        solution = {match.data["F"]: sympy.Lambda((_x, _y), finv(f(_x) + _y))}
        base = x.name if isinstance(x, sympy.Symbol) else "x"
        x0 = sympy.Symbol(fresh_name(f"{base}_0", taken))
        network = rebuild(net, {match.site: result}, solution, {f_name: 1})
        return self.make_step(
            match,
            solution=solution,
            result=result,
            conditions=(
                MathText(f"${x}, {s}, {t}$ vary independently"),
                MathText(f"${match.data['F']}$ continuous, ${match.data['F']}({x}, 0) = {x}$, strictly "
                         "monotone in its second argument"),
                MathText(f"${f_name}$ continuous and strictly monotone, unique up to an additive "
                         f"constant: fix ${f_name}({x0}) = 0$"),
            ),
            constraints=(sympy.Eq(f(x0), 0),),
            gauge={x0: None},
            network=network,
            note=(
                f"The links of '{match.site}' move {x} by {s} then {t}, and by {s} + {t}: "
                f"{match.data['F']} is a flow, a translation by the time in the coordinate "
                f"{f_name}."
            ),
            admissible={f_name: "monotone"},
        )

    @classmethod
    def examples(cls):
        return [_network(), _network(names=("p", "a", "b", "Phi", "v"), swap=True)]

    @classmethod
    def near_misses(cls):
        return [_network(label="time difference", inner="difference"),
                _network(label="two functions", other=True),
                _network(label="arguments swapped", swapped=True)]


def _match(net, left, right):
    """``{"F", "args": (x, s, t)}`` when left = F(F(x, s), t) and right = F(x, s + t)."""
    F = applied_unknown(net, left, arity=2)
    if F is None:
        return None
    inner, t = left.args
    if applied_unknown(net, inner, arity=2) is not F:
        return None
    x, s = inner.args
    if applied_unknown(net, right, arity=2) is not F or right.args[0] != x:
        return None
    total = right.args[1]
    if not isinstance(total, sympy.Add) or set(total.args) != {s, t} or len(total.args) != 2:
        return None
    if not independent(x, s, t):
        return None
    return {"F": F.name, "args": (x, s, t)}


def _network(names=("x", "s", "t", "F", "u"), swap=False, label="translation",
             inner="sum", other=False, swapped=False):
    """F(F(x, s), t) = F(x, s + t) built with the public API."""
    xn, sn, tn, Fn, out = names
    net = Network(label if label != "translation" or not swap else "user translation")
    x, s, t = net.inputs(xn, sn, tn)
    F = net.function(Fn, arity=2)
    G = net.function("G", arity=2) if other else F
    total = net.neuron(SUM, s, t, weights=[1, -1] if inner == "difference" else None)
    left = net.neuron(F, net.neuron(F, x, s), t)
    right = net.neuron(G, *((total, x) if swapped else (x, total)))
    net.output(out, *((right, left) if swap else (left, right)))
    return net
