"""The tensor-product characterization: the paper's Theorem 1, Fig. 1 -> Fig. 2.

Examples
--------
>>> import funcnets as fn
>>> from funcnets.simplify import simplify
>>> result = simplify(fn.models.tensor_product_surface(1, 1))
>>> result.expressions["P"]
P_0_0*f*_0(t)*f_0(s) + P_0_1*f*_1(t)*f_0(s) + P_1_0*f*_0(t)*f_1(s) + P_1_1*f*_1(t)*f_1(s)
"""

from collections.abc import Mapping

import sympy

from ..network import PRODUCT, SUM, Network
from ..network.families import Member, family_sum, member_name, tensor_sum
from ..network.mathtext import MathText
from .base import Match, Theorem
from .bilinear import bilinear_sites
from .matching import fresh_name, natural_key, taken_names
from .rebuild import rebuild

__all__ = ["TensorProduct", "TensorSolutions"]


def _variable(expr, fallback):
    return expr if isinstance(expr, sympy.Symbol) else sympy.Symbol(fallback)


class TensorProduct(Theorem):
    """Tensor-product surfaces (Iglesias et al. 2004, Theorem 1; Castillo and Iglesias 1997).

    Equation
    --------
    sum_{j=0}^{n} alpha_j(s) f*_j(t) = sum_{i=0}^{m} beta_i(t) f_i(s)

    with the families f_0..f_m (of s) and f*_0..f*_n (of t) given and the
    alpha_j, beta_i unknown: surfaces whose isoparametric curves s = s0 and
    t = t0 lie in the spans of the two families (the paper's eq. 4).

    General solution
    ----------------
    P(s, t) = sum_{i=0}^{m} sum_{j=0}^{n} P_ij f_i(s) f*_j(t)  (the paper's eq. 10),
    alpha_j(s) = sum_i P_ij f_i(s),  beta_i(t) = sum_j P_ij f*_j(t),
    with an arbitrary (m+1) x (n+1) matrix of constants P_ij.

    Conditions
    ----------
    Each given family is linearly independent.  The two sides' variables are
    independent (built from disjoint inputs).  Then the solution is general and
    the P_ij are unique (no further uniqueness constraints).

    Reference
    ---------
    A. Iglesias, G. Echevarria, A. Galvez, Functional networks for B-spline
    surface reconstruction, Future Gener. Comput. Syst. 20 (2004), Theorem 1,
    eqs. (4), (10), Figs. 1-2; E. Castillo, A. Iglesias, Some characterizations
    of families of surfaces using functional equations, ACM Trans. Graph. 16
    (1997) 296-318; proved with Aczel (1966), p. 160.
    """

    name = "tensor_product"
    step = 3
    reference = (
        "Iglesias, Echevarria & Galvez (2004), Theorem 1, eqs. (4) and (10); "
        "Castillo & Iglesias (1997); Aczel (1966), p. 160"
    )

    def candidates(self, net):
        found = list(self._family_candidates(net))
        if found:  # Fig. 1 recognized at family level: no sympy term per member
            yield from found
            return
        for site, form in bilinear_sites(net, lambda sides: sides == ["s", "t"]):
            found = self._families(net, form)
            if found is not None:
                yield Match(self.name, site.name, site.equation(), {"form": form, **found})

    @staticmethod
    def _families(net, form):
        """The given families on s and t and the unknown functions paired with them."""
        orientation = form.unknown_sides(net)
        left = form.sides[orientation.index("s")]  # alpha_j(s) g_j(t)
        right = form.sides[orientation.index("t")]  # h_i(s) beta_i(t)
        alpha = {g.func.__name__: a for a, g in left}
        beta = {h.func.__name__: b for h, b in right}
        if len(alpha) != len(left) or len(beta) != len(right):
            return None
        unknown = [a.func.__name__ for a, _ in left] + [b.func.__name__ for _, b in right]
        if len(set(unknown)) != len(unknown):
            return None
        return {
            "s_family": sorted(beta, key=natural_key),
            "t_family": sorted(alpha, key=natural_key),
            "alpha": alpha,
            "beta": beta,
        }

    # -- family level --------------------------------------------------------------------
    def _family_candidates(self, net):
        """Fig. 1 read from the graph: a network that is exactly two family sums into one output.

        ``sum_k A_k(s) B_k(t) = sum_k C_k(t) D_k(s)`` with A, C unknown, B, D
        given, s and t distinct inputs.  Anything else (upstream variables,
        other outputs or neurons) is left to the term-by-term matcher.
        """
        outputs = net.output_names
        if len(outputs) != 1 or net.units or len(net._links[outputs[0]]) != 2:
            return
        site = outputs[0]
        sums = [family_sum(net, src) for src in net._links[site]]
        if None in sums:
            return
        oriented = [_orient(net, fs) for fs in sums]
        if None in oriented:
            return
        (A, s, B, t), (C, t2, D, s2) = oriented
        if (s, t) != (s2, t2):
            (A, s, B, t), (C, t2, D, s2) = oriented[::-1]
        if (s, t) != (s2, t2) or s == t or s not in net.input_names or t not in net.input_names:
            return
        if net.input_names.index(s) > net.input_names.index(t):  # s is the first input
            (A, s, B, t), (C, t, D, s) = (C, t, D, s), (A, s, B, t)
        # each sum is its SUM, a PRODUCT per index and the two member neurons of each product,
        # none shared (the products of one sum pair other families than those of the other)
        if len(net._neurons) != 2 + 3 * (sums[0].size + sums[1].size):
            return
        k = sympy.Symbol("k")
        left, right = (fs.indexed(k) for fs in sums)
        equation = sympy.Eq(left, right, evaluate=False)
        yield Match(self.name, site, equation, {"family": (s, t, A, B, C, D)})

    def _apply_family(self, net, match):
        s, t, A, B, C, D = match.data["family"]
        M, N = net._family_index.size(D), net._family_index.size(B)
        prefix = _free_prefix(net, match.site, M, N)
        new = Network(net.name)
        units = {name: new.input(name) for name in net.input_names}
        rows = [new.neuron(f, units[s]) for f in new.functions(D, M, known=True)]
        cols = [new.neuron(f, units[t]) for f in new.functions(B, N, known=True)]
        new.output(match.site, new.tensor(rows, cols, constants=prefix))
        i, j = sympy.symbols("i j")
        sv, tv = sympy.Symbol(s), sympy.Symbol(t)
        return self.make_step(
            match,
            solution=TensorSolutions(prefix, (A, C), (D, B), (M, N), (sv, tv)),
            result=tensor_sum(prefix, (D, M), sv, (B, N), tv, i, j),
            conditions=(
                MathText(f"${{{_listed(D, M)}}}$ linearly independent functions of ${s}$"),
                MathText(f"${{{_listed(B, N)}}}$ linearly independent functions of ${t}$"),
            ),
            network=new,
            note=_note(match.site, M, N),
        )

    def apply(self, net, match):
        if "family" in match.data:
            return self._apply_family(net, match)
        form, hs, gs = match.data["form"], match.data["s_family"], match.data["t_family"]
        s, t = form.s, form.t
        taken = taken_names(net)
        P = [[sympy.Symbol(fresh_name(f"{match.site}_{i}_{j}", taken)) for j in range(len(gs))]
             for i in range(len(hs))]
        h = [sympy.Function(name) for name in hs]
        g = [sympy.Function(name) for name in gs]
        terms = [sympy.Mul(P[i][j], sympy.Mul(h[i](s), g[j](t), evaluate=False), evaluate=False)
                 for i in range(len(hs)) for j in range(len(gs))]
        result = sympy.Add(*terms, evaluate=False)
        sv, tv = _variable(s, "s"), _variable(t, "t")
        solution = {}
        for j, name in enumerate(gs):
            alpha = match.data["alpha"][name].func.__name__
            solution[alpha] = sympy.Lambda(sv, sympy.Add(*(P[i][j] * h[i](sv) for i in range(len(hs)))))
        for i, name in enumerate(hs):
            beta = match.data["beta"][name].func.__name__
            solution[beta] = sympy.Lambda(tv, sympy.Add(*(P[i][j] * g[j](tv) for j in range(len(gs)))))
        first = [hi(s) for hi in h] + [gj(t) for gj in g]
        network = rebuild(net, {match.site: result}, solution, {}, first=first)
        return self.make_step(
            match,
            solution=solution,
            result=result,
            conditions=(
                MathText(f"${{{', '.join(hs)}}}$ linearly independent functions of ${s}$"),
                MathText(f"${{{', '.join(gs)}}}$ linearly independent functions of ${t}$"),
            ),
            network=network,
            note=_note(match.site, len(hs), len(gs)),
        )

    @classmethod
    def examples(cls):
        from .. import models

        return [
            models.tensor_product_surface(2, 1),
            models.tensor_product_surface(0, 0),
            _user_tensor(),
            _upstream_tensor(),
        ]

    @classmethod
    def near_misses(cls):
        return [_same_variable(), _same_orientation(), _all_given()]


