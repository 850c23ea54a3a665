"""The serial functional network: n inputs combined one at a time, from the left and from the right.

Two chains of functions of two arguments feed one output.  The left chain
takes the inputs in their order, ``F_1(x_1, x_2)``, then ``F_2(., x_3)``, ...,
``F_{n-1}(., x_n)``; the right chain takes them in the same order from the
other end, ``G_1(x_{n-1}, x_n)``, then ``G_2(x_{n-2}, .)``, ...,
``G_{n-1}(x_1, .)``.  Their coincidence is a system of generalized
associativity equations (one for every way of cutting the inputs in three
blocks); its continuous, strictly monotone solutions make the output additive
inside one monotone function, ``z = k^-1(f_1(x_1) + ... + f_n(x_n))``,
learned linearly from ``k(z) - f_1(x_1) - ... - f_n(x_n) = 0``.  With three
inputs it is generalized associativity (registered before it); this theorem
takes four inputs or more.

Examples
--------
>>> from funcnets.simplify import simplify
>>> net = SerialNetwork.examples()[0]
>>> net.equations()
[Eq(F_3(F_2(F_1(x_1, x_2), x_3), x_4), G_3(x_1, G_2(x_2, G_1(x_3, x_4))))]
>>> simplify(net).expressions["z"]
k^-1(f_1(x_1) + f_2(x_2) + f_3(x_3) + f_4(x_4))
"""

import sympy

from ..network import Network
from ..network.functions import inverse_name
from .associativity import _point  # a gauge point named after its variable: x -> x_0
from ..network.mathtext import MathText
from .base import Theorem
from .matching import applied_unknown, fresh_name, independent, taken_names, two_link_candidates
from .rebuild import rebuild

__all__ = ["SerialNetwork", "sum_inside_k"]

_x, _y = sympy.symbols("x y")
#: Fewest inputs this theorem takes (three inputs are generalized associativity).
MIN_INPUTS = 4


class SerialNetwork(Theorem):
    """The serial functional network (Castillo, Cobo, Gomez-Nesterkin and Hadi 2000).

    Equation
    --------
    F_{n-1}(...F_2(F_1(x_1, x_2), x_3)..., x_n) = G_{n-1}(x_1, G_{n-2}(x_2, ...G_1(x_{n-1}, x_n)...)),  n >= 4

    General solution
    ----------------
    F_1(x, y) = phi_1^-1(f_1(x) + f_2(y)),  F_j(x, y) = phi_j^-1(phi_{j-1}(x) + f_{j+1}(y)),
    F_{n-1}(x, y) = k^-1(phi_{n-2}(x) + f_n(y));
    G_1(x, y) = psi_1^-1(f_{n-1}(x) + f_n(y)),  G_j(x, y) = psi_j^-1(f_{n-j}(x) + psi_{j-1}(y)),
    G_{n-1}(x, y) = k^-1(f_1(x) + psi_{n-2}(y))   (1 < j < n - 1),
    so the output becomes z = k^-1(f_1(x_1) + ... + f_n(x_n)).

    Conditions
    ----------
    Every F_j and G_j continuous and strictly monotone in each variable on
    real intervals; x_1, ..., x_n vary independently.  k, phi_j, psi_j are
    continuous and strictly monotone; the phi_j and psi_j (the intermediate
    values) are not determined by the output.  (k, f_1, ..., f_n) are unique up
    to (a k + b_1 + ... + b_n, a f_1 + b_1, ..., a f_n + b_n) with a != 0: the
    n + 1 constraints k(z_0) = 0, k(z_1) = a, f_i(x_i_0) = 0 (i < n) fix them.

    Derivation
    ----------
    Sufficiency: substituting the solution, each chain telescopes (phi_j of
    phi_j^-1 cancels) to k^-1(f_1(x_1) + ... + f_n(x_n)).  Necessity, by
    induction on n (n = 3 is generalized associativity): fixing x_1 makes
    the right sub-chain on (x_2, ..., x_n) an invertible function of a left
    chain on the same inputs, the system for n - 1 inputs, so it is
    psi^-1(f_2(x_2) + ... + f_n(x_n)); fixing x_n likewise makes the left
    sub-chain phi^-1(g_1(x_1) + ... + g_{n-1}(x_{n-1})).  For fixed x_1, x_n
    the output is then a strictly monotone function of s = g_2 + ... + g_{n-1}
    and a function of t = f_2 + ... + f_{n-1}, so t = tau(s): a Pexider
    equation, tau affine.  What is left, F'(g_1(x_1) + s, x_n) =
    G'(x_1, s + f_n(x_n)), is generalized associativity in (x_1, s, x_n), whose
    solution puts the whole sum inside one monotone k.

    Learning
    --------
    The output is implicit in one unknown k: ``fn.fit`` learns
    k(z) - f_1(x_1) - ... - f_n(x_n) = 0 by linear least squares under the
    n + 1 constraints of Step 4 and predicts z by inverting k.  The original
    F_j, G_j are not identifiable from the output (phi_j, psi_j are free):
    ``fitted.function("F_1")`` names them and takes them as ``values=``.

    Reference
    ---------
    E. Castillo, A. Cobo, R. Gomez-Nesterkin and A. S. Hadi, A general
    framework for functional networks, Networks 35 (2000) 70-82 (serial
    functional networks lead to systems of functional equations; the exact
    network of the paper could not be checked, so this is the two-chain form
    derived above); J. Aczel, V. D. Belousov, M. Hosszu, Generalized
    associativity and bisymmetry on quasigroups, Acta Math. Acad. Sci.
    Hungar. 11 (1960) 127-136; J. Aczel, Lectures on Functional Equations and
    Their Applications, Academic Press, 1966.
    """

    name = "serial_network"
    step = 3
    reference = "Castillo, Cobo, Gomez-Nesterkin & Hadi (2000); Aczel, Belousov & Hosszu (1960)"

    def candidates(self, net):
        return two_link_candidates(self, net, _match)

    def apply(self, net, match):
        left, right = match.data["left"], match.data["right"]
        n = len(match.data["args"])
        inner = {f"{b}{j}": f"{b}_{j}" for b in ("phi", "psi") for j in range(1, n - 1)}

        def solve(fn, inv, f):
            return _solution(left, right, fn, inv, f, n)

        note = (f"The links of '{match.site}' combine {n} inputs one at a time from the left "
                f"and from the right: the output is additive in them inside one monotone function")
        return sum_inside_k(self, net, match, left + right, inner, solve, note)

    @classmethod
    def examples(cls):
        return [_network(), _network(names=("p", "q", "r", "s", "t"), prefix=("A", "B"), output="w",
                                     right_first=True, swap=True)]

    @classmethod
    def near_misses(cls):
        return [_network(label="right chain in another order", order=(0, 2, 1, 3)),
                _network(label="a function used twice", repeated=True),
                _network(label="an input used twice", dependent=True),
                _network(label="blocks of two", pairs=True)]


