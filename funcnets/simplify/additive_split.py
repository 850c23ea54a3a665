"""F(x, y) = G(x) + H(y): an unknown function of two variables that is a sum.

When a network states that an unknown F of two independent arguments equals
a sum of unknown functions of each, F is additively separable and the
network needs only G and H (functions of one variable, learnable from a
basis); G and H are unique up to a constant shared between them, which the
additive model's uniqueness condition of Step 4 fixes.

Examples
--------
>>> from funcnets.simplify import simplify
>>> net = AdditiveSplit.examples()[0]
>>> net.equations()
[Eq(F(x, y), G(x) + H(y))]
>>> result = simplify(net)
>>> result.expressions["z"], result.solutions["F"], result.constraints
(G(x) + H(y), Lambda((x, y), G(x) + H(y)), [Eq(G(x_0), 0)])
"""

import sympy

from ..network import SUM, Network
from .base import Match, Theorem
from .matching import applied_unknown, independent, two_link_matches
from .rebuild import rebuild
from ..network import PRODUCT

__all__ = ["AdditiveSplit"]

_x, _y = sympy.symbols("x y")


class AdditiveSplit(Theorem):
    """A function of two variables that is a sum of functions of each (Castillo et al. 1999).

    Equation
    --------
    F(x, y) = G(x) + H(y)

    General solution
    ----------------
    F(x, y) = G(x) + H(y) for any G and H; the output becomes z = G(x) + H(y)
    and F leaves the network.  (G, H) and (G + k, H - k) give the same F.

    Conditions
    ----------
    x and y vary independently; F appears only at this output.  The constant
    k is fixed by the additive model's uniqueness condition (Step 4,
    additive_uniqueness: G(x_0) = 0).

    Reference
    ---------
    E. Castillo, A. Cobo, J. M. Gutierrez, R. E. Pruneda, Functional Networks
    with Applications, Kluwer, 1999 (separable and additive functional
    networks); E. Castillo, A. Iglesias, R. Ruiz-Cobo, Functional Equations in
    Applied Sciences, Elsevier, 2005.
    """

    name = "additive_split"
    step = 3
    reference = "Castillo, Cobo, Gutierrez & Pruneda (1999); Castillo, Iglesias & Ruiz-Cobo (2005)"

    def candidates(self, net):
        for site, equation, found in two_link_matches(net, _match):
            yield Match(self.name, site.name, equation, found)

    def apply(self, net, match):
        F, G, H = match.data["names"]
        x, y = match.data["args"]
        g, h = sympy.Function(G), sympy.Function(H)
        result = g(x) + h(y)
        solution = {F: sympy.Lambda((_x, _y), g(_x) + h(_y))}
        network = rebuild(net, {match.site: result}, solution, {})
        return self.make_step(
            match,
            solution=solution,
            result=result,
            conditions=(f"{x} and {y} vary independently",
                        f"({G}, {H}) unique up to ({G} + k, {H} - k): fixed in Step 4"),
            network=network,
            note=(f"Both links of '{match.site}' must agree for all {x}, {y}: the function of two "
                  f"variables {F} is the sum of {G} and {H}, and leaves the network."),
        )

    @classmethod
    def examples(cls):
        return [_network(), _network(("Q", "p", "q"), inputs=("a", "b"), swap=True)]

    @classmethod
    def near_misses(cls):
        return [_network(label="product", op="product"), _network(label="same function", same=True),
                _network(label="shared variable", shared=True)]


def _match(net, left, right):
    F = applied_unknown(net, left, arity=2)
    terms = sympy.Add.make_args(right)
    if F is None or len(terms) != 2:
        return None
    x, y = left.args
    if not independent(x, y):
        return None
    by_arg = {}
    for term in terms:
        g = applied_unknown(net, term, arity=1)
        if g is None or g is F:
            return None
        by_arg[term.args[0]] = g.name
    if set(by_arg) != {x, y} or by_arg[x] == by_arg[y]:
        return None
    return {"names": (F.name, by_arg[x], by_arg[y]), "args": (x, y)}


def _network(names=("F", "G", "H"), inputs=("x", "y"), swap=False, label="split", op="sum",
             same=False, shared=False):
    """F(x, y) = G(x) + H(y) built with the public API."""
    net = Network(label if label != "split" or not swap else "user split")
    x, y = (net.input(inputs[0]),) * 2 if shared else net.inputs(*inputs)
    if swap:
        x, y = y, x
    F = net.function(names[0], arity=2)
    G = net.function(names[1])
    H = G if same else net.function(names[2])
    right = net.neuron(SUM if op == "sum" else PRODUCT, net.neuron(G, x), net.neuron(H, y))
    left = net.neuron(F, x, y)
    net.output("z", *((right, left) if swap else (left, right)))
    return net