def _note(site, M, N):
    return (f"Coincident links of '{site}' state that its isoparametric curves lie in the spans "
            f"of the given families; the output is a tensor product with a {M} x {N} matrix of "
            f"unknown constants, unique because the families are linearly independent.")


def _listed(family, size):
    return ", ".join(member_name(family, i) for i in range(size))


def _free_prefix(net, site, M, N):
    """The prefix of the tensor constants: ``site``, or a fresh name when ``site_i_j`` is taken."""
    constants = net.constants

    def clash(prefix, taken):
        return any(taken(f"{prefix}_{i}_{j}") for i, j in ((0, 0), (M - 1, N - 1))) or any(
            name.startswith(f"{prefix}_") for name in constants)

    # membership in taken_names(net) without building that set (it holds every neuron)
    if not clash(site, lambda name: name in net._kinds or name in net._functions or name in constants):
        return site
    taken, prefix = taken_names(net), site
    while clash(prefix, taken.__contains__):
        prefix = fresh_name(prefix, taken)
    return prefix


def _orient(net, fs):
    """``(unknown family, its unit, given family, its unit)`` of a family sum, else None."""
    (fa, ua), (fb, ub) = fs.factors
    first = [net._functions[net._family_index.members[fam][0]] for fam in (fa, fb)]
    kinds = [f.is_unknown for f in first]
    given = [f.is_given for f in first]
    if kinds == [True, False] and given[1]:
        return fa, ua, fb, ub
    if kinds == [False, True] and given[0]:
        return fb, ub, fa, ua
    return None


