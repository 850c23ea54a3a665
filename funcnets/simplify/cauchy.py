"""Cauchy's four functional equations and Pexider's generalizations.

Each equation states that an unknown function turns one operation (``+`` or
``*``) on two or more independent variables into another: f(x + y) = f(x) +
f(y) and so on (Pexider's also with weighted arguments, f(a x + b y) = g(x) +
h(y)).  Their continuous solutions are one-parameter families (Pexider's:
one parameter plus constants), so the solved network has no unknown function
left, only unknown constants as link weights, learned linearly when the
outer operation is a sum and through the logarithm otherwise
(:mod:`funcnets.learn.outer`).  The patterns with some functions repeated are
in :mod:`funcnets.simplify.repeated`.

Examples
--------
>>> import funcnets as fn
>>> from funcnets.simplify import simplify
>>> net = CauchyAdditive.examples()[0]
>>> net.equations()
[Eq(f(x + y), f(x) + f(y))]
>>> simplify(net).expressions["z"]
c*x + c*y
"""

import sympy

from ..network import PRODUCT, SUM, Network
from ..network.mathtext import MathText
from .base import Theorem
from .matching import applied_unknown, fresh_name, independent, taken_names, two_link_candidates
from .rebuild import rebuild

__all__ = [
    "CauchyAdditive",
    "CauchyExponential",
    "CauchyLogarithmic",
    "CauchyPower",
    "PexiderAdditive",
    "PexiderExponential",
    "PexiderLogarithmic",
    "PexiderPower",
]

_t = sympy.Symbol("t")
_OPS = {"+": sympy.Add, "*": sympy.Mul}
_WORDS = {"+": "sum", "*": "product"}


def _operands(expr, op, constants):
    """``[(weight, variable), ...]`` of ``w_1 x_1 + ... + w_n x_n`` (or ``x_1^w_1 ... x_n^w_n``).

    A weight is a number or an unknown constant of the network; None when
    ``expr`` is not such a sum (product) of at least two operands.
    """
    if not isinstance(expr, _OPS[op]) or len(expr.args) < 2:
        return None
    out = []
    for arg in expr.args:
        weight, variable = _weight(arg, op, constants)
        if variable is None:
            return None
        out.append((weight, variable))
    return out


def _weight(arg, op, constants):
    def is_weight(e):
        return e.is_number or (isinstance(e, sympy.Symbol) and e.name in constants)

    if op == "*":
        if isinstance(arg, sympy.Pow) and is_weight(arg.exp) and not is_weight(arg.base):
            return arg.exp, arg.base
        return (sympy.Integer(1), arg) if not is_weight(arg) else (None, None)
    factors = sympy.Mul.make_args(arg)
    weight = sympy.Mul(*[f for f in factors if is_weight(f)])
    variable = sympy.Mul(*[f for f in factors if not is_weight(f)])
    return (weight, variable) if variable != 1 else (None, None)


#: The one-parameter shapes of the solutions, by (inner, outer) operation.
_SHAPES = {
    ("+", "+"): lambda t, c: c * t,
    ("+", "*"): lambda t, c: sympy.exp(c * t),
    ("*", "+"): lambda t, c: c * sympy.log(t),
    ("*", "*"): lambda t, c: t**c,
}


def _expand(expr):
    """Distribute constants over sums (``c*(x + y)`` -> ``c*x + c*y``), nothing else."""
    return sympy.expand(expr, power_exp=False, power_base=False, log=False, multinomial=False)


