"""The bisymmetry equation F(F(x, y), F(u, v)) = F(F(x, u), F(y, v)): quasi-linear means.

Exchanging the middle arguments of a two-level composition of one unknown F
leaves the output unchanged.  Its continuous solutions that are strictly
monotone in each variable are the quasi-linear functions
F(x, y) = f^-1(a f(x) + b f(y) + c) of one strictly monotone f; the
simplified network has one function of one variable and three constants.
Its output, f^-1(a (a f(x) + b f(y) + c) + b (a f(u) + b f(v) + c) + c),
multiplies unknown constants by values of the unknown f; ``fn.fit`` learns
it by variable projection (:mod:`funcnets.learn.projection`): for fixed
(a, b) the residual f(z) - a^2 f(x) - a b f(y) - a b f(u) - b^2 f(v) -
c (1 + a + b) is linear in f and c.

Examples
--------
>>> from funcnets.simplify import simplify
>>> net = Bisymmetry.examples()[0]
>>> net.equations()
[Eq(F(F(x, y), F(u, v)), F(F(x, u), F(y, v)))]
>>> simplify(net).solutions["F"]
Lambda((x, y), f^-1(a*f(x) + b*f(y) + c))
"""

import sympy

from ..network import Network
from ..network.mathtext import MathText
from .base import Theorem
from .matching import (applied_unknown, fresh_invertible, fresh_name, independent, taken_names,
                       two_link_candidates)
from .rebuild import rebuild

__all__ = ["Bisymmetry"]

_x, _y = sympy.symbols("x y")


