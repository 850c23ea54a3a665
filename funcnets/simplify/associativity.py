"""The associativity equation and its generalization (Aczel-Belousov-Hosszu).

Examples
--------
>>> import funcnets as fn
>>> from funcnets.simplify import simplify
>>> result = simplify(fn.models.associative())
>>> result.expressions["u"]
f^-1(f(w) + f(x) + f(y))
>>> result.constraints
[Eq(f(x_0), a)]
"""

import sympy

from ..network import Network
from ..network.functions import inverse_name
from ..network.mathtext import MathText
from .base import Match, Theorem
from .matching import applied_unknown, fresh_invertible, fresh_name, independent, sites, taken_names
from .rebuild import rebuild

__all__ = ["Associativity", "GeneralizedAssociativity"]

_x, _y = sympy.symbols("x y")


def _nested(net, expr, inner_position):
    """``(outer, inner, (a, b, c))`` when ``expr`` is Outer(Inner(a, b), c) or Outer(a, Inner(b, c))."""
    outer = applied_unknown(net, expr, arity=2)
    if outer is None:
        return None
    nested = expr.args[inner_position]
    inner = applied_unknown(net, nested, arity=2)
    if inner is None:
        return None
    other = expr.args[1 - inner_position]
    if inner_position == 0:
        abc = (nested.args[0], nested.args[1], other)
    else:
        abc = (other, nested.args[0], nested.args[1])
    return outer.name, inner.name, abc


def _compositions(net, n_functions):
    """Yield ``(site, equation, names, (x, y, z))`` for A(B(x, y), z) = C(x, D(y, z)).

    ``names`` is ``(A, B, C, D)``; only sites where these are ``n_functions``
    distinct unknown functions of two arguments and x, y, z are independent.
    """
    for site in sites(net, n_links=2):
        for left, right in (site.links, site.links[::-1]):
            a, b = _nested(net, left, 0), _nested(net, right, 1)
            if a is None or b is None or a[2] != b[2]:
                continue
            names = (a[0], a[1], b[0], b[1])
            if len(set(names)) == n_functions and independent(*a[2]):
                yield site, sympy.Eq(left, right, evaluate=False), names, a[2]
                break


def _point(expr, suffix, taken):
    base = expr.name if isinstance(expr, sympy.Symbol) else "x"
    return sympy.Symbol(fresh_name(f"{base}_{suffix}", taken))


class Associativity(Theorem):
    """The associativity equation (Abel 1826; Aczel 1966).

    Equation
    --------
    F(F(x, y), z) = F(x, F(y, z))

    General solution
    ----------------
    F(x, y) = f^-1(f(x) + f(y)) with f continuous and strictly monotone, so
    the output becomes u = f^-1(f(x) + f(y) + f(z)).

    Conditions
    ----------
    F continuous on a real interval and strictly monotone in each variable
    (cancellative); x, y, z vary independently.  f is unique up to a factor:
    f and c f give the same F, so the constraint f(x_0) = a (a != 0, x_0 in
    the domain with f(x_0) != 0) makes the representation unique.

    Reference
    ---------
    J. Aczel, Lectures on Functional Equations and Their Applications,
    Academic Press, 1966 (the associativity equation); E. Castillo, A. Cobo, J. M. Gutierrez,
    R. E. Pruneda, Functional Networks with Applications, Kluwer, 1999
    (the associativity functional network).
    """

    name = "associativity"
    step = 3
    reference = "Aczel (1966); Castillo, Cobo, Gutierrez & Pruneda (1999)"

    def candidates(self, net):
        for site, eq, names, args in _compositions(net, 1):
            yield Match(self.name, site.name, eq, {"F": names[0], "args": args})

    def apply(self, net, match):
        taken = taken_names(net)
        f_name, f, finv = fresh_invertible(taken)
        x, y, z = match.data["args"]
        result = finv(sympy.Add(f(x), f(y), f(z), evaluate=False))
        solution = {match.data["F"]: sympy.Lambda((_x, _y), finv(f(_x) + f(_y)))}
        x0, a = _point(x, 0, taken), sympy.Symbol(fresh_name("a", taken))
        network = rebuild(net, {match.site: result}, solution, {f_name: 1})
        return self.make_step(
            match,
            solution=solution,
            result=result,
            conditions=(
                MathText(f"${match.data['F']}$ continuous and strictly monotone in each variable"),
                MathText(f"${f_name}$ continuous and strictly monotone (so ${f_name}^-1$ exists)"),
                MathText(f"${f_name}$ is unique up to a factor: fix ${f_name}({x0}) = {a}$ with ${a} != 0$"),
            ),
            constraints=(sympy.Eq(f(x0), a),),
            gauge={x0: None, a: sympy.Integer(1)},
            network=network,
            note=(
                f"The two links of '{match.site}' compose {match.data['F']} associatively, so "
                f"{match.data['F']} is a quasi-sum: one function {f_name} of one variable "
                f"replaces a function of two."
            ),
            admissible={f_name: "monotone"},
        )

    @classmethod
    def examples(cls):
        from .. import models

        return [models.associative(), _user_associative(), _upstream_associative()]

    @classmethod
    def near_misses(cls):
        return [_non_associative(), _two_functions(), _dependent_arguments()]


