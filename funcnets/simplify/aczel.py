"""Aczel's theorem on sum_k f_k(x) g_k(y) = 0, for families that are to be learned.

The paper's Theorem 2 (Aczel 1966, p. 160) solves the bilinear equation
whatever the functions are; :mod:`funcnets.simplify.tensor` uses it when one
family on each side is given.  This module handles the paper's Step 4,
case 2: every function of both sides is unknown.

When both links are sums over whole families (``net.functions`` in a loop,
in any order), the equation is read from the graph
(:func:`funcnets.simplify.bilinear.family_site`) and solved at family
level: the matched equation and the result are single ``sympy.Sum`` objects,
the solutions (:class:`AczelSolutions`) and the constraints
(:class:`DeltaConstraints`) are written out one member at a time when read,
and a network that is nothing but that equation gets its simplified network
without a sympy expression per member.  Matching and solving then cost the
same for families of any size (the new network's neurons aside); written out,
the step is the one the term-by-term matcher finds in the expanded links, its
members paired in index order.

Examples
--------
>>> import funcnets as fn
>>> from funcnets.simplify import simplify
>>> net = AczelBilinear.examples()[0]
>>> result = simplify(net)
>>> result.expressions["P"]
p_0(s)*q_0(t) + p_1(s)*q_1(t)
>>> result.constraints[:2]
[Eq(p_0(s_0), 1), Eq(p_0(s_1), 0)]
"""

from collections.abc import Mapping

import sympy

from ..network import PRODUCT, SUM, Network
from ..network.families import FamilyRelations, Member, member_name
from ..network.mathtext import MathText
from .base import Match, Theorem
from .bilinear import FamilyForm, bilinear_sites
from .matching import fresh_name, taken_names
from .rebuild import rebuild

__all__ = ["AczelBilinear", "AczelSolutions", "DeltaConstraints"]


def _fresh_family(base, count, taken):
    """A family name ``base`` (or ``base1``...) none of whose members ``base_k`` is taken."""
    name, k = base, 0
    while any(f"{name}_{i}" in taken for i in range(count)) or name in taken:
        k += 1
        name = f"{base}{k}"
    taken.update(f"{name}_{i}" for i in range(count))
    return name


