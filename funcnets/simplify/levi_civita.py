"""The Levi-Civita equation f(s + t) = sum_k a_k(s) b_k(t): exponential polynomials.

A function whose translates f(s + t) separate into n products of a function
of s and a function of t spans, with its translates, a space of dimension at
most n closed under translation: it is an exponential polynomial of order n.
The equation is matched on a two-link site whose one link is an unknown
function of a weighted sum of two independent arguments and whose other
link is a sum of n >= 2 products of distinct unknown functions, one of
each argument (n = 1 is Pexider's exponential equation, solved there).

Examples
--------
>>> from funcnets.simplify import simplify
>>> net = LeviCivitaEquation.examples()[0]
>>> net.equations()
[Eq(f(s + t), a_1(s)*b_1(t) + a_2(s)*b_2(t))]
>>> simplify(net).expressions["z"]
c_1*exp(lambda_1*(s + t)) + c_2*exp(lambda_2*(s + t))
"""

import dataclasses

import sympy

from ..network import PRODUCT, SUM, Network
from ..network.mathtext import MathText
from .base import Theorem
from .branches import make_branch
from .exponential_polynomials import branch_solution, structures
from .matching import applied_unknown, independent, product_pairs, taken_names, two_link_candidates
from .rebuild import substitute

__all__ = ["LeviCivitaEquation"]


def _order(blocks):
    return sum(m if kind == "R" else 2 * m for kind, m in blocks)


class LeviCivitaEquation(Theorem):
    """The Levi-Civita equation: translates that separate into n products (Levi-Civita 1913).

    Equation
    --------
    f(w_1 s + w_2 t) = a_1(s) b_1(t) + ... + a_n(s) b_n(t), n >= 2, the
    2 n + 1 functions distinct, w_1 and w_2 nonzero numbers
    (f(s + t) = a_1(s) b_1(t) + a_2(s) b_2(t))

    General solution
    ----------------
    f is an exponential polynomial of order at most n:
    f(u) = sum_j P_j(u) exp(mu_j u) with polynomials P_j, complex mu_j and
    sum_j (deg P_j + 1) <= n, and (a, b) is any factorization of
    f(w_1 s + w_2 t) into n products.  The network states the branch of n
    distinct real exponents, f(u) = c_1 exp(lambda_1 u) + ... +
    c_n exp(lambda_n u), a_k(s) = c_k exp(lambda_k w_1 s),
    b_k(t) = exp(lambda_k w_2 t), so the output becomes
    z = c_1 exp(lambda_1 (w_1 s + w_2 t)) + ... + c_n exp(lambda_n (w_1 s + w_2 t)).

    Conditions
    ----------
    f continuous (or measurable); s and t vary independently over the real
    line (or intervals).  The other branches of the general solution are
    stated too (``step.branches``, :mod:`~funcnets.simplify.exponential_polynomials`):
    coinciding exponents give polynomial factors (c_1 + c_2 u) exp(lambda u),
    complex pairs exp(alpha u) (c_1 cos(beta u) + c_2 sin(beta u)), and
    lower orders fewer terms (their other pairs a_k = b_k = 0).  The pairs
    (c_k, lambda_k) are unique up to their order; (a, b) only up to
    a -> a M, b -> b M^-1 (M invertible): the output does not determine
    them.

    Reference
    ---------
    T. Levi-Civita, Sulle funzioni che ammettono una formula d'addizione del
    tipo f(x + y) = sum X_i(x) Y_i(y), Atti Accad. Naz. Lincei Rend. 22
    (1913) 181-183; J. Aczel, Lectures on Functional Equations and Their
    Applications, Academic Press, 1966; E. Castillo and M. R. Ruiz-Cobo,
    Functional Equations in Science and Engineering, Marcel Dekker, 1992.
    (Not checked against the sources here: none is available offline.)

    Learning
    --------
    By variable projection (:mod:`funcnets.learn.projection`): the
    exponents lambda_k, inside exp, are optimized, and for each trial the
    c_k are linear least squares.  Relabelling the pairs fits the same, so
    the exponents come back ascending; a zero exponent is a constant term.
    ``fn.fit`` fits every branch so (beta and -beta fit the same: beta > 0)
    and keeps the one the data choose by BIC
    (:mod:`funcnets.learn.solvers.branches`); a branch whose exponents the
    data do not determine (distinct exponents on data from one
    exponential) drops out.
    """

    name = "levi_civita_equation"
    step = 3
    reference = "Levi-Civita (1913); Aczel (1966); Castillo & Ruiz-Cobo (1992)"

    def candidates(self, net):
        return two_link_candidates(self, net, _match)

    def apply(self, net, match):
        pairs, (w1, w2) = match.data["pairs"], match.data["weights"]
        n = len(pairs)
        s, t = match.data["args"]
        sv = s if isinstance(s, sympy.Symbol) else sympy.Symbol("s")
        tv = t if isinstance(t, sympy.Symbol) else sympy.Symbol("t")
        f = match.data["f"]
        common = (MathText(f"${f}$ continuous"), MathText(f"${s}$ and ${t}$ vary independently over the real line"))
        branches = []
        for name, blocks in structures(n):
            _, shape, factors, constants = branch_solution(blocks, pairs, sv, tv, w1, w2, taken_names(net))
            solution = {f: shape, **factors}
            result = substitute(match.equation.lhs, solution)
            conditions = common + (MathText(f"the branch {name} of order {_order(blocks)}"
                                            f" (constants ${', '.join(constants)}$)"),)
            note = (f"The translates of {f} separate into {n} products, so {f} is an exponential "
                    f"polynomial of order at most {n}; this branch is {name}.")
            branches.append(make_branch(net, match, name, solution, result, conditions, note))
        stated = branches[0]
        lam = [c for c in stated.parameters if c.startswith("lambda")]
        conditions = common + (
            MathText(f"the branch of {n} distinct real exponents ${', '.join(lam)}$; coinciding exponents "
                     "(polynomial factors), complex ones (cosines and sines) and fewer terms are "
                     "stated as branches of their own"),
            MathText("the pairs $(c_k, lambda_k)$ unique up to their order; "
                     f"the factors of the {n} products only up to an invertible matrix"))
        branches[0] = dataclasses.replace(stated, conditions=conditions)
        return self.make_step(
            match, solution=stated.solution, result=stated.result, network=stated.network,
            conditions=conditions, branches=tuple(branches),
            note=(f"The translates of {f} separate into {n} products, so {f} is an exponential "
                  f"polynomial of order {n}: {n} exponents to learn inside exp and {n} "
                  "coefficients in front of them."),
        )

    @classmethod
    def examples(cls):
        return [_network(2), _network(3, names=("g", "x", "y", "out"), swap=True, weights=(2, -1))]

    @classmethod
    def near_misses(cls):
        return [_network(1, label="one product (Pexider's exponential equation)"),
                _network(2, label="a product on one variable", one_variable=True),
                _network(2, label="one function twice", repeated=True),
                _network(2, label="a product of the arguments", product=True)]