class _OperationEquation(Theorem):
    """Shared matching for f(x_1 inner ... inner x_n) = g_1(x_1) outer ... outer g_n(x_n).

    Subclasses set ``inner`` and ``outer`` ("+" or "*") and ``pattern``:
    "same" (Cauchy: one function), "distinct" (Pexider: n + 1 functions) or
    "repeated" (some but not all of them equal).  ``weighted`` allows
    weights ``f(a x + b y)`` (``f(x^a y^b)`` for a product), Pexider only.
    Every solution is the common shape (``c t``, ``exp(c t)``, ``c log t``,
    ``t^c``) with a level per function (added for a sum, a factor for a
    product); the levels satisfy one relation, and equal functions have
    equal levels.
    """

    inner = "+"
    outer = "+"
    pattern = "same"
    weighted = False
    positive = False

    def candidates(self, net):
        return two_link_candidates(self, net, self._match)

    def _match(self, net, left, right):
        f = applied_unknown(net, left, arity=1)
        if f is None:
            return None
        constants = {str(c) for c in net.constants}
        operands = _operands(left.args[0], self.inner, constants)
        terms = sympy.Add.make_args(right) if self.outer == "+" else sympy.Mul.make_args(right)
        if operands is None or len(terms) != len(operands):
            return None
        weights, variables = [w for w, _ in operands], [v for _, v in operands]
        if not independent(*variables):
            return None
        if not self.weighted and any(w != 1 for w in weights):
            return None
        by_arg = {}
        for term in terms:
            g = applied_unknown(net, term, arity=1)
            if g is None:
                return None
            by_arg[term.args[0]] = g.name
        if set(by_arg) != set(variables):
            return None
        names = (f.name, *[by_arg[v] for v in variables])
        if not self._pattern_ok(names):
            return None
        return {"names": names, "args": tuple(variables), "weights": tuple(weights)}

    def _pattern_ok(self, names):
        count = len(set(names))
        if self.pattern == "same":
            return count == 1
        if self.pattern == "distinct":
            return count == len(names)
        return 1 < count < len(names)

    def apply(self, net, match):
        taken = taken_names(net)
        names, variables = match.data["names"], match.data["args"]
        c = sympy.Symbol(fresh_name("c", taken))
        solution, constants = self.solve(names, match.data["weights"], c, taken)
        result = solution[names[0]](match.equation.lhs.args[0])
        if all(w == 1 for w in match.data["weights"]):
            result = _expand(result)  # c*x + c*y; weighted, c*(2*x + 3*y) keeps one weight a link
        network = rebuild(net, {match.site: result}, solution, {})
        conditions = [MathText(f"${names[0]}$ continuous at a point (or bounded on an interval)")]
        if self.positive:
            conditions.append(MathText(" and ".join(f"${v} > 0$" for v in variables)))
        conditions += [MathText(text.format(f=names[0])) for text in self.extra_conditions]
        conditions += list(constants.get("conditions", ()))
        weights = match.data["weights"]
        # every weight unknown: c and the weights trade off (c w_i is what the output sees), so
        # Step 4 fixes the scale c = 1 and the weights carry it
        scale = (sympy.Eq(c, 1),) if weights and not any(w.is_number for w in weights) else ()
        if scale:
            conditions.append(MathText(f"${c} = 1$: only the products of ${c}$ with the weights "
                                       "are determined"))
        return self.make_step(
            match,
            solution=solution,
            result=result,
            conditions=tuple(conditions),
            constraints=scale,
            network=network,
            note=(
                f"The unknown function turns the {_WORDS[self.inner]} of its independent "
                f"arguments into a {_WORDS[self.outer]}; its continuous solutions form a "
                f"family with unknown constants, which become link weights."
            ),
        )

    #: More conditions, with formulas between ``$`` (:class:`MathText`); ``{f}`` is the function's name.
    extra_conditions = ()

    @classmethod
    def _network(cls, names, inner=None, outer=None, label=None, weights=None, order=1):
        """f(w_1 x_1 inner ...) = g_1(x_1) outer ... built with the public API (``order=-1``:
        the right-hand side first and the operands reversed)."""
        inner, outer = inner or cls.inner, outer or cls.outer
        net = Network(label or f"{cls.__name__} example")
        labels = ["x", "y", "z", "w"][: len(names) - 1]
        variables = net.inputs(*labels[::order])[::order]
        funcs = {}
        for name in names:
            if name not in funcs:
                funcs[name] = net.function(name)
        op = {"+": SUM, "*": PRODUCT}
        if weights is None:
            args = list(variables)
        elif inner == "+":
            args = [net.neuron(SUM, v, weights=[w]) for v, w in zip(variables, weights)]
        else:
            args = [net.neuron(net.function(f"pow{w}", known=sympy.Lambda(_t, _t**w)), v)
                    for v, w in zip(variables, weights)]
        left = net.neuron(funcs[names[0]], net.neuron(op[inner], *args[::order]))
        right = net.neuron(op[outer], *[net.neuron(funcs[n], v) for n, v in zip(names[1:], variables)][::order])
        net.output("out" if "z" in labels else "z", *((left, right) if order == 1 else (right, left)))
        return net

    @classmethod
    def examples(cls):
        kinds = {"same": [("f",) * 3, ("phi",) * 4],
                 "distinct": [("f", "g", "h"), ("k", "p", "q", "r")],
                 "repeated": [("f", "g", "g"), ("k", "k", "p"), ("u", "v", "w", "v")]}[cls.pattern]
        nets = [cls._network(kinds[0])]
        nets += [cls._network(names, label=f"{cls.__name__} user example {k}", order=-1)
                 for k, names in enumerate(kinds[1:], start=1)]
        if cls.weighted:
            nets.append(cls._network(kinds[0], label="weighted arguments", weights=(2, 3)))
        return nets

    @classmethod
    def near_misses(cls):
        flip = {"+": "*", "*": "+"}
        canonical = {"same": ("f", "f", "f"), "distinct": ("f", "g", "h"), "repeated": ("f", "g", "g")}
        other = {"same": ("f", "f", "g"), "distinct": ("f", "g", "g"), "repeated": ("f", "g", "h")}
        misses = [
            cls._network(canonical[cls.pattern], outer=flip[cls.outer], inner=flip[cls.inner],
                         label="other operations"),
            cls._network(other[cls.pattern], label="other functions"),
        ]
        if not cls.weighted:
            misses.append(cls._network(canonical[cls.pattern], weights=(2, 3), label="weighted arguments"))
        net = Network("shared variable")
        x = net.input("x")
        f = net.function("f")
        g = f if cls.pattern == "same" else net.function("g")
        h = net.function("h") if cls.pattern == "distinct" else g
        op = {"+": SUM, "*": PRODUCT}
        net.output("z", net.neuron(f, net.neuron(op[cls.inner], x, x)),
                   net.neuron(op[cls.outer], net.neuron(g, x), net.neuron(h, x)))
        misses.append(net)
        return misses

    def solve(self, names, weights, c, taken):
        """The solutions of every function, and notes: ``(solution dict, {"conditions": ...})``."""
        shape = _SHAPES[(self.inner, self.outer)]
        levels, free, notes = self._levels(names, taken)
        solution = {}
        combine = (lambda body, level: body + level) if self.outer == "+" else (lambda body, level: level * body)
        solution[names[0]] = sympy.Lambda(_t, combine(shape(_t, c), levels[0]))
        for k, name in enumerate(names[1:]):
            w = weights[k]
            arg = w * _t if self.inner == "+" else _t**w
            solution.setdefault(name, sympy.Lambda(_t, combine(shape(arg, c), levels[k + 1])))
        return solution, {"conditions": notes}

    def _levels(self, names, taken):
        """The level of each position (f, g_1..g_n), their free constants, and notes."""
        unit = sympy.Integer(0 if self.outer == "+" else 1)
        if self.pattern == "same":
            return [unit] * len(names), [], ()
        d = sympy.Symbol(fresh_name("d", taken))
        a = [sympy.Symbol(fresh_name("a", taken)) for _ in names[2:]]
        last = d - sympy.Add(*a) if self.outer == "+" else d / sympy.Mul(*a)
        levels = [d, *a, last]
        if self.pattern == "distinct":
            return levels, a, ()
        return _identify(names, levels, a, d)