class AczelBilinear(Theorem):
    """Aczel's theorem on sum_k f_k(x) g_k(y) = 0 with every function unknown (Aczel 1966, p. 160).

    Equation
    --------
    sum_{k=1}^{n1} a_k(s) b_k(t) = sum_{l=1}^{n2} c_l(s) d_l(t),
    that is sum_k F_k(s) G_k(t) = 0 with F = (a, -c) and G = (b, d).

    General solution
    ----------------
    F(s) = phi(s) A, G(t) = psi(t) B with phi, psi systems of r and n1+n2-r
    linearly independent functions and A B^T = 0 (the paper's Theorem 2).
    Both sides are therefore any function of rank r = min(n1, n2):
    P(s, t) = sum_{k<r} p_k(s) q_k(t).

    Conditions
    ----------
    s and t vary independently.  p and q are unique up to p -> p A,
    q -> q A^-T (A invertible); choosing points s_0..s_{r-1} where the matrix
    [p_k(s_l)] is invertible, the constraints p_k(s_l) = delta_kl make them
    unique.  Approximating p = phi B and q = psi C in given bases reduces
    the network to the tensor product of Theorem 1 (the paper's Step 4,
    case 2).

    Reference
    ---------
    J. Aczel, Lectures on Functional Equations and Their Applications,
    Academic Press, 1966, p. 160; Iglesias, Echevarria & Galvez (2004),
    Theorem 2 and Step 4 case 2; Castillo, Cobo, Gutierrez & Pruneda (1999).
    """

    name = "aczel_bilinear"
    step = 3
    reference = (
        "Aczel (1966), p. 160; Iglesias, Echevarria & Galvez (2004), Theorem 2 and Step 4; "
        "Castillo, Cobo, Gutierrez & Pruneda (1999)"
    )

    def candidates(self, net):
        for site, form in bilinear_sites(net, lambda sides: sides == ["both", "both"], families=True):
            if isinstance(form, FamilyForm):  # read from the graph: four distinct families
                if len(set(form.families)) == 4:
                    yield Match(self.name, site.name, site.equation(), {"family": form})
                continue
            names = [e.func.__name__ for side in form.sides for pair in side for e in pair]
            if len(set(names)) != len(names):
                continue
            yield Match(self.name, site.name, site.equation(), {"form": form})

    def apply(self, net, match):
        if "family" in match.data:
            return self._apply_family(net, match)
        form = match.data["form"]
        short, long_ = sorted(form.sides, key=len)
        plan = _Plan(net, form.s, form.t, len(short), len(long_))
        p = [sympy.Function(member_name(plan.p, k)) for k in range(plan.r)]
        q = [sympy.Function(member_name(plan.q, k)) for k in range(plan.r)]
        solution = {}
        for side in (short, long_):
            for k, (a, b) in enumerate(side):
                solution[a.func.__name__] = sympy.Lambda(plan.sv, p[k](plan.sv)) if k < plan.r else plan.zero_s
                solution[b.func.__name__] = sympy.Lambda(plan.tv, q[k](plan.tv)) if k < plan.r else plan.zero_t
        result = plan.written()
        network = rebuild(net, {match.site: result}, solution, plan.new_functions())
        return self._step(match, plan, solution, result, network)

    def _apply_family(self, net, match):
        """The same step read from the graph: solutions and constraints built on demand."""
        form = match.data["family"]
        order = sorted(range(2), key=lambda i: form.sizes[i])  # the shorter side first (stable)
        sides = tuple((*form.sides[i], form.sizes[i]) for i in order)
        plan = _Plan(net, form.s, form.t, sides[0][2], sides[1][2])
        solution = AczelSolutions(sides, (plan.p, plan.q), plan.r, (plan.sv, plan.tv))
        if _only_the_site(net, form):
            network = plan.network(net, match.site, form.units)
        else:
            network = rebuild(net, {match.site: plan.written()}, solution, plan.new_functions())
        return self._step(match, plan, solution, plan.indexed(form.index()), network)

    def _step(self, match, plan, solution, result, network):
        s, t, r, pn, qn = plan.s, plan.t, plan.r, plan.p, plan.q
        return self.make_step(
            match,
            solution=solution,
            result=result,
            conditions=(
                MathText(f"${s}$ and ${t}$ vary independently"),
                MathText(f"${pn}_0..{pn}_{r - 1}$ and ${qn}_0..{qn}_{r - 1}$ linearly independent "
                         f"(a representation of minimal rank {r})"),
                MathText(f"the matrix $[{pn}_k(s_l)]$ is invertible at the points "
                         f"${', '.join(point.name for point in plan.points)}$"),
                MathText("general solution: $F(s) = phi(s) A$, $G(t) = psi(t) B$ with $A B^T = 0$; "
                         "the solution listed for the original functions is one representative"),
            ),
            constraints=DeltaConstraints(pn, plan.points),
            gauge={pt: None for pt in plan.points},
            network=network,
            note=(
                f"Both links of '{match.site}' are sums of products of unknown functions of "
                f"{s} and of {t}; by Aczel's theorem the output is any function of rank "
                f"{r} = min({plan.sizes[0]}, {plan.sizes[1]}), with {2 * r} unknown functions "
                f"instead of {2 * (plan.sizes[0] + plan.sizes[1])}.  In given bases it becomes "
                f"the tensor product of Theorem 1."
            ),
        )

    @classmethod
    def examples(cls):
        return [_learned_tensor(1, 1), _learned_tensor(2, 1, swap=True)]

    @classmethod
    def near_misses(cls):
        from .. import models

        return [models.tensor_product_surface(1, 1), _learned_tensor(1, 1, same_variable=True),
                _learned_tensor(1, 1, repeated=True)]


