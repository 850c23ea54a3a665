"""Aczel's theorem on sum_k f_k(x) g_k(y) = 0, for families that are to be learned.

The paper's Theorem 2 (Aczel 1966, p. 160) solves the bilinear equation
whatever the functions are; :mod:`funcnets.simplify.tensor` uses it when one
family on each side is given.  This module handles the paper's Step 4,
case 2: every function of both sides is unknown.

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

import sympy

from ..network import PRODUCT, SUM, Network
from .base import Match, Theorem
from .bilinear import bilinear_sites
from .matching import fresh_name, taken_names
from .rebuild import rebuild

__all__ = ["AczelBilinear"]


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
        for site, form in bilinear_sites(net, lambda sides: sides == ["both", "both"]):
            names = [e.func.__name__ for side in form.sides for pair in side for e in pair]
            if len(set(names)) != len(names):
                continue
            yield Match(self.name, site.name, site.equation(), {"form": form})

    def apply(self, net, match):
        form = match.data["form"]
        s, t = form.s, form.t
        short, long_ = sorted(form.sides, key=len)
        r = len(short)
        taken = taken_names(net)
        pn, qn = _fresh_family("p", r, taken), _fresh_family("q", r, taken)
        p = [sympy.Function(f"{pn}_{k}") for k in range(r)]
        q = [sympy.Function(f"{qn}_{k}") for k in range(r)]
        result = sympy.Add(*[sympy.Mul(p[k](s), q[k](t), evaluate=False) for k in range(r)],
                           evaluate=False)
        sv = s if isinstance(s, sympy.Symbol) else sympy.Symbol("s")
        tv = t if isinstance(t, sympy.Symbol) else sympy.Symbol("t")
        zero_s, zero_t = sympy.Lambda(sv, sympy.Integer(0)), sympy.Lambda(tv, sympy.Integer(0))
        solution = {}
        for side in (short, long_):
            for k, (a, b) in enumerate(side):
                solution[a.func.__name__] = sympy.Lambda(sv, p[k](sv)) if k < r else zero_s
                solution[b.func.__name__] = sympy.Lambda(tv, q[k](tv)) if k < r else zero_t
        base = s.name if isinstance(s, sympy.Symbol) else "s"
        points = [sympy.Symbol(fresh_name(f"{base}_{l}", taken)) for l in range(r)]
        constraints = tuple(
            sympy.Eq(p[k](points[l]), 1 if k == l else 0) for k in range(r) for l in range(r)
        )
        new = {f"{pn}_{k}": {"arity": 1, "family": pn, "index": k} for k in range(r)}
        new.update({f"{qn}_{k}": {"arity": 1, "family": qn, "index": k} for k in range(r)})
        network = rebuild(net, {match.site: result}, solution, new)
        return self.make_step(
            match,
            solution=solution,
            result=result,
            conditions=(
                f"{s} and {t} vary independently",
                f"{pn}_0..{pn}_{r - 1} and {qn}_0..{qn}_{r - 1} linearly independent "
                f"(a representation of minimal rank {r})",
                f"the matrix [{pn}_k(s_l)] is invertible at the points "
                f"{', '.join(map(str, points))}",
                "general solution: F(s) = phi(s) A, G(t) = psi(t) B with A B^T = 0; the "
                "solution listed for the original functions is one representative",
            ),
            constraints=constraints,
            gauge={pt: None for pt in points},
            network=network,
            note=(
                f"Both links of '{match.site}' are sums of products of unknown functions of "
                f"{s} and of {t}; by Aczel's theorem the output is any function of rank "
                f"{r} = min({len(short)}, {len(long_)}), with {2 * r} unknown functions instead "
                f"of {2 * (len(short) + len(long_))}.  In given bases it becomes the tensor "
                f"product of Theorem 1."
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
