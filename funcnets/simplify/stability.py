"""Max-stability F(x)^n = F(a(n) x + b(n)): the generalized extreme value family.

A distribution F is max-stable when the maximum of n independent draws has
the distribution of a draw rescaled, F(x)^n = F(a_n x + b_n), for every n;
the constants a_n > 0 and b_n depend on n, so the network states them as
unknown functions a(n), b(n) of an input n that varies.  Min-stability is
the same equation on the survival function: (1 - F(x))^n =
1 - F(a(n) x + b(n)).  For one fixed n (``F(x)^2 = F(a x + b)`` with
constants a, b) the equation is Schroeder's and has many more solutions:
it is declined.

Examples
--------
>>> from funcnets.simplify import simplify
>>> net = MaxStability.examples()[0]
>>> net.equations()
[Eq(exp(n*log(F(x))), F(x*a(n) + b(n)))]
>>> simplify(net).solutions["F"]
Lambda(u, exp(-(c + d*u)**r))
>>> simplify("F(x)**n = F(x + b(n))").expressions["z"]
exp(-n*exp(c*x + d))
"""

import sympy

from ..network import PRODUCT, SUM, Network
from ..network.mathtext import MathText
from .base import Theorem
from .branches import Branch, make_branch
from .matching import applied_unknown, fresh_name, independent, taken_names, two_link_candidates
from .rebuild import rebuild

__all__ = ["MaxStability", "GumbelStability"]

_u = sympy.Symbol("u")


class MaxStability(Theorem):
    """Max-stable (and min-stable) distributions: the extreme value family (Fisher and Tippett 1928).

    Equation
    --------
    F(x)^n = F(a(n) x + b(n)) for x and n > 0 varying independently, F, a, b
    unknown (min-stability: (1 - F(x))^n = 1 - F(a(n) x + b(n)))

    General solution
    ----------------
    F is a generalized extreme value (GEV) distribution.  The network states
    the branch of shape kappa != 0, with the exponent r = -1/kappa:
    F(u) = exp(-(c + d u)^r), a(n) = n^(1/r), b(n) = (c / d) (n^(1/r) - 1),
    so the output becomes z = exp(-n (c + d x)^r) (the CDF of the maximum of
    n draws).  The branch kappa = 0 (Gumbel) is F(u) = exp(-exp(c u + d)),
    a(n) = 1, b(n) = log(n) / c (location -d/c, scale -1/c), the output
    z = exp(-n exp(c x + d)); it is stated too (``step.branches``: "gev",
    "gumbel").  Min-stability: 1 - F is the same function.

    Conditions
    ----------
    F a nondegenerate distribution function (not a single step); the
    equation holds for every n > 0 (every integer n >= 1 gives the same
    family), with a(n) > 0; c + d u > 0 on the support and r d < 0 (F
    increasing).  c, d and r are unique (r < 0: Frechet type, r > 0:
    reversed Weibull type).
    For a single fixed n the equation has other solutions and is not solved.

    Reference
    ---------
    R. A. Fisher and L. H. C. Tippett, Limiting forms of the frequency
    distribution of the largest or smallest member of a sample, Proc.
    Cambridge Philos. Soc. 24 (1928) 180-190; B. Gnedenko, Sur la
    distribution limite du terme maximum d'une serie aleatoire, Ann. of
    Math. 44 (1943) 423-453; E. Castillo and A. S. Hadi, Technometrics
    (2001), as cited by issue 26 (functional equations of max-stability and
    stability with unknown constants).  None of them was checked against the
    source here (no copy offline); the solution is checked by substitution.

    Learning
    --------
    By variable projection (:mod:`funcnets.learn.projection`) on the
    exponent r, inside a power (exp(r log(c + d x))): for each trial r, c
    and d are least squares on the outer function undone,
    ((-log z) / n)^(1/r) = c + d x, weighted by its slope so that the
    errors are those in z to first order, and the best ends are polished
    with the errors in z itself (as ``nonlinear.refine`` measures them).
    Samples of maxima (an empirical CDF) give the least-squares fit in z.
    ``fn.fit`` fits the Gumbel branch too (linear in c, d once log(-log z / n)
    is taken) and keeps the branch the data choose by BIC
    (:mod:`funcnets.learn.solvers.branches`): the GEV's shape must earn its
    constant.
    """

    name = "max_stability"
    step = 3
    reference = "Fisher & Tippett (1928); Gnedenko (1943); Castillo & Hadi (2001)"
    scaled = True

    def candidates(self, net):
        return two_link_candidates(self, net, lambda net, left, right: _match(net, left, right, self.scaled))

    def apply(self, net, match):
        taken = taken_names(net)
        c, d, *shape = (sympy.Symbol(fresh_name(name, taken)) for name in ("c", "d", "r")[:3 if self.scaled else 2])
        r = shape[0] if shape else None
        data = match.data
        n_var = data["n"] if isinstance(data["n"], sympy.Symbol) else sympy.Symbol("n")
        x, n = data["x"], data["n"]
        solved, shift, result = self._solved(c, d, r, n_var, x, n)
        solution = {data["F"]: sympy.Lambda(_u, 1 - solved if data["minimum"] else solved),
                    data["b"]: sympy.Lambda(n_var, shift)}
        if self.scaled:
            solution[data["a"]] = sympy.Lambda(n_var, n_var ** (1 / r))
        network = rebuild(net, {match.site: result}, solution, {})
        conditions, note = self._conditions(data, c, d, r), self._note(data, c, d, r)
        branches = ()
        if self.scaled:  # the shape 0: Gumbel, a(n) = 1 (GumbelStability's solution)
            solved, shift, limit = GumbelStability._solved(c, d, None, n_var, x, n)
            gumbel = {data["F"]: sympy.Lambda(_u, 1 - solved if data["minimum"] else solved),
                      data["b"]: sympy.Lambda(n_var, shift), data["a"]: sympy.Lambda(n_var, sympy.Integer(1))}
            branches = (Branch("gev", solution, result, network, conditions, tuple(network.constants), note),
                        make_branch(net, match, "gumbel", gumbel, limit,
                                    GumbelStability._conditions(data, c, d, None),
                                    GumbelStability._note(data, c, d, None)))
        return self.make_step(match, solution=solution, result=result, network=network,
                              conditions=conditions, note=note, branches=branches)

    @staticmethod
    def _solved(c, d, r, n_var, x, n):
        """(F or 1 - F at u, b(n), the output H(x)^n) of the branch this theorem states."""
        return (sympy.exp(-(c + d * _u) ** r), c / d * (n_var ** (1 / r) - 1),
                sympy.exp(-n * (c + d * x) ** r))

    @staticmethod
    def _conditions(data, c, d, r):
        return (_every_n(data, f", with ${data['a']}({data['n']}) > 0$"),
                MathText(f"the shape $kappa = -1/{r}$ nonzero, with ${c} + {d} u > 0$ on the support; "
                         "the shape 0 (Gumbel) is stated as a branch of its own"))

    @staticmethod
    def _note(data, c, d, r):
        return (f"{_extreme(data)} rescaled, for every {data['n']}: {data['F']} is a generalized "
                f"extreme value distribution, with the exponent {r} = -1/kappa and the constants {c}, {d}.")

    @classmethod
    def examples(cls):
        return [_network(), _network(names=("G", "y", "m", "p", "q", "w"), swap=True),
                _network(minimum=True)]

    @classmethod
    def near_misses(cls):
        return [_network(label="a fixed n (Schroeder's equation)", fixed=True),
                _network(label="a scale that depends on x", scale_on_x=True),
                _network(label="one function for scale and shift", same=True),
                _network(label="a shift only (Gumbel)", shift_only=True)]