def _identify(names, levels, free, d):
    """Equal functions have equal levels: solve for the free constants (then for ``d``)."""
    groups = {}
    for name, level in zip(names, levels):
        groups.setdefault(name, []).append(level)
    equations = [sympy.Eq(g[0], other) for g in groups.values() for other in g[1:]]
    for unknowns in (free, free + [d]):
        found = sympy.solve(equations, unknowns, dict=True) if unknowns else []
        if found:
            choice = sorted(found, key=lambda sol: sum(v.could_extract_minus_sign() for v in sol.values()))[0]
            notes = ()
            if len(found) > 1:
                notes = (MathText(f"the other solution{'s' if len(found) > 2 else ''} of the levels: "
                                  + "; ".join("$" + ", ".join(f"{k} = {v}" for k, v in sol.items()) + "$"
                                              for sol in found if sol is not choice)),)
            return [sympy.simplify(level.xreplace(choice)) for level in levels], \
                [s for s in free if s not in choice], notes
    return levels, free, ()


class CauchyAdditive(_OperationEquation):
    """Cauchy's additive equation (Cauchy 1821; Aczel 1966).

    Equation
    --------
    f(x_1 + ... + x_n) = f(x_1) + ... + f(x_n), n >= 2 (f(x + y) = f(x) + f(y))

    General solution
    ----------------
    f(x) = c x, so the output becomes z = c x_1 + ... + c x_n.

    Conditions
    ----------
    f continuous at one point, or bounded (or monotone, or measurable) on an
    interval; the variables vary independently.  c is unique.  With n > 2
    variables the equation implies the two-variable one (set the others to 0).

    Reference
    ---------
    A. L. Cauchy, Cours d'analyse (1821); J. Aczel, Lectures on Functional Equations and Their Applications, Academic Press, 1966.
    """

    name = "cauchy_additive"
    inner, outer, pattern = "+", "+", "same"
    reference = "Cauchy (1821); Aczel (1966)"