class _Plan:
    """The new names of an application: families p, q of rank r, the points s_l, the variables."""

    def __init__(self, net, s, t, short, long_):
        self.s, self.t, self.r, self.sizes = s, t, short, (short, long_)
        taken = taken_names(net)
        self.p, self.q = _fresh_family("p", short, taken), _fresh_family("q", short, taken)
        self.sv = s if isinstance(s, sympy.Symbol) else sympy.Symbol("s")
        self.tv = t if isinstance(t, sympy.Symbol) else sympy.Symbol("t")
        self.zero_s = sympy.Lambda(self.sv, sympy.Integer(0))
        self.zero_t = sympy.Lambda(self.tv, sympy.Integer(0))
        base = s.name if isinstance(s, sympy.Symbol) else "s"
        self.points = tuple(sympy.Symbol(fresh_name(f"{base}_{l}", taken)) for l in range(short))

    def written(self):
        """``p_0(s) q_0(t) + ...`` unevaluated, in index order (the order of Fig. 2's neurons)."""
        p = [sympy.Function(member_name(self.p, k)) for k in range(self.r)]
        q = [sympy.Function(member_name(self.q, k)) for k in range(self.r)]
        return sympy.Add(*[sympy.Mul(p[k](self.s), q[k](self.t), evaluate=False)
                           for k in range(self.r)], evaluate=False)

    def indexed(self, k):
        """``Sum(p_k(s) q_k(t), (k, 0, r - 1))``."""
        body = Member(sympy.Symbol(self.p), k, self.s) * Member(sympy.Symbol(self.q), k, self.t)
        return sympy.Sum(body, (k, 0, self.r - 1))

    def new_functions(self):
        new = {}
        for family in (self.p, self.q):
            new.update({member_name(family, k): {"arity": 1, "family": family, "index": k}
                        for k in range(self.r)})
        return new

    def network(self, net, site, units):
        """The simplified network built directly: what :func:`rebuild` makes of :meth:`written`.

        Only for a network that is nothing but the site on two inputs
        (:func:`_only_the_site`): the same calls in the same order, so the
        same network, without writing the sum out in sympy.
        """
        new = Network(net.name)
        handles = {name: new.input(name) for name in net.input_names}
        s_unit, t_unit = (handles[u] for u in units)
        terms = []
        for k in range(self.r):
            p = new.function(member_name(self.p, k), 1, _family=self.p, _index=k)
            ps = new.neuron(p, s_unit)
            q = new.function(member_name(self.q, k), 1, _family=self.q, _index=k)
            terms.append(new.neuron(PRODUCT, ps, new.neuron(q, t_unit)))
        new.output(site, terms[0] if self.r == 1 else new.neuron(SUM, *terms))  # a sum of one term is the term
        return new


def _only_the_site(net, form):
    """True when ``net`` is the site and its two family sums on two inputs, nothing else."""
    if net.output_names != (form.site,) or len(net._links) != 1:
        return False
    if any(net._kinds[u] != "input" for u in form.units):
        return False
    # each sum is its SUM, one PRODUCT per index and the two member neurons of each product
    return len(net._neurons) == 2 + 3 * sum(form.sizes)


class AczelSolutions(Mapping):
    """The solution of an Aczel step read from the graph, one member at a time.

    For the shorter side ``(a, b)`` and the longer side ``(c, d)`` of
    ``sum_k a_k(s) b_k(t) = sum_l c_l(s) d_l(t)`` with rank ``r``:
    ``a_k = c_k = p_k`` and ``b_k = d_k = q_k`` for ``k < r``, ``c_l = d_l = 0``
    beyond.  A mapping member name -> ``sympy.Lambda`` in the order the
    written-out step lists them (a_0, b_0, a_1, ..., then c_0, d_0, ...),
    built when asked for; :attr:`indexed` gives the four family-level
    solutions.

    >>> s, t = sympy.symbols("s t")
    >>> sol = AczelSolutions((("a", "b", 1), ("c", "d", 2)), ("p", "q"), 1, (s, t))
    >>> list(sol), sol["b_0"], sol["c_1"]
    (['a_0', 'b_0', 'c_0', 'd_0', 'c_1', 'd_1'], Lambda(t, q_0(t)), Lambda(s, 0))
    >>> sol.indexed["c"]
    Lambda((k, s), Piecewise((p_k(s), k < 1), (0, True)))
    """

    def __init__(self, sides, new, rank, variables):
        self.sides, self.new, self.rank, self.variables = sides, new, rank, variables
        self._built = {}

    def _find(self, name):
        """``(position on its side (s 0, t 1), index)`` of a solved member; KeyError otherwise."""
        for family_s, family_t, size in self.sides:
            for position, family in enumerate((family_s, family_t)):
                index = name[len(family) + 1:] if isinstance(name, str) and name.startswith(f"{family}_") else ""
                if index.isdigit() and member_name(family, int(index)) == name and int(index) < size:
                    return position, int(index)
        raise KeyError(name)

    def __getitem__(self, name):
        if name not in self._built:
            position, k = self._find(name)
            x = self.variables[position]
            body = (sympy.Function(member_name(self.new[position], k))(x) if k < self.rank
                    else sympy.Integer(0))
            self._built[name] = sympy.Lambda(x, body)
        return self._built[name]

    def __iter__(self):
        for family_s, family_t, size in self.sides:
            for k in range(size):
                yield member_name(family_s, k)
                yield member_name(family_t, k)

    def __len__(self):
        return 2 * sum(size for _, _, size in self.sides)

    @property
    def indexed(self):
        """``{family: Lambda((k, x), ...)}``: the solution of each original family."""
        k = sympy.Symbol("k")
        out = {}
        for family_s, family_t, size in self.sides:
            for family, new, x in zip((family_s, family_t), self.new, self.variables):
                member = Member(sympy.Symbol(new), k, x)
                body = member if size <= self.rank else sympy.Piecewise((member, k < self.rank), (0, True))
                out[family] = sympy.Lambda((k, x), body)
        return out

    def __repr__(self):
        families = ", ".join(f for side in self.sides for f in side[:2])
        return f"<AczelSolutions of {families}: {len(self)} members>"