class GeneralizedAssociativity(Theorem):
    """Generalized associativity (Aczel, Belousov and Hosszu 1960; Aczel 1966).

    Equation
    --------
    F(G(x, y), z) = K(x, N(y, z))

    General solution
    ----------------
    F(x, y) = k^-1(f(x) + r(y)),  G(x, y) = f^-1(p(x) + q(y)),
    K(x, y) = k^-1(p(x) + n(y)),  N(x, y) = n^-1(q(x) + r(y)),
    so the output becomes u = k^-1(p(x) + q(y) + r(z)).

    Conditions
    ----------
    F, G, K, N continuous and strictly monotone in each variable on real
    intervals; x, y, z vary independently.  (k, p, q, r) are unique up to
    (a k + b1 + b2 + b3, a p + b1, a q + b2, a r + b3) with a != 0: the four
    constraints k(u_0) = 0, k(u_1) = a, p(x_0) = 0, q(y_0) = 0 (u_0 != u_1)
    fix them.

    Reference
    ---------
    J. Aczel, V. D. Belousov, M. Hosszu, Generalized associativity and
    bisymmetry on quasigroups, Acta Math. Acad. Sci. Hungar. 11 (1960)
    127-136; J. Aczel, Lectures on Functional Equations and Their
    Applications, 1966 (generalized associativity); Castillo, Cobo, Gutierrez & Pruneda (1999).
    """

    name = "generalized_associativity"
    step = 3
    reference = (
        "Aczel, Belousov & Hosszu (1960); Aczel (1966); "
        "Castillo, Cobo, Gutierrez & Pruneda (1999)"
    )

    def candidates(self, net):
        for site, eq, names, args in _compositions(net, 4):
            yield Match(self.name, site.name, eq, {"FGKN": names, "args": args})

    def apply(self, net, match):
        taken = taken_names(net)
        names = {b: fresh_name(b, taken) for b in "kpqrfn"}
        fn = {b: sympy.Function(v) for b, v in names.items()}
        inv = {b: sympy.Function(inverse_name(v)) for b, v in names.items()}
        x, y, z = match.data["args"]
        F, G, K, N = match.data["FGKN"]
        k, p, q, r, f, n = (fn[b] for b in "kpqrfn")
        result = inv["k"](sympy.Add(p(x), q(y), r(z), evaluate=False))
        solution = {
            F: sympy.Lambda((_x, _y), inv["k"](f(_x) + r(_y))),
            G: sympy.Lambda((_x, _y), inv["f"](p(_x) + q(_y))),
            K: sympy.Lambda((_x, _y), inv["k"](p(_x) + n(_y))),
            N: sympy.Lambda((_x, _y), inv["n"](q(_x) + r(_y))),
        }
        site = sympy.Symbol(match.site)
        u0, u1 = _point(site, 0, taken), _point(site, 1, taken)
        x0, y0 = _point(x, 0, taken), _point(y, 0, taken)
        a = sympy.Symbol(fresh_name("a", taken))
        constraints = (
            sympy.Eq(k(u0), 0),
            sympy.Eq(k(u1), a),
            sympy.Eq(p(x0), 0),
            sympy.Eq(q(y0), 0),
        )
        network = rebuild(net, {match.site: result}, solution,
                          {names[b]: 1 for b in "kpqr"})
        return self.make_step(
            match,
            solution=solution,
            result=result,
            conditions=(
                MathText(f"${F}, {G}, {K}, {N}$ continuous and strictly monotone in each variable"),
                MathText(f"${names['k']}, {names['f']}, {names['n']}$ continuous and strictly monotone"),
                MathText(f"$({names['k']}, {names['p']}, {names['q']}, {names['r']})$ unique up to an "
                         f"affine change fixed by ${u0} != {u1}$, ${a} != 0$"),
            ),
            constraints=constraints,
            gauge={u0: None, u1: None, x0: None, y0: None, a: sympy.Integer(1)},
            network=network,
            note=(
                f"The links of '{match.site}' are two compositions of four functions of two "
                f"variables; the equation forces an additive structure inside one "
                f"monotone function {names['k']}."
            ),
            admissible={names["k"]: "monotone", names["f"]: "monotone", names["n"]: "monotone"},
        )

    @classmethod
    def examples(cls):
        from .. import models

        return [models.generalized_associative(), _user_generalized()]

    @classmethod
    def near_misses(cls):
        return [_non_associative(), _swapped_generalized(), _dependent_arguments()]