class Bisymmetry(Theorem):
    """The bisymmetry equation (Aczel 1948; Aczel 1966).

    Equation
    --------
    F(F(x, y), F(u, v)) = F(F(x, u), F(y, v))

    General solution
    ----------------
    F(x, y) = f^-1(a f(x) + b f(y) + c) with f continuous and strictly
    monotone and a, b != 0, so the output becomes
    f^-1(a (a f(x) + b f(y) + c) + b (a f(u) + b f(v) + c) + c).

    Conditions
    ----------
    x, y, u, v vary independently over an interval; F continuous and strictly
    monotone in each variable.  (f, a, b, c) is unique up to f -> p f + q
    (c -> p c + q (1 - a - b)): fix f(x_0) = 0 and f(x_1) = 1.  The composed
    output sees a^2, a b and b^2 only, so it fixes (a, b) up to a common sign:
    (-a, -b, c (1 + a + b) / (1 - a - b)) gives the same output (a + b != 1)
    with another F: the outputs do not tell the two operators apart.  The
    learner's coefficients are those of the representative with a > 0 (a
    gauge of the simplified model, like f's), and the original F is offered
    as both operators: ``fitted.function("F")`` refuses, listing them, and
    ``fitted.function("F", values={"a": v})`` with either value v of a
    (the one listed, or its negative) gives that one.

    Learning
    --------
    ``fn.fit(network, data, bases)`` (least squares, no penalty) finds (a, b)
    by variable projection: ``scipy.optimize.least_squares`` over (a, b) from
    8 starting points (a > 0), the coefficients of f and c solved linearly for each
    (a, b) under f(x_0) = 0, f(x_1) = 1; the residual is measured in the
    coordinate of f.  ``fitted.coefficients("a")``, ``("b")``, ``("c")`` give
    the constants, ``fitted.function("F", values={"a": v})`` the mean and
    ``fitted.diagnostics["projected"]`` the sign convention, the other
    representative (``"alternatives"``), the cost and the starts.  Refused, by name: a penalty or another method, a zero a or b, a
    learned f that is not monotone on the data, and data that leave (a, b)
    undetermined or at two minima of equal cost.

    Reference
    ---------
    J. Aczel, On mean values, Bull. Amer. Math. Soc. 54 (1948) 392-400 (the
    reflexive case, quasi-arithmetic means); J. Aczel, Lectures on Functional
    Equations and Their Applications, Academic Press, 1966 (bisymmetry); J.
    Aczel and J. Dhombres, Functional Equations in Several Variables,
    Cambridge University Press, 1989, Chapter 17 (bisymmetry, "mediality").
    """

    name = "bisymmetry"
    step = 3
    reference = "Aczel (1948); Aczel (1966); Aczel & Dhombres (1989, ch. 17)"

    def candidates(self, net):
        return two_link_candidates(self, net, _match)

    def apply(self, net, match):
        taken = taken_names(net)
        f_name, f, finv = fresh_invertible(taken)
        a, b, c = (sympy.Symbol(fresh_name(k, taken)) for k in ("a", "b", "c"))
        x, y, u, v = match.data["args"]
        result = finv(a * (a * f(x) + b * f(y) + c) + b * (a * f(u) + b * f(v) + c) + c)
        solution = {match.data["F"]: sympy.Lambda((_x, _y), finv(a * f(_x) + b * f(_y) + c))}
        base = x.name if isinstance(x, sympy.Symbol) else "x"
        x0, x1 = (sympy.Symbol(fresh_name(f"{base}_{k}", taken)) for k in (0, 1))
        network = rebuild(net, {match.site: result}, solution, {f_name: 1})
        return self.make_step(
            match,
            solution=solution,
            result=result,
            conditions=(
                MathText(f"${x}, {y}, {u}, {v}$ vary independently over an interval"),
                MathText(f"${match.data['F']}$ continuous and strictly monotone in each variable"),
                MathText(f"${f_name}$ continuous and strictly monotone, ${a} != 0$, ${b} != 0$; unique up "
                         f"to an affine change: fix ${f_name}({x0}) = 0$, ${f_name}({x1}) = 1$"),
                MathText(f"the output fixes $({a}, {b})$ up to a common sign (it sees ${a}**2, {a}*{b}, "
                         f"{b}**2$): the learner takes ${a} > 0$"),
            ),
            constraints=(sympy.Eq(f(x0), 0), sympy.Eq(f(x1), 1)),
            gauge={x0: None, x1: None},
            network=network,
            note=(f"Exchanging the middle arguments of '{match.site}' changes nothing: "
                  f"{match.data['F']} is a quasi-linear mean of one monotone function {f_name}."),
            admissible={f_name: "monotone"},
        )

    @classmethod
    def examples(cls):
        return [_network(), _network(names=("p", "q", "r", "s", "M", "w"), swap=True)]

    @classmethod
    def near_misses(cls):
        return [_network(label="middle not exchanged", order=(0, 3, 1, 2)),
                _network(label="two functions", other=True),
                _network(label="a repeated variable", repeated=True)]


def _match(net, left, right):
    F = applied_unknown(net, left, arity=2)
    if F is None or applied_unknown(net, right, arity=2) is not F:
        return None
    inner = [*left.args, *right.args]
    if any(applied_unknown(net, e, arity=2) is not F for e in inner):
        return None
    (x, y), (u, v) = left.args[0].args, left.args[1].args
    if right.args[0].args != (x, u) or right.args[1].args != (y, v) or not independent(x, y, u, v):
        return None
    return {"F": F.name, "args": (x, y, u, v)}


def _network(names=("x", "y", "u", "v", "F", "z"), swap=False, label="bisymmetry", order=(0, 2, 1, 3),
             other=False, repeated=False):
    """F(F(x, y), F(u, v)) = F(F(x, u), F(y, v)) built with the public API."""
    net = Network(label if label != "bisymmetry" or not swap else "user bisymmetry")
    inputs = list(net.inputs(*names[:3])) if repeated else list(net.inputs(*names[:4]))
    if repeated:
        inputs.append(inputs[0])
    F = net.function(names[4], arity=2)
    G = net.function("G", arity=2) if other else F
    x, y, u, v = inputs
    left = net.neuron(F, net.neuron(F, x, y), net.neuron(F, u, v))
    p = [inputs[k] for k in order]
    right = net.neuron(F, net.neuron(G, p[0], p[1]), net.neuron(G, p[2], p[3]))
    net.output(names[5], *((right, left) if swap else (left, right)))
    return net
