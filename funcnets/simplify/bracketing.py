"""Generalized associativity for any two bracketings of four or more inputs.

Two trees of unknown functions of two arguments, over the same inputs in the
same order, feed one output: ``F(G(x_1, x_2), H(x_3, x_4)) = K(L(x_1, M(x_2, x_3)), x_4)``
and every other pair of bracketings.  When the trees share no grouping (no
inner node of one combines exactly the inputs of an inner node of the other),
the coincidence is an irreducible balanced identity, and its continuous,
strictly monotone solutions make the output additive inside one monotone
function, ``z = k^-1(f_1(x_1) + ... + f_n(x_n))``, as for the serial network
(:mod:`.serial`, the two combs, registered before this theorem) and for
three inputs (generalized associativity).  Trees that share a grouping are
declined: the shared part may then be any function.

Examples
--------
>>> from funcnets.simplify import simplify
>>> net = BracketedAssociativity.examples()[0]
>>> net.equations()
[Eq(F(G(x_1, x_2), H(x_3, x_4)), K(L(x_1, M(x_2, x_3)), x_4))]
>>> simplify(net).expressions["z"]
k^-1(f_1(x_1) + f_2(x_2) + f_3(x_3) + f_4(x_4))
"""

import sympy

from ..network import Network
from .base import Theorem
from .matching import applied_unknown, independent, two_link_candidates
from .serial import MIN_INPUTS, sum_inside_k

__all__ = ["BracketedAssociativity"]

_x, _y = sympy.symbols("x y")


class BracketedAssociativity(Theorem):
    """Generalized associativity for any two bracketings (Aczel, Belousov and Hosszu 1960; Belousov 1966).

    Equation
    --------
    T_1(x_1, ..., x_n) = T_2(x_1, ..., x_n), n >= 4: two different binary
    trees of unknown functions of two arguments (2 (n - 1) functions, all
    distinct) over the same inputs in the same order, with no grouping in
    common (no inner node of T_1 takes exactly the inputs of an inner node
    of T_2), e.g. F(G(x_1, x_2), H(x_3, x_4)) = K(L(x_1, M(x_2, x_3)), x_4)

    General solution
    ----------------
    Every node N with children c, d: N(x, y) = phi_N^-1(phi_c(x) + phi_d(y)),
    where phi of the i-th input is f_i, phi of both roots is k and phi of
    every inner node is a new monotone function; so the output becomes
    z = k^-1(f_1(x_1) + ... + f_n(x_n)).

    Conditions
    ----------
    Every node function continuous and strictly monotone in each variable on
    real intervals; x_1, ..., x_n vary independently.  k and the inner phi_N
    are continuous and strictly monotone; the inner phi_N are not determined
    by the output.  (k, f_1, ..., f_n) are unique up to (a k + b_1 + ... +
    b_n, a f_1 + b_1, ..., a f_n + b_n) with a != 0: the n + 1 constraints
    k(z_0) = 0, k(z_1) = a, f_i(x_i_0) = 0 (i < n) fix them.

    Derivation
    ----------
    Sufficiency: substituting the solution, each tree telescopes (phi_N of
    phi_N^-1 cancels at every node) to k^-1(f_1(x_1) + ... + f_n(x_n)), which
    ``verify()`` checks symbolically and numerically.  Necessity: the two
    trees state a balanced identity (each variable once on each side) that
    is irreducible exactly when they share no grouping; by Belousov's
    theorem the node functions of an irreducible balanced identity of
    quasigroups are isotopic to one group, and a continuous group on a real
    interval is (R, +) (Aczel), which gives the sums.  The first example
    also follows directly: in F(G(x_1, x_2), H(x_3, x_4)) = K(L(x_1, M(x_2,
    x_3)), x_4), fixing x_4 makes L(x_1, M(x_2, x_3)) a function of G(x_1,
    x_2) and x_3, generalized associativity in (x_1, x_2, x_3), so L(x_1,
    M(x_2, x_3)) = l^-1(p(x_1) + q(x_2) + r(x_3)) and G = g^-1(p + q); with
    U = p(x_1) + q(x_2) what is left, K(l^-1(U + r(x_3)), x_4) =
    F(g^-1(U), H(x_3, x_4)), is generalized associativity in (U, x_3, x_4)
    whose inner function is a sum, so the outer one is k^-1(a (U + r(x_3)) +
    b + s(x_4)).

    Reference
    ---------
    J. Aczel, V. D. Belousov, M. Hosszu, Generalized associativity and
    bisymmetry on quasigroups, Acta Math. Acad. Sci. Hungar. 11 (1960)
    127-136; V. D. Belousov, Balanced identities in quasigroups, Mat. Sb.
    70 (1966) 55-97 (not checked here: the statement used is the one quoted
    in the literature on quasigroup identities); J. Aczel, Lectures on
    Functional Equations and Their Applications, Academic Press, 1966.
    """

    name = "bracketed_associativity"
    step = 3
    reference = "Aczel, Belousov & Hosszu (1960); Belousov (1966); Aczel (1966)"

    def candidates(self, net):
        return two_link_candidates(self, net, _match)

    def apply(self, net, match):
        trees = match.data["trees"]
        n = len(match.data["args"])
        inner = {f"phi{j}": f"phi_{j}" for j in range(1, 2 * n - 3)}  # the 2 (n - 2) inner nodes

        def solve(fn, inv, f):
            keys = iter(inner)
            out = {}
            for tree in trees:
                _solve(tree, fn, inv, f, keys, out, root=True)
            return out

        originals = [name for tree in trees for name in _names(tree)]
        note = (f"The links of '{match.site}' combine {n} inputs in two "
                "bracketings with no grouping in common: the output is additive in them inside "
                "one monotone function")
        return sum_inside_k(self, net, match, originals, inner, solve, note)

    @classmethod
    def examples(cls):
        return [_network(((0, 1), (2, 3)), ((0, (1, 2)), 3)),
                _network(((0, (1, 2)), (3, 4)), ((0, 1), ((2, 3), 4)), names=("a", "b", "c", "d", "e"),
                         prefix="AP", output="w", swap=True)]

    @classmethod
    def near_misses(cls):
        return [_network(((0, 1), (2, 3)), (((0, 1), 2), 3), label="a grouping in common"),
                _network(((0, 1), (2, 3)), ((0, (2, 1)), 3), label="inputs in another order"),
                _network(((0, 1), (2, 3)), ((0, (1, 2)), 3), label="a function used twice",
                         repeated=True),
                _network(((0, 1), 2), (0, (1, 2)), label="three inputs")]