class TensorSolutions(Mapping):
    """The solutions ``alpha_j(s) = sum_i P_ij f_i(s)`` and ``beta_i(t) = sum_j P_ij f*_j(t)``.

    A mapping member name -> ``sympy.Lambda``, built on demand (a member at a
    time), so that an 80 x 80 surface does not write 160 sums of 80 terms
    unless they are asked for; :attr:`indexed` gives the two family-level
    solutions.

    >>> sol = TensorSolutions("P", ("alpha", "beta"), ("f", "f*"), (2, 3), sympy.symbols("s t"))
    >>> len(sol), sol["alpha_1"]
    (5, Lambda(s, P_0_1*f_0(s) + P_1_1*f_1(s)))
    >>> sol.indexed["beta"]
    Lambda((k, t), Sum(f*_j(t)*P[k, j], (j, 0, 2)))
    """

    def __init__(self, prefix, unknown, given, shape, variables):
        self.prefix, self.unknown, self.given = prefix, unknown, given
        self.shape, self.variables = shape, variables
        self._built = {}

    @property
    def _keys(self):
        (A, C), (M, N) = self.unknown, self.shape
        return [member_name(A, j) for j in range(N)] + [member_name(C, i) for i in range(M)]

    def _position(self, name):
        """``j`` for ``alpha_j``, ``N + i`` for ``beta_i``; KeyError for names it does not solve."""
        (A, C), (M, N) = self.unknown, self.shape
        for family, size, offset in ((A, N, 0), (C, M, N)):
            index = name[len(family) + 1:] if isinstance(name, str) and name.startswith(f"{family}_") else ""
            if index.isdigit() and member_name(family, int(index)) == name and int(index) < size:
                return offset + int(index)
        raise KeyError(name)

    def __getitem__(self, name):
        if name not in self._built:
            k = self._position(name)
            (D, B), (M, N), (s, t) = self.given, self.shape, self.variables
            P = self.prefix
            if k < N:  # alpha_j(s) = sum_i P_ij f_i(s)
                body = sympy.Add(*(sympy.Symbol(f"{P}_{i}_{k}") * sympy.Function(member_name(D, i))(s)
                                   for i in range(M)))
                self._built[name] = sympy.Lambda(s, body)
            else:  # beta_i(t) = sum_j P_ij f*_j(t)
                i = k - N
                body = sympy.Add(*(sympy.Symbol(f"{P}_{i}_{j}") * sympy.Function(member_name(B, j))(t)
                                   for j in range(N)))
                self._built[name] = sympy.Lambda(t, body)
        return self._built[name]

    def __iter__(self):
        return iter(self._keys)

    def __len__(self):
        return self.shape[0] + self.shape[1]

    @property
    def indexed(self):
        """``{family: Lambda((k, x), Sum(...))}``: the two solutions at family level."""
        (A, C), (D, B), (M, N), (s, t) = self.unknown, self.given, self.shape, self.variables
        i, j, k = sympy.symbols("i j k")
        P = sympy.IndexedBase(self.prefix)
        return {
            A: sympy.Lambda((k, s), sympy.Sum(P[i, k] * Member(sympy.Symbol(D), i, s), (i, 0, M - 1))),
            C: sympy.Lambda((k, t), sympy.Sum(P[k, j] * Member(sympy.Symbol(B), j, t), (j, 0, N - 1))),
        }

    def __repr__(self):
        return f"<TensorSolutions of {', '.join(self.unknown)}: {len(self)} members>"