class CauchyExponential(_OperationEquation):
    """Cauchy's exponential equation (Aczel 1966).

    Equation
    --------
    f(x_1 + ... + x_n) = f(x_1) ... f(x_n), n >= 2 (f(x + y) = f(x) f(y))

    General solution
    ----------------
    f(x) = exp(c x) (or f = 0), so the output becomes z = exp(c x_1 + ... + c x_n).

    Conditions
    ----------
    f continuous at a point and not identically zero; the variables vary
    independently.  c is unique.

    Reference
    ---------
    J. Aczel, Lectures on Functional Equations and Their Applications, Academic Press, 1966 (Cauchy's equations).
    """

    name = "cauchy_exponential"
    inner, outer, pattern = "+", "*", "same"
    reference = "Aczel (1966)"
    extra_conditions = ("${f}$ not identically zero (${f} = 0$ is the other solution)",)

class CauchyLogarithmic(_OperationEquation):
    """Cauchy's logarithmic equation (Aczel 1966).

    Equation
    --------
    f(x_1 ... x_n) = f(x_1) + ... + f(x_n), n >= 2 (f(x y) = f(x) + f(y))

    General solution
    ----------------
    f(x) = c log(x), so the output becomes z = c log(x_1 ... x_n).

    Conditions
    ----------
    x_1, ..., x_n > 0; f continuous at a point; the variables vary
    independently.  c is unique.

    Reference
    ---------
    J. Aczel, Lectures on Functional Equations and Their Applications, Academic Press, 1966 (Cauchy's equations).
    """

    name = "cauchy_logarithmic"
    inner, outer, pattern, positive = "*", "+", "same", True
    reference = "Aczel (1966)"

class CauchyPower(_OperationEquation):
    """Cauchy's power equation (Aczel 1966).

    Equation
    --------
    f(x_1 ... x_n) = f(x_1) ... f(x_n), n >= 2 (f(x y) = f(x) f(y))

    General solution
    ----------------
    f(x) = x^c (or f = 0), so the output becomes z = (x_1 ... x_n)^c.

    Conditions
    ----------
    x_1, ..., x_n > 0; f continuous at a point and not identically zero;
    the variables vary independently.  c is unique.

    Reference
    ---------
    J. Aczel, Lectures on Functional Equations and Their Applications, Academic Press, 1966 (Cauchy's equations).
    """

    name = "cauchy_power"
    inner, outer, pattern, positive = "*", "*", "same", True
    reference = "Aczel (1966)"
    extra_conditions = ("${f}$ not identically zero (${f} = 0$ is the other solution)",)

class PexiderAdditive(_OperationEquation):
    """Pexider's additive equation (Pexider 1903; Aczel 1966).

    Equation
    --------
    f(w_1 x_1 + ... + w_n x_n) = g_1(x_1) + ... + g_n(x_n), n >= 2, the
    functions distinct, the weights w_i nonzero numbers or unknown constants
    (f(x + y) = g(x) + h(y); weighted f(a x + b y) = g(x) + h(y))

    General solution
    ----------------
    f(x) = c x + d, g_i(x) = c w_i x + a_i with a_1 + ... + a_n = d (for
    n = 2: g(x) = c x + a, h(x) = c x + d - a), so the output becomes
    z = c (w_1 x_1 + ... + w_n x_n) + d.

    Conditions
    ----------
    One of the functions continuous at a point; the variables vary
    independently.  c and d are unique; the a_i are not identifiable from z
    (they split d between the g_i) and do not appear in the simplified network.
    With every weight an unknown constant only the products c w_i are
    unique (c and the weights trade off): Step 4 fixes c = 1.

    Reference
    ---------
    J. Pexider, Notiz ueber Funktionaltheoreme, Monatsh. Math. Phys. 14 (1903) 293-301; J. Aczel, Lectures on Functional Equations and Their Applications, Academic Press, 1966 (Pexider's equations); weights: substitute x_i -> x_i / w_i.
    """

    name = "pexider_additive"
    inner, outer, pattern, weighted = "+", "+", "distinct", True
    reference = "Pexider (1903); Aczel (1966)"

