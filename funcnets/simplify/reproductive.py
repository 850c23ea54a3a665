"""Reproductive families F(x, s + t) = F(x, s) F(x, t): exponentials with a rate per x.

A family of functions of x indexed by a parameter s is reproductive when
adding parameters multiplies the functions, as the characteristic
functions of the Poisson, gamma or normal laws do under convolution.  For
each fixed x it is Cauchy's exponential equation in s, so F(x, s) =
exp(s g(x)) with one unknown function g of x; the solved output
exp((s + t) g(x)) is learned linearly in log scale.

Examples
--------
>>> from funcnets.simplify import simplify
>>> net = ReproductiveFamily.examples()[0]
>>> net.equations()
[Eq(F(x, s + t), F(x, s)*F(x, t))]
>>> simplify(net).expressions["z"]
exp((s + t)*g(x))
"""

import sympy

from ..network import PRODUCT, SUM, Network
from ..network.mathtext import MathText
from .base import Theorem
from .matching import applied_unknown, fresh_name, independent, taken_names, two_link_candidates
from .rebuild import rebuild

__all__ = ["ReproductiveFamily"]

_x, _s = sympy.symbols("x s")


class ReproductiveFamily(Theorem):
    """Reproductive families: Cauchy's exponential equation with a parameter (Aczel 1966).

    Equation
    --------
    F(x, s + t) = F(x, s) F(x, t) (the parameter may be the first argument:
    F(s + t, x) = F(s, x) F(t, x))

    General solution
    ----------------
    F(x, s) = exp(s g(x)) with g an arbitrary function of x, so the output
    becomes z = exp((s + t) g(x)).

    Conditions
    ----------
    F(x, s) continuous in s for each x and never zero (for an x where
    F(x, s) = 0 somewhere, F(x, .) = 0 identically); s and t vary
    independently over an interval containing 0, independently of x.
    g is unique.

    Reference
    ---------
    J. Aczel, Lectures on Functional Equations and Their Applications,
    Academic Press, 1966 (Cauchy's exponential equation, solved for each
    value of a parameter); E. Castillo and M. R. Ruiz-Cobo, Functional
    Equations in Science and Engineering, Marcel Dekker, 1992 (reproductive
    families of distributions).
    """

    name = "reproductive_family"
    step = 3
    reference = "Aczel (1966); Castillo & Ruiz-Cobo (1992)"

    def candidates(self, net):
        return two_link_candidates(self, net, _match)

    def apply(self, net, match):
        taken = taken_names(net)
        g = sympy.Function(fresh_name("g", taken))
        x, s, t = match.data["args"]
        position = match.data["position"]
        args = (_x, _s) if position == 1 else (_s, _x)
        solution = {match.data["F"]: sympy.Lambda(args, sympy.exp(_s * g(_x)))}
        result = sympy.exp((s + t) * g(x))
        network = rebuild(net, {match.site: result}, solution, {g.__name__: 1})
        F = match.data["F"]
        return self.make_step(
            match, solution=solution, result=result, network=network,
            conditions=(MathText(f"${F}$ continuous in its parameter and never zero"),
                        MathText(f"${s}$ and ${t}$ vary independently over an interval containing 0, "
                                 f"independently of ${x}$")),
            note=(f"For each {x}, adding the parameters multiplies the values: {F} is an "
                  f"exponential in the parameter whose rate {g.__name__}({x}) is the one "
                  "unknown function left."),
        )

    @classmethod
    def examples(cls):
        return [_network(), _network(names=("u", "a", "b", "Phi", "w"), swap=True, first=True)]

    @classmethod
    def near_misses(cls):
        return [_network(label="sum on the right", right="sum"),
                _network(label="two functions", other=True),
                _network(label="another x on the right", shifted=True)]


def _match(net, left, right):
    """``{"F", "args": (x, s, t), "position"}`` when left = F(x, s + t) and right = F(x, s) F(x, t)."""
    F = applied_unknown(net, left, arity=2)
    factors = sympy.Mul.make_args(right)
    if F is None or len(factors) != 2 or any(applied_unknown(net, g, arity=2) is not F for g in factors):
        return None
    for p in (1, 0):
        x = left.args[1 - p]
        if any(g.args[1 - p] != x for g in factors):
            continue
        s, t = (g.args[p] for g in factors)
        if left.args[p] == s + t and isinstance(left.args[p], sympy.Add) and independent(x, s, t):
            return {"F": F.name, "args": (x, s, t), "position": p}
    return None


def _network(names=("x", "s", "t", "F", "z"), swap=False, first=False, label=None, right="product",
             other=False, shifted=False):
    """F(x, s + t) = F(x, s) F(x, t) built with the public API (``first``: F(s, x))."""
    xn, sn, tn, Fn, out = names
    net = Network(label or ("user reproductive" if swap else "reproductive"))
    x, s, t = net.inputs(xn, sn, tn)
    y = net.input("y") if shifted else x
    F = net.function(Fn, arity=2)
    G = net.function("G", arity=2) if other else F

    def apply(function, point, parameter):
        return net.neuron(function, *((parameter, point) if first else (point, parameter)))

    left = apply(F, x, net.neuron(SUM, s, t))
    op = PRODUCT if right == "product" else SUM
    other_link = net.neuron(op, apply(F, x, s), apply(G, y, t))
    net.output(out, *((other_link, left) if swap else (left, other_link)))
    return net
