"""Uniqueness of representation (Step 4) for the additive and the separable models.

These theorems do not change the network; they state what makes its neural
functions (or constants) unique, so that learning is well posed.

Examples
--------
>>> import funcnets as fn
>>> from funcnets.simplify import simplify
>>> result = simplify(fn.models.additive(3))
>>> result.constraints
[Eq(f_1(x_1_0), 0), Eq(f_2(x_2_0), 0)]
>>> simplify(fn.models.separable(2, 2)).constraints
[]
"""

import sympy
from sympy.core.function import AppliedUndef

from ..network import PRODUCT, SUM, Network
from ..network.families import family_separable, family_sum, member_kinds, member_name
from ..network.mathtext import MathText
from .base import Match, Theorem
from .matching import (
    applied_known,
    applied_unknown,
    fresh_name,
    independent,
    input_position,
    link_expressions,
    taken_names,
    uses_of,
)
from ..network.symbolic import _tensor_sides

__all__ = ["AdditiveUniqueness", "SeparableUniqueness"]


def _inside_known(link):
    """The sum inside known invertible layers: ``exp(S)``, ``log(S)``, ``a * S + b``, ``S**p``
    (numbers a, b and p != 0)."""
    while True:
        if isinstance(link, (sympy.exp, sympy.log)):
            link = link.args[0]
        elif isinstance(link, sympy.Pow) and link.args[1].is_number and link.args[1] != 0:
            link = link.args[0]
        elif isinstance(link, sympy.Mul) and len(link.args) == 2 and link.args[0].is_number:
            link = link.args[1]
        elif isinstance(link, sympy.Add) and any(a.is_number for a in link.args):
            link = sympy.Add(*[a for a in link.args if not a.is_number])
        else:
            return link


def _single_sources(net):
    """``(output, source)`` of each output with exactly one link, in output order."""
    links = net._links
    return [(name, links[name][0]) for name in net.output_names if len(links[name]) == 1]


def _single_links(net):
    """``(output, link)`` of each output with one link, except sums over whole families.

    A sum ``sum_k p_k(s) q_k(t)`` (what ``aczel_bilinear`` leaves; see
    :func:`funcnets.network.families.family_sum`) or ``sum_ij c_ij phi_i(x)
    psi_j(y)`` (:func:`~funcnets.network.families.family_separable`) is a sum
    of products of two functions, which the additive model never is; it is
    recognized from the graph, so that its terms are never written out.
    """
    wanted = [name for name, source in _single_sources(net)
              if family_sum(net, source) is None and family_separable(net, source) is None]
    if wanted:
        expressions = link_expressions(net)
        for name in wanted:
            yield name, expressions[name][0]