class DeltaConstraints(FamilyRelations):
    """The constraints ``p_k(s_l) = delta_kl`` (k, l < r), built when read.

    A sequence of ``sympy.Eq`` in the order k, then l (what a written-out
    list holds, and equal to it); :attr:`indexed` is the one family-level
    relation and :attr:`functions` the constrained functions' names, both
    without writing the r**2 relations.

    >>> s = sympy.symbols("s_0 s_1")
    >>> c = DeltaConstraints("p", s)
    >>> len(c), c[1], list(c) == [sympy.Eq(sympy.Function("p_0")(s[0]), 1), c[1], c[2], c[3]]
    (4, Eq(p_0(s_1), 0), True)
    >>> c.indexed
    Eq(p_k(s[l]), KroneckerDelta(k, l))
    """

    def __init__(self, family, points):
        self.family, self.points = family, tuple(points)

    def __len__(self):
        return len(self.points) ** 2

    def _relation(self, i):
        k, l = divmod(i, len(self.points))
        value = sympy.Integer(1 if k == l else 0)
        return sympy.Eq(sympy.Function(member_name(self.family, k))(self.points[l]), value, evaluate=False)

    def __eq__(self, other):
        if isinstance(other, DeltaConstraints):
            return (self.family, self.points) == (other.family, other.points)
        return super().__eq__(other)

    __hash__ = None

    @property
    def functions(self):
        """The names of the constrained functions, ``p_0 .. p_{r-1}``."""
        return {member_name(self.family, k) for k in range(len(self.points))}

    @property
    def indexed(self):
        """``Eq(p_k(s[l]), KroneckerDelta(k, l))``, k, l = 0 .. r - 1; ``s[l]`` is ``points[l]``.

        The stem ``s`` is that of points named ``s_0, s_1, ...`` (else ``x``).
        """
        k, l = sympy.symbols("k l", integer=True)
        point = sympy.IndexedBase(_stem(self.points))[l]
        return sympy.Eq(Member(sympy.Symbol(self.family), k, point), sympy.KroneckerDelta(k, l),
                        evaluate=False)

    def __repr__(self):
        r = len(self.points)
        return f"<DeltaConstraints {self.family}_k({_stem(self.points)}[l]) = delta_kl, k, l < {r}>"


def _stem(points):
    """``s`` for the points ``s_0, s_1, ...``; ``x`` for points named otherwise."""
    stem = points[0].name.rsplit("_", 1)[0] if points else "x"
    regular = all(point.name == f"{stem}_{l}" for l, point in enumerate(points))
    return stem if regular and stem else "x"


def _learned_tensor(m, n, swap=False, same_variable=False, repeated=False):
    """Fig. 1 of the paper with the families f and f* to be learned (Step 4, case 2)."""
    label = " (same variable)" if same_variable else " (one family on both variables)" if repeated else ""
    net = Network("learned families" + label)
    s, t = net.inputs("s", "t")
    t_arg = s if same_variable else t
    f, fstar = net.functions("f", m + 1), net.functions("f*", n + 1)
    alpha, beta = net.functions("alpha", n + 1), net.functions("beta", m + 1)
    if repeated:
        fstar = f[: n + 1]  # one unknown family applied to both variables
    left = [net.neuron(PRODUCT, net.neuron(alpha[j], s), net.neuron(fstar[j], t_arg))
            for j in range(n + 1)]
    right = [net.neuron(PRODUCT, net.neuron(beta[i], t), net.neuron(f[i], s)) for i in range(m + 1)]
    links = [net.neuron(SUM, *left), net.neuron(SUM, *right)]
    net.output("P", *(links[::-1] if swap else links))
    return net