def _solve(tree, fn, inv, f, keys, out, root=False):
    """Fill ``out`` with the Lambda of every node of ``tree``; return the phi of its value."""
    if isinstance(tree, int):
        return f[tree]
    name, left, right = tree
    phi_left = _solve(left, fn, inv, f, keys, out)
    phi_right = _solve(right, fn, inv, f, keys, out)
    key = "k" if root else next(keys)
    out[name] = sympy.Lambda((_x, _y), inv[key](phi_left(_x) + phi_right(_y)))
    return fn[key]


def _names(tree):
    return [] if isinstance(tree, int) else [tree[0], *_names(tree[1]), *_names(tree[2])]


def _tree(net, expr, leaves):
    """``(name, left, right)`` of nested unknown functions of two arguments; a leaf is its index."""
    fn = applied_unknown(net, expr, arity=2)
    if fn is None:
        leaves.append(expr)
        return len(leaves) - 1
    return (fn.name, _tree(net, expr.args[0], leaves), _tree(net, expr.args[1], leaves))


def _groupings(tree, out, root=True):
    """The leaf sets of the inner nodes of ``tree`` (not the root), added to ``out``."""
    if isinstance(tree, int):
        return frozenset([tree])
    leaves = _groupings(tree[1], out, False) | _groupings(tree[2], out, False)
    if not root:
        out.add(leaves)
    return leaves


def _match(net, left, right):
    """``{"args", "trees"}`` when both links are bracketings of the same inputs, nothing in common."""
    xl, xr = [], []
    trees = (_tree(net, left, xl), _tree(net, right, xr))
    if any(isinstance(t, int) for t in trees) or xl != xr or len(xl) < MIN_INPUTS:
        return None
    names = _names(trees[0]) + _names(trees[1])
    if len(set(names)) != len(names) or not independent(*xl):
        return None
    first, second = set(), set()
    _groupings(trees[0], first)
    _groupings(trees[1], second)
    if first & second:
        return None
    return {"args": tuple(xl), "trees": trees}


def _network(first, second, names=("x_1", "x_2", "x_3", "x_4"), prefix="FK", output="z",
             label="bracketings", swap=False, repeated=False):
    """Two bracketings, nested tuples of input positions, built with the public API.

    The functions of the first tree are named from ``prefix[0]`` on (F, G, H, ...), those of
    the second from ``prefix[1]`` on; ``repeated`` uses the first tree's root function again
    at the second tree's last node.
    """
    net = Network(label if label != "bracketings" or not swap else "user bracketings")
    n = max(_positions(first)) + 1
    xs = net.inputs(*names[:n])
    counter = {}

    def build(tree, letter):
        if isinstance(tree, int):
            return xs[tree]
        k = counter.setdefault(letter, 0)
        counter[letter] += 1
        name = chr(ord(letter) + k)
        if repeated and letter == prefix[1] and k == n - 2:
            name = prefix[0]
        fn = net.neural_functions.get(name) or net.function(name, arity=2)
        return net.neuron(fn, build(tree[0], letter), build(tree[1], letter))

    a, b = build(first, prefix[0]), build(second, prefix[1])
    net.output(output, *((b, a) if swap else (a, b)))
    return net


def _positions(tree):
    return [tree] if isinstance(tree, int) else _positions(tree[0]) + _positions(tree[1])