class AdditiveUniqueness(Theorem):
    """Uniqueness of the additive model (Castillo, Cobo, Gutierrez & Pruneda 1999).

    Equation
    --------
    z = f_1(x_1) + ... + f_k(x_k)  (no functional equation; k >= 2; the terms may
    have numeric factors), or a known invertible function of that sum (exp,
    log, a numeric power, a constant factor or offset)

    General solution
    ----------------
    Two additive representations give the same z exactly when
    f_i* = f_i + c_i with c_1 + ... + c_k = 0.

    Conditions
    ----------
    The arguments vary independently and each f_i appears only here.  Fixing
    f_i(x_i0) = 0 for every function but the last makes the representation
    unique (the last one carries the constant term).

    Reference
    ---------
    E. Castillo, A. Cobo, J. M. Gutierrez, R. E. Pruneda, Functional Networks
    with Applications, Kluwer, 1999 (additive functional networks, uniqueness
    of representation).
    """

    name = "additive_uniqueness"
    step = 4
    reference = "Castillo, Cobo, Gutierrez & Pruneda (1999), uniqueness of additive networks"

    def candidates(self, net):
        for name, link in _single_links(net):
            terms = [t.as_coeff_Mul()[1] for t in sympy.Add.make_args(_inside_known(link))]
            if len(terms) < 2:
                continue
            fns = [applied_unknown(net, term, arity=1) for term in terms]
            if any(f is None for f in fns):
                continue
            names = [f.name for f in fns]
            args = [term.args[0] for term in terms]
            if len(set(names)) != len(names) or not independent(*args):
                continue
            if any(uses_of(net, n) != 1 for n in names):
                continue
            order = sorted(range(len(terms)), key=lambda k: (input_position(net, args[k]), names[k]))
            pairs = [(terms[k], args[k]) for k in order]
            yield Match(self.name, name, sympy.Eq(sympy.Symbol(name), link, evaluate=False),
                        {"pairs": pairs, "functions": set(names)})

    def apply(self, net, match):
        taken = taken_names(net)
        constraints, gauge = [], {}
        for term, arg in match.data["pairs"][:-1]:
            base = arg.name if isinstance(arg, sympy.Symbol) else "x"
            point = sympy.Symbol(fresh_name(f"{base}_0", taken))
            constraints.append(sympy.Eq(term.func(point), 0))
            gauge[point] = None
        last = match.data["pairs"][-1][0].func.__name__
        return self.make_step(
            match,
            conditions=(
                "the arguments vary independently",
                "the functions are defined up to additive constants summing to zero",
                MathText(f"${last}$ is left free and carries the constant term"),
            ),
            constraints=tuple(constraints),
            gauge=gauge,
            network=net,
            note=(
                f"'{match.site}' is a sum of unknown functions of independent variables; "
                f"each is unique once all but one vanish at a chosen point."
            ),
        )

    @classmethod
    def examples(cls):
        from .. import models

        net = Network("user additive")
        a, b = net.inputs("a", "b")
        g = net.function("g")
        h = net.function("h")
        up = net.neuron(net.function("e", known=True), b)
        net.output("out", net.neuron(SUM, net.neuron(h, up), net.neuron(g, a)))
        return [models.additive(2), models.additive(4), net]

    @classmethod
    def near_misses(cls):
        from .. import models

        shared = Network("shared variable")
        x = shared.input("x")
        f, g = shared.function("f"), shared.function("g")
        shared.output("z", shared.neuron(SUM, shared.neuron(f, x), shared.neuron(g, x)))
        reused = Network("reused function")
        x1, x2 = reused.inputs("x1", "x2")
        f = reused.function("f")
        reused.output("z", reused.neuron(SUM, reused.neuron(f, x1), reused.neuron(f, x2)))
        return [models.additive(1), shared, reused]