def _user_tensor():
    """Fig. 1 typed in by a user: other names, sizes 3 and 2, links and factors swapped."""
    net = Network("user tensor product")
    u, v = net.inputs("u", "v")
    a = net.functions("a", 3, known=True)
    b = net.functions("b", 2, known=True)
    p = net.functions("p", 2)
    q = net.functions("q", 3)
    right = [net.neuron(PRODUCT, net.neuron(a[i], u), net.neuron(q[i], v)) for i in (2, 0, 1)]
    left = [net.neuron(PRODUCT, net.neuron(b[j], v), net.neuron(p[j], u)) for j in (1, 0)]
    net.output("height", net.neuron(SUM, *right), net.neuron(SUM, *left))
    return net


def _upstream_tensor():
    """Fig. 1 on variables computed upstream: s = h(x), t = x2 (a given h)."""
    net = Network("upstream tensor product")
    x1, x2 = net.inputs("x1", "x2")
    h = net.function("h", known=True)
    s = net.neuron(h, x1)
    f = net.functions("f", 2, known=True)
    g = net.functions("g", 2, known=True)
    al, be = net.functions("al", 2), net.functions("be", 2)
    left = [net.neuron(PRODUCT, net.neuron(al[j], s), net.neuron(g[j], x2)) for j in range(2)]
    right = [net.neuron(PRODUCT, net.neuron(be[i], x2), net.neuron(f[i], s)) for i in range(2)]
    net.output("z", net.neuron(SUM, *left), net.neuron(SUM, *right))
    return net


def _two_sums(label, left, right, one_variable=False):
    """Output z with links sum_k a_k(.) b_k(.) built from ``(family, variable)`` specs.

    ``left`` and ``right`` are pairs of specs; a spec ``("alpha", "s")`` means
    the unknown family alpha applied to s, ``("f*", "t")`` a given family
    (names ending in ``*`` or starting with ``f``/``g`` are given).
    """
    net = Network(label)
    units = {"s": net.input("s")}
    units["t"] = units["s"] if one_variable else net.input("t")
    families = {}
    for name, _ in left + right:
        if name not in families:
            families[name] = net.functions(name, 2, known=True if name in ("f", "g") else None)
    links = []
    for (fa, va), (fb, vb) in (left, right):
        terms = [net.neuron(PRODUCT, net.neuron(families[fa][k], units[va]),
                            net.neuron(families[fb][1 - k if fa == fb else k], units[vb]))
                 for k in range(2)]
        links.append(net.neuron(SUM, *terms))
    net.output("z", *links)
    return net


def _same_variable():
    """Both factors on the same input: alpha_j(s) g_j(s) = beta_i(s) f_i(s); no tensor product."""
    return _two_sums("same variable", (("alpha", "s"), ("g", "t")), (("beta", "t"), ("f", "s")),
                     one_variable=True)


def _same_orientation():
    """Unknown functions of s on both sides: sum alpha_j(s) g_j(t) = sum beta_i(s) f_i(t)."""
    return _two_sums("same orientation", (("alpha", "s"), ("g", "t")), (("beta", "s"), ("f", "t")))


def _all_given():
    """Every function given: an identity between given functions, nothing to solve for."""
    return _two_sums("all given", (("f", "s"), ("g", "t")), (("g", "t"), ("f", "s")))
