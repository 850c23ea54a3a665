"""Aczel's sum of products with one family given: sum_k a_k(s) b_k(t) = sum_i alpha_i(s) f_i(t).

Between :mod:`funcnets.simplify.tensor` (a given family on each side)
and :mod:`funcnets.simplify.aczel` (no family given) lies the case of one
side of unknown products and one side whose functions of one variable are
given (Castillo et al. 1999): the surface has its sections in the span of
the given family, and at most the rank n of the unknown side.  The site is read by the one bilinear reader,
:func:`funcnets.simplify.bilinear.bilinear_sites`, with the orientation
"both" on one side and "s" (or "t": the given functions on s) on the other.

Examples
--------
>>> from funcnets.simplify import simplify
>>> net = AczelPartlyGiven.examples()[0]
>>> net.equations()
[Eq(a_0(s)*b_0(t) + a_1(s)*b_1(t) + a_2(s)*b_2(t), alpha_0(s)*f_0(t) + alpha_1(s)*f_1(t))]
>>> simplify(net).expressions["z"]
alpha_0(s)*f_0(t) + alpha_1(s)*f_1(t)
>>> simplify(AczelPartlyGiven.examples()[1]).expressions["z"]
(Q_0_2*g_2(s) + g_0(s))*p_0(t) + (Q_1_2*g_2(s) + g_1(s))*p_1(t)
"""

import sympy

from ..network import PRODUCT, SUM, Network
from ..network.families import member_name
from ..network.mathtext import MathText
from .aczel import _fresh_family
from .base import Match, Theorem
from .bilinear import bilinear_sites
from .matching import fresh_name, natural_key, taken_names
from .rebuild import rebuild

__all__ = ["AczelPartlyGiven"]

_ORIENTATIONS = (["both", "s"], ["both", "t"])


class AczelPartlyGiven(Theorem):
    """Aczel's sum of products with the functions of one variable given on one side (Castillo et al. 1999).

    Equation
    --------
    sum_{k=0}^{n-1} a_k(s) b_k(t) = sum_{i=0}^{m} alpha_i(s) f_i(t),
    the f_i given, the a_k, b_k, alpha_i unknown and distinct (or the
    mirror image, given functions g_i(s) on the right:
    sum_k a_k(s) b_k(t) = sum_i g_i(s) beta_i(t))

    General solution
    ----------------
    By Aczel's theorem the surface P(s, t) = sum_i alpha_i(s) f_i(t) has
    rank at most n.  If n >= m + 1 that bounds nothing: the alpha_i are
    arbitrary, the output stays z = sum_i alpha_i(s) f_i(t), and
    a_k = alpha_k, b_k = f_k (k <= m), a_k = b_k = 0 (k > m) is one
    factorization.  If n <= m, the alpha_i span at most n functions:
    alpha_{k} = p_k (k < n), alpha_i = sum_k Q_ki p_k (i >= n), so the output
    becomes z = sum_{k<n} p_k(s) (f_k(t) + sum_{i=n}^{m} Q_ki f_i(t)), with
    a_k = p_k and b_k = f_k + sum_{i>=n} Q_ki f_i.

    Conditions
    ----------
    s and t vary independently; the given f_0..f_m are linearly independent.
    For n <= m: alpha_0..alpha_{n-1} are linearly independent (they span the
    other alpha_i; reorder the given family otherwise), which fixes the
    gauge p -> p M, Q -> M^-1 Q of the factorization; p and Q are then
    unique.  The factors a_k, b_k of the unknown side are one
    representative: any a M, b M^-T give the same products.

    Reference
    ---------
    E. Castillo, A. Cobo, J. M. Gutierrez and R. E. Pruneda, Functional
    Networks with Applications: A Neural-Based Paradigm, Kluwer, 1999
    (sums of products with some families given); J. Aczel, Lectures on
    Functional Equations and Their Applications, Academic Press, 1966,
    p. 160 (the theorem on sum_k f_k(x) g_k(y) = 0).  The rank argument is
    derived here from Aczel's theorem; the book's statement could not be
    checked (no copy offline).
    """

    name = "aczel_partly_given"
    step = 3
    reference = "Castillo, Cobo, Gutierrez & Pruneda (1999); Aczel (1966), p. 160"

    def candidates(self, net):
        for site, form in bilinear_sites(net, lambda sides: sides in _ORIENTATIONS):
            found = _read(net, form)
            if found is not None:
                yield Match(self.name, site.name, site.equation(), found)

    def apply(self, net, match):
        d = match.data
        n, m1 = len(d["unknown"]), len(d["given"])
        taken = taken_names(net)
        free, fixed = d["variables"]  # the variable of the unknown alpha_i, that of the given f_i
        u = free if isinstance(free, sympy.Symbol) else sympy.Symbol("u")
        v = fixed if isinstance(fixed, sympy.Symbol) else sympy.Symbol("v")
        alpha = [sympy.Function(name) for name, _ in d["given"]]
        f = [sympy.Function(name) for _, name in d["given"]]
        if n >= m1:
            new, result = {}, sympy.Add(*[alpha[i](free) * f[i](fixed) for i in range(m1)])
            factors = [(alpha[k], sympy.Lambda(v, f[k](v))) if k < m1 else (None, None) for k in range(n)]
            solution, constants = {}, []
        else:
            family = _fresh_family("p", n, taken)
            p = [sympy.Function(member_name(family, k)) for k in range(n)]
            Q = [[sympy.Symbol(fresh_name(f"Q_{k}_{i}", taken)) for i in range(m1)] for k in range(n)]
            combo = [sympy.Lambda(v, f[k](v) + sympy.Add(*[Q[k][i] * f[i](v) for i in range(n, m1)]))
                     for k in range(n)]
            solution = {alpha[i].__name__: sympy.Lambda(u, p[i](u) if i < n else
                                                        sympy.Add(*[Q[k][i] * p[k](u) for k in range(n)]))
                        for i in range(m1)}
            result = sympy.Add(*[p[k](free) * combo[k](fixed) for k in range(n)])
            factors = [(p[k], combo[k]) for k in range(n)]
            new = {member_name(family, k): {"arity": 1, "family": family, "index": k} for k in range(n)}
            constants = [Q[k][i] for k in range(n) for i in range(n, m1)]
        for (a_name, b_name), (unknown, given) in zip(d["unknown"], factors):
            zero_u, zero_v = sympy.Lambda(u, sympy.Integer(0)), sympy.Lambda(v, sympy.Integer(0))
            solution[a_name] = sympy.Lambda(u, unknown(u)) if unknown is not None else zero_u
            solution[b_name] = given if given is not None else zero_v
        network = rebuild(net, {match.site: result}, solution, new)
        return self.make_step(match, solution=solution, result=result, network=network,
                              conditions=_conditions(d, n, m1, free, fixed),
                              note=_note(match.site, n, m1, constants))

    @classmethod
    def examples(cls):
        return [_network(3, 2), _network(2, 3, mirrored=True, swap=True)]

    @classmethod
    def near_misses(cls):
        return [_network(2, 2, label="every function unknown", all_unknown=True),
                _network(2, 2, label="one unknown function twice", repeated=True),
                _network(2, 2, label="a given function twice", given_twice=True)]