def sum_inside_k(theorem, net, match, originals, inner, solve, note):
    """The step whose output is ``k^-1(f_1(x_1) + ... + f_n(x_n))`` over ``match.data["args"]``.

    ``inner`` maps a key to the name (before :func:`fresh_name`) of each
    intermediate monotone function of the solution (they leave the network);
    ``solve(fn, inv, f)`` gives the Lambdas of the
    ``originals`` from the new functions (``fn``/``inv``: key -> function
    class and its inverse for "k", "f1", ... and each key of ``inner``;
    ``f``: the f_i in order), ``note`` the step's explanation (the name of k
    is appended).  Step 4: (k, f_1, ..., f_n) are unique up to an affine
    change, fixed by k(z_0) = 0, k(z_1) = a, f_i(x_i_0) = 0 (i < n).
    """
    taken = taken_names(net)
    args = match.data["args"]
    n = len(args)
    names = {"k": fresh_name("k", taken)}
    names.update({f"f{i}": fresh_name(f"f_{i}", taken) for i in range(1, n + 1)})
    names.update({key: fresh_name(base, taken) for key, base in inner.items()})
    fn = {key: sympy.Function(v) for key, v in names.items()}
    inv = {key: sympy.Function(inverse_name(v)) for key, v in names.items()}
    f = [fn[f"f{i}"] for i in range(1, n + 1)]
    result = inv["k"](sympy.Add(*[f[i](args[i]) for i in range(n)], evaluate=False))
    solution = solve(fn, inv, f)
    site = sympy.Symbol(match.site)
    z0, z1 = _point(site, 0, taken), _point(site, 1, taken)
    points = [_point(x, 0, taken) for x in args[:-1]]
    a = sympy.Symbol(fresh_name("a", taken))
    constraints = (sympy.Eq(fn["k"](z0), 0), sympy.Eq(fn["k"](z1), a),
                   *(sympy.Eq(f[i](p), 0) for i, p in enumerate(points)))
    network = rebuild(net, {match.site: result}, solution,
                      {names[key]: 1 for key in ["k", *(f"f{i}" for i in range(1, n + 1))]})
    monotone = [names["k"], *(names[key] for key in inner)]
    return theorem.make_step(
        match,
        solution=solution,
        result=result,
        conditions=(
            MathText(f"${', '.join(originals)}$ continuous and strictly monotone in each variable"),
            MathText(f"${', '.join(str(x) for x in args)}$ vary independently"),
            MathText(f"${', '.join(monotone)}$ continuous and strictly monotone; the intermediate "
                     f"${', '.join(monotone[1:])}$ are not determined by '{match.site}'"),
            MathText(f"$({names['k']}, {', '.join(names[f'f{i}'] for i in range(1, n + 1))})$ unique "
                     f"up to an affine change fixed by ${z0} != {z1}$, ${a} != 0$"),
        ),
        constraints=constraints,
        gauge={z0: None, z1: None, **{p: None for p in points}, a: sympy.Integer(1)},
        network=network,
        note=f"{note} {names['k']}.",
        admissible={name: "monotone" for name in monotone},
    )