def _user_associative():
    """Associativity typed in by a user: other names, links in the other order."""
    net = Network("user associativity")
    a, b, c = net.inputs("a", "b", "c")
    H = net.function("H", arity=2)
    right = net.neuron(H, a, net.neuron(H, b, c))
    left = net.neuron(H, net.neuron(H, a, b), c)
    net.output("out", right, left)
    return net


def _upstream_associative():
    """Associativity on variables computed upstream: a = g(x1) with g given."""
    net = Network("upstream associativity")
    x1, x2, x3 = net.inputs("x1", "x2", "x3")
    g = net.function("g", known=True)
    a = net.neuron(g, x1)
    F = net.function("F", arity=2)
    net.output("u", net.neuron(F, net.neuron(F, a, x2), x3), net.neuron(F, a, net.neuron(F, x2, x3)))
    return net


def _non_associative():
    """F(F(x, y), z) = F(z, F(y, x)): the arguments are permuted, not associated."""
    net = Network("non-associative composition")
    x, y, z = net.inputs("x", "y", "z")
    F = net.function("F", arity=2)
    net.output("u", net.neuron(F, net.neuron(F, x, y), z), net.neuron(F, z, net.neuron(F, y, x)))
    return net


def _two_functions():
    """F(F(x, y), z) = G(x, G(y, z)): two functions, not a generalized-associativity quadruple."""
    net = Network("two functions")
    x, y, z = net.inputs("x", "y", "z")
    F, G = net.function("F", arity=2), net.function("G", arity=2)
    net.output("u", net.neuron(F, net.neuron(F, x, y), z), net.neuron(G, x, net.neuron(G, y, z)))
    return net


def _dependent_arguments():
    """F(F(x, y), x) = F(x, F(y, x)): the outer variables coincide, so they are not free."""
    net = Network("dependent arguments")
    x, y = net.inputs("x", "y")
    F = net.function("F", arity=2)
    net.output("u", net.neuron(F, net.neuron(F, x, y), x), net.neuron(F, x, net.neuron(F, y, x)))
    return net


def _user_generalized():
    """Generalized associativity with other names and the links swapped."""
    net = Network("user generalized associativity")
    a, b, c = net.inputs("a", "b", "c")
    A, B, C, D = (net.function(name, arity=2) for name in ("A", "B", "C", "D"))
    net.output("v", net.neuron(C, a, net.neuron(D, b, c)), net.neuron(A, net.neuron(B, a, b), c))
    return net


def _swapped_generalized():
    """F(G(x, y), z) = K(N(y, z), x): the inner function sits in the wrong argument."""
    net = Network("swapped generalized associativity")
    x, y, z = net.inputs("x", "y", "z")
    F, G, K, N = (net.function(name, arity=2) for name in "FGKN")
    net.output("u", net.neuron(F, net.neuron(G, x, y), z), net.neuron(K, net.neuron(N, y, z), x))
    return net