def _match(net, left, right):
    """``{"f", "args", "weights", "pairs"}`` when left = f(w1 s + w2 t) and right = sum a_k(s) b_k(t)."""
    f = applied_unknown(net, left, arity=1)
    pairs = product_pairs(right)
    if f is None or pairs is None or len(pairs) < 2:
        return None
    args = {arg for pair in pairs for _, arg in pair}
    if len(args) != 2 or not independent(*args):
        return None
    s, t = sorted(args, key=sympy.default_sort_key)
    weights = _weights(left.args[0], s, t)
    if weights is None:
        return None
    ordered = []
    for pair in pairs:
        (e1, a1), (e2, _) = pair
        a, b = (e1, e2) if a1 == s else (e2, e1)
        if a.args[0] != s or b.args[0] != t or any(applied_unknown(net, e) is None for e in (a, b)):
            return None
        ordered.append((a.func.__name__, b.func.__name__))
    names = [f.name] + [name for pair in ordered for name in pair]
    if len(set(names)) != len(names):
        return None
    return {"f": f.name, "args": (s, t), "weights": weights, "pairs": tuple(ordered)}


def _weights(arg, s, t):
    """``(w1, w2)`` when ``arg`` is w1 s + w2 t with nonzero numbers, else None."""
    S, T = sympy.Dummy("S"), sympy.Dummy("T")
    linear = sympy.expand(arg.xreplace({s: S, t: T}))
    if linear.free_symbols != {S, T}:
        return None
    w1, w2 = linear.coeff(S), linear.coeff(T)
    if not (w1.is_number and w2.is_number) or w1 == 0 or w2 == 0 or sympy.expand(linear - w1 * S - w2 * T) != 0:
        return None
    return w1, w2


def _network(n, names=("f", "s", "t", "z"), swap=False, weights=(1, 1), label=None, one_variable=False,
             repeated=False, product=False):
    """f(w1 s + w2 t) = sum_{k=1}^n a_k(s) b_k(t), built neuron by neuron with the public API.

    ``one_variable`` puts both factors of the last product on s, ``repeated`` uses a_1 for
    a_2, ``product`` applies f to s t; ``swap`` puts the sum of products first.
    """
    fn_name, sn, tn, out = names
    net = Network(label or ("user Levi-Civita" if swap else "Levi-Civita"))
    s, t = net.inputs(sn, tn)
    f = net.function(fn_name)
    a = [net.function(f"a_{k}") for k in range(1, n + 1)]
    b = [net.function(f"b_{k}") for k in range(1, n + 1)]
    if repeated:
        a[1] = a[0]
    argument = (net.neuron(PRODUCT, s, t) if product
                else net.neuron(SUM, s, t, weights=list(weights)))
    left = net.neuron(f, argument)
    terms = []
    for k in range(n):
        second = s if one_variable and k == n - 1 else t
        terms.append(net.neuron(PRODUCT, net.neuron(a[k], s), net.neuron(b[k], second)))
    right = net.neuron(SUM, *terms)
    net.output(out, *((right, left) if swap else (left, right)))
    return net