def _solution(left, right, fn, inv, f, n):
    """The Lambdas of the original F_j (left chain) and G_j (right chain)."""
    phi = [None] + [fn[f"phi{j}"] for j in range(1, n - 1)]
    psi = [None] + [fn[f"psi{j}"] for j in range(1, n - 1)]
    iphi = [None] + [inv[f"phi{j}"] for j in range(1, n - 1)]
    ipsi = [None] + [inv[f"psi{j}"] for j in range(1, n - 1)]
    out = {}
    for j in range(1, n):  # F_j combines (chain so far, x_{j+1}); G_j combines (x_{n-j}, chain so far)
        first = f[0](_x) if j == 1 else phi[j - 1](_x)
        outer = inv["k"] if j == n - 1 else iphi[j]
        out[left[j - 1]] = sympy.Lambda((_x, _y), outer(first + f[j](_y)))
        second = f[n - 1](_y) if j == 1 else psi[j - 1](_y)
        outer = inv["k"] if j == n - 1 else ipsi[j]
        out[right[j - 1]] = sympy.Lambda((_x, _y), outer(f[n - 1 - j](_x) + second))
    return out


def _chain(net, expr, position):
    """``(functions innermost first, leaves in input order)`` of a chain nested at ``position``.

    ``position`` 0: F_m(...F_1(x_1, x_2)..., x_{m+1}) (the chain in the first
    argument); 1: G_m(x_1, ...G_1(x_m, x_{m+1})...).  None below two levels.
    """
    functions, leaves = [], []
    while True:
        fn = applied_unknown(net, expr, arity=2)
        if fn is None:
            break
        functions.append(fn.name)
        leaves.append(expr.args[1 - position])
        expr = expr.args[position]
    if len(functions) < 2:
        return None
    leaves.append(expr)  # the innermost function's other argument
    functions.reverse()
    return functions, (leaves[::-1] if position == 0 else leaves)


def _match(net, left, right):
    """``{"args", "left", "right"}`` when ``left`` is the left chain and ``right`` the right one."""
    a, b = _chain(net, left, 0), _chain(net, right, 1)
    if a is None or b is None:
        return None
    (fl, xl), (fr, xr) = a, b
    if len(xl) < MIN_INPUTS or xl != xr or len(set(fl + fr)) != len(fl) + len(fr):
        return None
    if not independent(*xl):
        return None
    return {"args": tuple(xl), "left": tuple(fl), "right": tuple(fr)}


def _network(names=("x_1", "x_2", "x_3", "x_4"), prefix=("F", "G"), output="z", label="serial",
             right_first=False, swap=False, order=None, repeated=False, dependent=False, pairs=False):
    """The two chains over ``names`` built with the public API (``right_first``: the right
    chain built first; ``swap``: its link first at the output)."""
    net = Network(label if label != "serial" or not swap else "user serial network")
    xs = list(net.inputs(*(names[:-1] if dependent else names)))
    if dependent:  # the last input is the first one again
        xs.append(xs[0])
    n = len(xs)
    F = [net.function(f"{prefix[0]}_{j}", arity=2) for j in range(1, n)]
    G = [net.function(f"{prefix[1]}_{j}", arity=2) for j in range(1, n)]
    if repeated:
        G[0] = F[0]

    def left_chain():
        if pairs:  # F_3(F_1(x_1, x_2), F_2(x_3, x_4)): blocks of two, not a chain
            return net.neuron(F[2], net.neuron(F[0], xs[0], xs[1]), net.neuron(F[1], xs[2], xs[3]))
        node = net.neuron(F[0], xs[0], xs[1])
        for j in range(1, n - 1):
            node = net.neuron(F[j], node, xs[j + 1])
        return node

    def right_chain():
        ys = [xs[k] for k in order] if order else xs
        node = net.neuron(G[0], ys[n - 2], ys[n - 1])
        for j in range(1, n - 1):
            node = net.neuron(G[j], ys[n - 2 - j], node)
        return node

    if right_first:
        r = right_chain()
        l = left_chain()
    else:
        l, r = left_chain(), right_chain()
    net.output(output, *((r, l) if swap else (l, r)))
    return net