class PexiderExponential(_OperationEquation):
    """Pexider's exponential equation (Pexider 1903; Aczel 1966).

    Equation
    --------
    f(w_1 x_1 + ... + w_n x_n) = g_1(x_1) ... g_n(x_n), n >= 2, the functions
    distinct, the weights nonzero numbers or unknown constants
    (f(x + y) = g(x) h(y))

    General solution
    ----------------
    f(x) = d exp(c x), g_i(x) = a_i exp(c w_i x) with a_1 ... a_n = d (for
    n = 2: g(x) = a exp(c x), h(x) = (d / a) exp(c x)), so the output becomes
    z = d exp(c (w_1 x_1 + ... + w_n x_n)).

    Conditions
    ----------
    The functions on the right not identically zero (else f = 0); one of
    them continuous at a point; the variables vary independently.  c and d
    are unique.
    With every weight an unknown constant only the products c w_i are
    unique (c and the weights trade off): Step 4 fixes c = 1.

    Reference
    ---------
    J. Pexider, Notiz ueber Funktionaltheoreme, Monatsh. Math. Phys. 14 (1903) 293-301; J. Aczel, Lectures on Functional Equations and Their Applications, Academic Press, 1966 (Pexider's equations).
    """

    name = "pexider_exponential"
    inner, outer, pattern, weighted = "+", "*", "distinct", True
    reference = "Pexider (1903); Aczel (1966)"
    extra_conditions = ("the functions on the right are not identically zero",)

class PexiderLogarithmic(_OperationEquation):
    """Pexider's logarithmic equation (Pexider 1903; Aczel 1966).

    Equation
    --------
    f(x_1^w_1 ... x_n^w_n) = g_1(x_1) + ... + g_n(x_n), n >= 2, the functions
    distinct, the weights nonzero numbers or unknown constants (f(x y) = g(x) + h(y))

    General solution
    ----------------
    f(x) = c log(x) + d, g_i(x) = c w_i log(x) + a_i with a_1 + ... + a_n = d,
    so the output becomes z = c log(x_1^w_1 ... x_n^w_n) + d.

    Conditions
    ----------
    x_1, ..., x_n > 0; one of the functions continuous at a point; the
    variables vary independently.  c and d are unique.
    With every weight an unknown constant only the products c w_i are
    unique (c and the weights trade off): Step 4 fixes c = 1.

    Reference
    ---------
    J. Pexider, Notiz ueber Funktionaltheoreme, Monatsh. Math. Phys. 14 (1903) 293-301; J. Aczel, Lectures on Functional Equations and Their Applications, Academic Press, 1966 (Pexider's equations).
    """

    name = "pexider_logarithmic"
    inner, outer, pattern, weighted, positive = "*", "+", "distinct", True, True
    reference = "Pexider (1903); Aczel (1966)"

class PexiderPower(_OperationEquation):
    """Pexider's power equation (Pexider 1903; Aczel 1966).

    Equation
    --------
    f(x_1^w_1 ... x_n^w_n) = g_1(x_1) ... g_n(x_n), n >= 2, the functions
    distinct, the weights nonzero numbers or unknown constants (f(x y) = g(x) h(y))

    General solution
    ----------------
    f(x) = d x^c, g_i(x) = a_i x^(c w_i) with a_1 ... a_n = d, so the output
    becomes z = d (x_1^w_1 ... x_n^w_n)^c.

    Conditions
    ----------
    x_1, ..., x_n > 0; the functions on the right not identically zero; one
    of them continuous at a point; the variables vary independently.  c and d
    are unique.
    With every weight an unknown constant only the products c w_i are
    unique (c and the weights trade off): Step 4 fixes c = 1.

    Reference
    ---------
    J. Pexider, Notiz ueber Funktionaltheoreme, Monatsh. Math. Phys. 14 (1903) 293-301; J. Aczel, Lectures on Functional Equations and Their Applications, Academic Press, 1966 (Pexider's equations).
    """

    name = "pexider_power"
    inner, outer, pattern, weighted, positive = "*", "*", "distinct", True, True
    reference = "Pexider (1903); Aczel (1966)"
    extra_conditions = ("the functions on the right are not identically zero",)