def _read(net, form):
    """``{"unknown": ((a, b), ...), "given": ((alpha, f), ...), "variables": (free, fixed)}`` or None.

    ``unknown`` pairs the factors of the unknown side as (function of the variable
    the alpha_i take, function of the other); ``given`` pairs each unknown alpha_i with
    its given f_i, in the natural order of the given names.
    """
    sides = form.unknown_sides(net)
    both, other = form.sides[sides.index("both")], form.sides[1 - sides.index("both")]
    on_s = sides[1 - sides.index("both")] == "s"  # the alpha_i are functions of s
    free, fixed = (form.s, form.t) if on_s else (form.t, form.s)
    unknown = tuple((a.func.__name__, b.func.__name__) if on_s else (b.func.__name__, a.func.__name__)
                    for a, b in both)
    given = sorted(((x.func.__name__, y.func.__name__) if on_s else (y.func.__name__, x.func.__name__)
                    for x, y in other), key=lambda pair: natural_key(pair[1]))
    names = [name for pair in unknown for name in pair] + [a for a, _ in given]
    if len(set(names)) != len(names) or len({g for _, g in given}) != len(given):
        return None
    return {"unknown": unknown, "given": tuple(given), "variables": (free, fixed)}


def _conditions(d, n, m1, free, fixed):
    given = ", ".join(g for _, g in d["given"])
    out = [MathText(f"${free}$ and ${fixed}$ vary independently"),
           MathText(f"${given}$ linearly independent functions of ${fixed}$")]
    if n < m1:
        first = ", ".join(a for a, _ in d["given"][:n])
        out.append(MathText(f"${first}$ linearly independent (they span the others; reorder the "
                            "given family otherwise)"))
    out.append(MathText(f"the factors of the {n} unknown products are one representative: the output "
                        "does not determine them"))
    return tuple(out)


def _note(site, n, m1, constants):
    if n >= m1:
        return (f"The {n} unknown products of '{site}' can make any surface of rank {m1}: the "
                f"side with the given family is the output, and the products leave the network.")
    return (f"The surface of '{site}' has rank at most {n} < {m1}: its {m1} unknown functions are "
            f"combinations of {n}, with {len(constants)} constants Q in front of the given family.")


def _network(n, m1, mirrored=False, swap=False, label=None, all_unknown=False, repeated=False,
             given_twice=False):
    """sum_{k<n} a_k(s) b_k(t) = sum_{i<m1} alpha_i(s) f_i(t) built with the public API.

    ``mirrored`` puts the given family on s (g_i(s) beta_i(t)); ``all_unknown`` makes
    it unknown, ``repeated`` uses a_0 twice, ``given_twice`` f_0 twice; ``swap`` puts
    the given side first.
    """
    net = Network(label or ("user partly given" if swap else "partly given"))
    s, t = net.inputs("s", "t")
    a, b = net.functions("a", n), net.functions("b", n)
    if repeated:
        a[1] = a[0]
    unknown = [net.neuron(PRODUCT, net.neuron(a[k], s), net.neuron(b[k], t)) for k in range(n)]
    given_name, free_name = ("g", "beta") if mirrored else ("f", "alpha")
    given = net.functions(given_name, m1, known=None if all_unknown else True)
    if given_twice:
        given[1] = given[0]
    free = net.functions(free_name, m1)
    pairs = [(net.neuron(given[i], s), net.neuron(free[i], t)) if mirrored
             else (net.neuron(free[i], s), net.neuron(given[i], t)) for i in range(m1)]
    other = [net.neuron(PRODUCT, *pair) for pair in pairs]
    links = [net.neuron(SUM, *unknown), net.neuron(SUM, *other)]
    net.output("z", *(links[::-1] if swap else links))
    return net