class GumbelStability(MaxStability):
    """Max-stability with a shift only: the Gumbel distribution (Fisher and Tippett 1928).

    Equation
    --------
    F(x)^n = F(x + b(n)) for x and n > 0 varying independently, F and b
    unknown (min-stability: (1 - F(x))^n = 1 - F(x + b(n)))

    General solution
    ----------------
    F(u) = exp(-exp(c u + d)) (the Gumbel distribution, location -d/c and
    scale -1/c) and b(n) = log(n) / c, so the output becomes
    z = exp(-n exp(c x + d)).  Min-stability: 1 - F is that function.

    Conditions
    ----------
    F a nondegenerate distribution function; the equation holds for every
    n > 0 (every integer n >= 1 gives the same family); c < 0 for an
    increasing F.  c and d are unique.  A scale that varies with n
    (F(a(n) x + b(n))) is the generalized extreme value family
    (max_stability); a shift only forces its shape to 0.

    Reference
    ---------
    R. A. Fisher and L. H. C. Tippett, Proc. Cambridge Philos. Soc. 24
    (1928) 180-190; B. Gnedenko, Ann. of Math. 44 (1943) 423-453;
    E. Castillo and A. S. Hadi, Technometrics (2001), as cited by issue 26.
    Not checked against the sources here (no copy offline); the solution is
    checked by substitution.
    """

    name = "gumbel_stability"
    reference = "Fisher & Tippett (1928); Gnedenko (1943); Castillo & Hadi (2001)"
    scaled = False

    @staticmethod
    def _solved(c, d, r, n_var, x, n):
        return sympy.exp(-sympy.exp(c * _u + d)), sympy.log(n_var) / c, sympy.exp(-n * sympy.exp(c * x + d))

    @staticmethod
    def _conditions(data, c, d, r):
        return (_every_n(data), MathText(f"${c} < 0$ for an increasing ${data['F']}$; ${c}$ and ${d}$ unique"))

    @staticmethod
    def _note(data, c, d, r):
        return (f"{_extreme(data)} shifted, for every {data['n']}: {data['F']} is a Gumbel distribution, "
                f"exp(-exp({c} u + {d})), and log(-log z / {data['n']}) = {c} x + {d} is linear in its "
                "constants.")

    @classmethod
    def examples(cls):
        return [_network(shift_only=True),
                _network(names=("G", "y", "m", "p", "q", "w"), swap=True, shift_only=True, minimum=True)]

    @classmethod
    def near_misses(cls):
        return [_network(label="a scale and a shift (GEV)"),
                _network(label="a fixed n", fixed=True),
                _network(label="a shift that depends on x", shift_only=True, shift_on_x=True)]