class SeparableUniqueness(Theorem):
    """Uniqueness of the separable model with given families (the paper's Step 4, case 1).

    Equation
    --------
    z = sum_i sum_j c_ij phi_i(x) psi_j(y)  (no functional equation)

    General solution
    ----------------
    Two representations give the same z exactly when
    sum_ij (c_ij - c*_ij) phi_i(x) psi_j(y) = 0, so c = c* when both given
    families are linearly independent (the products are then linearly
    independent).

    Conditions
    ----------
    phi_0..phi_m and psi_0..psi_n given and linearly independent; x and y
    vary independently.  Then no further constraint is needed.

    Reference
    ---------
    Iglesias, Echevarria & Galvez (2004), Step 4 case 1, eqs. (11)-(12);
    Castillo, Cobo, Gutierrez & Pruneda (1999), separable functional
    networks; Aczel (1966), p. 160.
    """

    name = "separable_uniqueness"
    step = 4
    reference = (
        "Iglesias, Echevarria & Galvez (2004), Step 4 case 1; "
        "Castillo, Cobo, Gutierrez & Pruneda (1999), separable networks"
    )

    def candidates(self, net):
        constants = None
        for name, source in _single_sources(net):
            found = self._tensor(net, name)
            if found is not None:
                link = link_expressions(net)[name][0]  # the tensor stays one indexed Sum
            else:
                found = self._family(net, name, source)
                if found is not None:
                    link = found.pop("link")
                elif family_sum(net, source) is not None:
                    continue  # no constants: not separable (see _single_links)
                else:
                    link = link_expressions(net)[name][0]
                    if constants is None:
                        constants = {sympy.Symbol(c) for c in net.constants}
                    found = self._terms(net, link, constants)
            if found is not None:
                yield Match(self.name, name, sympy.Eq(sympy.Symbol(name), link, evaluate=False), found)

    @staticmethod
    def _tensor(net, output):
        """The match of a tensor neuron over two whole families of distinct inputs (read from the graph)."""
        neuron = net.neurons.get(net.outputs[output][0])
        if neuron is None or not neuron.function.is_operator or neuron.function.name != "tensor":
            return None
        sides = _tensor_sides(net, neuron)
        if sides is None or sides[0][1] == sides[1][1] or not all(u in net.input_names for _, u in sides):
            return None
        sides = sorted(sides, key=lambda side: net.input_names.index(side[1]))
        families = net.families()
        return {"args": tuple(sympy.Symbol(u) for _, u in sides),
                "families": tuple(sorted(member_name(f, i) for i in range(len(families[f]))) for f, _ in sides),
                "functions": set()}

    @staticmethod
    def _family(net, output, source):
        """The match of ``sum_ij c_ij phi_i(x) psi_j(y)`` over two whole given families, read from
        the graph (what :meth:`_terms` finds in the written-out link), with its link: the
        indexed sum when the constants are named ``c_i_j``, else the written-out one."""
        found = family_separable(net, source)
        if found is None or any(member_kinds(net, f) != {"given"} for f, _ in found.factors):
            return None
        values = {u: sympy.Symbol(u) if net._kinds[u] == "input" else net.expression(u)
                  for _, u in found.factors}
        order = sorted(range(2), key=lambda k: (input_position(net, values[found.factors[k][1]]), k))
        args = tuple(values[found.factors[k][1]] for k in order)
        if not independent(*args):
            return None
        if found.prefix is None:
            link = link_expressions(net)[output][0]
        else:
            taken = {s.name for a in args for s in a.free_symbols}
            i, j = (sympy.Symbol(fresh_name(base, taken)) for base in ("i", "j"))
            link = found.indexed((i, j), values)
        families = tuple(sorted(member_name(found.factors[k][0], n) for n in range(found.shape[k]))
                         for k in order)
        return {"args": args, "families": families, "functions": set(), "link": link}

    @staticmethod
    def _terms(net, link, constants):
        families = {}, {}
        used = set()
        args = None
        for term in sympy.Add.make_args(link):
            factors = sympy.Mul.make_args(term)
            coeff = [f for f in factors if f in constants]
            funcs = [f for f in factors if f not in constants]
            if len(coeff) != 1 or coeff[0] in used or len(funcs) != 2:
                return None
            used.add(coeff[0])
            if not all(isinstance(f, AppliedUndef) and applied_known(net, f, 1) for f in funcs):
                return None
            pair = sorted(funcs, key=lambda f: (input_position(net, f.args[0]), str(f)))
            here = tuple(f.args[0] for f in pair)
            if args is None:
                args = here
            if here != args:
                return None
            for side, f in zip(families, pair):
                side[f.func.__name__] = f
        if args is None or not independent(*args):
            return None
        n_terms = len(sympy.Add.make_args(link))
        if n_terms != len(families[0]) * len(families[1]) or n_terms < 1:
            return None
        return {"args": args, "families": tuple(sorted(f) for f in families), "functions": set()}

    def apply(self, net, match):
        (x, y), (phi, psi) = match.data["args"], match.data["families"]
        return self.make_step(
            match,
            conditions=(
                MathText(f"${{{', '.join(phi)}}}$ linearly independent functions of ${x}$"),
                MathText(f"${{{', '.join(psi)}}}$ linearly independent functions of ${y}$"),
                "then the coefficients are unique: no constraint is needed",
            ),
            network=net,
            note=(
                f"'{match.site}' is a linear combination of products of given functions; "
                f"its {len(phi) * len(psi)} coefficients are unique."
            ),
        )

    @classmethod
    def examples(cls):
        from .. import models

        net = Network("user separable")
        a, b = net.inputs("a", "b")
        u = net.functions("u", 2, known=True)
        v = net.functions("v", 1, known=True)
        products = [net.neuron(PRODUCT, net.neuron(v[0], b), net.neuron(u[i], a)) for i in (1, 0)]
        net.output("out", net.neuron(SUM, *products, weights=["k1", "k0"]))
        return [models.separable(1, 2), net]

    @classmethod
    def near_misses(cls):
        net = Network("incomplete separable")
        x, y = net.inputs("x", "y")
        phi = net.functions("phi", 2, known=True)
        psi = net.functions("psi", 2, known=True)
        prods = [net.neuron(PRODUCT, net.neuron(phi[i], x), net.neuron(psi[i], y)) for i in range(2)]
        net.output("z", net.neuron(SUM, *prods, weights=["c_0", "c_1"]))
        same = Network("separable on one variable")
        x = same.input("x")
        phi = same.functions("phi", 1, known=True)
        psi = same.functions("psi", 1, known=True)
        same.output("z", same.neuron(SUM, same.neuron(PRODUCT, same.neuron(phi[0], x),
                                                      same.neuron(psi[0], x)), weights=["c"]))
        return [net, same]
