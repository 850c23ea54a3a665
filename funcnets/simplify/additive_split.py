"""F(x, y) = G(x) + H(y): an unknown function of two or more variables that is a sum.

When a network states that an unknown F of n >= 2 independent arguments
equals a sum of distinct unknown functions of each, F is additively
separable and the network needs only the functions of one variable
(learnable from a basis); they are unique up to constants that add up to
zero, which the additive model's uniqueness condition of Step 4 fixes.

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
from ..network.mathtext import MathText
from .base import Theorem
from .matching import applied_unknown, independent, two_link_candidates
from .rebuild import rebuild
from ..network import PRODUCT

__all__ = ["AdditiveSplit"]

_x, _y = sympy.symbols("x y")


class AdditiveSplit(Theorem):
    """A function of several variables that is a sum of functions of each (Castillo et al. 1999).

    Equation
    --------
    F(x, y) = G(x) + H(y); in n >= 2 variables F(x_1, ..., x_n) = G_1(x_1)
    + ... + G_n(x_n), the G_i distinct

    General solution
    ----------------
    F(x, y) = G(x) + H(y) for any G and H; the output becomes z = G(x) + H(y)
    and F leaves the network.  (G, H) and (G + k, H - k) give the same F
    (n variables: F = G_1(x_1) + ... + G_n(x_n), the G_i unique up to
    constants k_i with k_1 + ... + k_n = 0).

    Conditions
    ----------
    x and y (x_1, ..., x_n) vary independently; F appears only at this
    output.  The constants are fixed by the additive model's uniqueness
    condition (Step 4, additive_uniqueness: G(x_0) = 0, one such condition
    for each of the first n - 1 functions).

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
        return two_link_candidates(self, net, _match)

    def apply(self, net, match):
        F, parts = match.data["names"][0], match.data["names"][1:]
        args = match.data["args"]
        functions = [sympy.Function(g) for g in parts]
        result = sympy.Add(*(g(a) for g, a in zip(functions, args)))
        dummies = sympy.symbols(f"x_1:{len(args) + 1}") if len(args) > 2 else (_x, _y)
        solution = {F: sympy.Lambda(dummies, sympy.Add(*(g(d) for g, d in zip(functions, dummies))))}
        network = rebuild(net, {match.site: result}, solution, {})
        names = ", ".join(parts)
        variables = ", ".join(str(a) for a in args)
        return self.make_step(
            match,
            solution=solution,
            result=result,
            conditions=(MathText(f"${variables}$ vary independently"),
                        MathText(f"$({names})$ unique up to constants that add up to zero: fixed in Step 4")),
            network=network,
            note=(f"Both links of '{match.site}' must agree for all {variables}: the function of "
                  f"{len(args)} variables {F} is the sum of {names}, and leaves the network."),
        )

    @classmethod
    def examples(cls):
        return [_network(), _network(("Q", "p", "q"), inputs=("a", "b"), swap=True),
                _network(("Psi", "u", "v", "w"), inputs=("c", "a", "b"), swap=True)]

    @classmethod
    def near_misses(cls):
        return [_network(label="product", op="product"), _network(label="same function", same=True),
                _network(label="shared variable", shared=True),
                _network(("F", "G", "H", "K"), label="a variable without its function", missing=True)]


def _match(net, left, right):
    F = applied_unknown(net, left)
    terms = sympy.Add.make_args(right)
    if F is None or F.arity < 2 or len(terms) != F.arity or not independent(*left.args):
        return None
    by_arg = {}
    for term in terms:
        g = applied_unknown(net, term, arity=1)
        if g is None or g is F:
            return None
        by_arg[term.args[0]] = g.name
    if set(by_arg) != set(left.args) or len(set(by_arg.values())) != len(by_arg):
        return None
    return {"names": (F.name, *(by_arg[a] for a in left.args)), "args": tuple(left.args)}


def _network(names=("F", "G", "H"), inputs=("x", "y"), swap=False, label="split", op="sum",
             same=False, shared=False, missing=False):
    """F(x, y) = G(x) + H(y) (one function of one variable more per input) built with the public API.

    ``missing`` leaves the last variable's function out of the sum; ``swap`` reverses the
    order of the variables in the links and puts the sum first.
    """
    net = Network(label if label != "split" or not swap else "user split")
    inputs = (*inputs, "w") if missing else inputs
    variables = [net.input(inputs[0])] * 2 if shared else list(net.inputs(*inputs))
    if swap:
        variables = variables[::-1]
    F = net.function(names[0], arity=len(variables))
    parts = [net.function(names[1])]
    for name in names[2:len(variables) + 1]:
        parts.append(parts[0] if same else net.function(name))
    terms = [net.neuron(g, v) for g, v in zip(parts, variables[:len(variables) - missing])]
    right = net.neuron(SUM if op == "sum" else PRODUCT, *terms)
    left = net.neuron(F, *variables)
    net.output("z", *((right, left) if swap else (left, right)))
    return net