def _every_n(data, extra=""):
    """The condition both theorems share: a distribution, and the equation for every n."""
    return MathText(f"${data['F']}$ a nondegenerate distribution function; the equation holds for every "
                    f"${data['n']} > 0$, independently of ${data['x']}${extra}")


def _extreme(data):
    kind = "min" if data["minimum"] else "max"
    return f"The {kind}imum of {data['n']} draws is distributed as one draw"


def _power(expr):
    """``(base, exponent)`` of ``expr`` written as a power (``exp(n log(b))`` as b**n too)."""
    if isinstance(expr, sympy.Pow):
        return expr.args
    if isinstance(expr, sympy.exp):
        arg = expr.args[0]
        logs = [f for f in sympy.Mul.make_args(arg) if isinstance(f, sympy.log)]
        if len(logs) == 1:
            return logs[0].args[0], sympy.Mul(*[f for f in sympy.Mul.make_args(arg) if f is not logs[0]])
    return None


def _value(net, expr):
    """``(F, argument, minimum)`` when ``expr`` is F(arg) or 1 - F(arg), F unknown; else None."""
    F = applied_unknown(net, expr, arity=1)
    if F is not None:
        return F.name, expr.args[0], False
    rest = sympy.expand(1 - expr)
    F = applied_unknown(net, rest, arity=1)
    return (F.name, rest.args[0], True) if F is not None else None


def _match(net, left, right, scaled):
    """``{"F", "a", "b", "x", "n", "minimum"}`` when left = H(x)^n and right = H(a(n) x + b(n))
    (``scaled``) or H(x + b(n)) (not ``scaled``), with H = F or 1 - F."""
    power = _power(left)
    if power is None:
        return None
    base, n = power
    inner, outer = _value(net, base), _value(net, right)
    if inner is None or outer is None or inner[0] != outer[0] or inner[2] != outer[2]:
        return None
    F, x, minimum = inner
    if not independent(x, n):
        return None
    S = sympy.Dummy("S")
    linear = sympy.expand(outer[1].xreplace({x: S}))
    a, b = linear.coeff(S), linear.subs(S, 0)
    if sympy.expand(linear - a * S - b) != 0 or a.has(S):
        return None
    fb = applied_unknown(net, b, arity=1)
    fa = applied_unknown(net, a, arity=1) if scaled else None
    if fb is None or b.args[0] != n or (a != 1 if not scaled else fa is None or a.args[0] != n):
        return None
    names = {F, fb.name} | ({fa.name} if scaled else set())
    if len(names) != (3 if scaled else 2):
        return None
    return {"F": F, "a": fa.name if scaled else None, "b": fb.name, "x": x, "n": n, "minimum": minimum}


def _network(names=("F", "x", "n", "a", "b", "z"), swap=False, minimum=False, label=None, fixed=False,
             scale_on_x=False, same=False, shift_only=False, shift_on_x=False):
    """F(x)^n = F(a(n) x + b(n)) built neuron by neuron (the power as exp(n log F(x))).

    ``minimum`` writes the min-stability equation on 1 - F; ``fixed`` uses the number 2
    for n and unknown constants a_1, b_1 for a(n), b(n); ``scale_on_x`` makes the
    scale a(x); ``same`` uses one function for a and b; ``shift_only`` drops the scale
    (F(x + b(n))), ``shift_on_x`` makes the shift b(x).
    """
    Fn, xn, nn, an, bn, out = names
    net = Network(label or ("user max-stability" if swap else "min-stability" if minimum else "max-stability"))
    x, n = (net.input(xn), None) if fixed else net.inputs(xn, nn)
    F = net.function(Fn)
    exp, log, one = (net.function(name, known=sympy.Lambda(_u, g)) for name, g in
                     (("exp", sympy.exp(_u)), ("log", sympy.log(_u)), ("one", sympy.Integer(1))))

    def value(arg):
        v = net.neuron(F, arg)
        return net.neuron(SUM, net.neuron(one, arg), v, weights=[1, -1]) if minimum else v

    if fixed:
        left = net.neuron(PRODUCT, value(x), value(x))
        right = value(net.neuron(SUM, x, net.neuron(one, x), weights=["a_1", "b_1"]))
    else:
        b = net.function(bn)
        a = b if same else None if shift_only else net.function(an)
        scaled = x if shift_only else net.neuron(PRODUCT, net.neuron(a, x if scale_on_x else n), x)
        right = value(net.neuron(SUM, scaled, net.neuron(b, x if shift_on_x else n)))
        left = net.neuron(exp, net.neuron(PRODUCT, n, net.neuron(log, value(x))))
    net.output(out, *((right, left) if swap else (left, right)))
    return net
