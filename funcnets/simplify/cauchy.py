"""Cauchy's four functional equations and Pexider's generalizations.

Each equation states that an unknown function turns one operation (``+`` or
``*``) on two independent variables into another: f(x + y) = f(x) + f(y) and
so on.  Their continuous solutions are one-parameter families (Pexider's:
one parameter plus constants), so the solved network has no unknown function
left, only unknown constants as link weights, learned linearly when the
outer operation is a sum.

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
from .base import Match, Theorem
from .matching import applied_unknown, fresh_name, independent, sites, taken_names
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


def _split(expr, op):
    """The two operands when ``expr`` is ``a op b`` (exactly two operands), else None."""
    if not isinstance(expr, _OPS[op]) or len(expr.args) != 2:
        return None
    return expr.args


class _OperationEquation(Theorem):
    """Shared matching for f(x inner y) = g(x) outer h(y).

    Subclasses set ``inner`` and ``outer`` ("+" or "*"), ``same`` (True for
    Cauchy: one function; False for Pexider: three distinct functions), and
    implement ``solve(names, constants)`` -> (solution dict, result builder).
    """

    inner = "+"
    outer = "+"
    same = True
    positive = False

    def candidates(self, net):
        for site in sites(net, n_links=2):
            for left, right in (site.links, site.links[::-1]):
                found = self._match(net, left, right)
                if found is not None:
                    eq = sympy.Eq(left, right, evaluate=False)
                    yield Match(self.name, site.name, eq, found)
                    break

    def _match(self, net, left, right):
        f = applied_unknown(net, left, arity=1)
        if f is None:
            return None
        operands = _split(left.args[0], self.inner)
        outer = _split(right, self.outer)
        if operands is None or outer is None or not independent(*operands):
            return None
        x, y = operands
        by_arg = {}
        for term in outer:
            g = applied_unknown(net, term, arity=1)
            if g is None:
                return None
            by_arg[term.args[0]] = g.name
        if set(by_arg) != {x, y}:
            return None
        names = (f.name, by_arg[x], by_arg[y])
        if self.same and len(set(names)) != 1:
            return None
        if not self.same and len(set(names)) != 3:
            return None
        return {"names": names, "args": (x, y)}

    def apply(self, net, match):
        taken = taken_names(net)
        constants = {k: sympy.Symbol(fresh_name(k, taken)) for k in ("c", "d", "a")}
        solution, result_of = self.solve(match.data["names"], constants)
        x, y = match.data["args"]
        result = result_of(x, y)
        network = rebuild(net, {match.site: result}, solution, {})
        conditions = [f"{match.data['names'][0]} continuous at a point (or bounded on an interval)"]
        if self.positive:
            conditions.append(f"{x} > 0 and {y} > 0")
        conditions += list(self.extra_conditions)
        return self.make_step(
            match,
            solution=solution,
            result=result,
            conditions=tuple(conditions),
            network=network,
            note=(
                f"The unknown function turns the {_WORDS[self.inner]} of its independent "
                f"arguments into a {_WORDS[self.outer]}; its continuous solutions form a "
                f"family with unknown constants, which become link weights."
            ),
        )

    extra_conditions = ()

    @classmethod
    def _network(cls, names, inner=None, outer=None, label=None):
        """f(x inner y) = g(x) outer h(y) built with the public API."""
        inner, outer = inner or cls.inner, outer or cls.outer
        net = Network(label or f"{cls.__name__} example")
        x, y = net.inputs("x", "y")
        funcs = {}
        for name in names:
            if name not in funcs:
                funcs[name] = net.function(name)
        op = {"+": SUM, "*": PRODUCT}
        left = net.neuron(funcs[names[0]], net.neuron(op[inner], x, y))
        right = net.neuron(op[outer], net.neuron(funcs[names[1]], x), net.neuron(funcs[names[2]], y))
        net.output("z", left, right)
        return net

    @classmethod
    def examples(cls):
        names = ("f", "f", "f") if cls.same else ("f", "g", "h")
        other = ("phi", "phi", "phi") if cls.same else ("k", "p", "q")
        net = cls._network(names)
        user = Network(f"{cls.__name__} user example")
        a, b = user.inputs("a", "b")
        funcs = {n: user.function(n) for n in dict.fromkeys(other)}
        op = {"+": SUM, "*": PRODUCT}
        right = user.neuron(op[cls.outer], user.neuron(funcs[other[2]], b), user.neuron(funcs[other[1]], a))
        left = user.neuron(funcs[other[0]], user.neuron(op[cls.inner], b, a))
        user.output("out", right, left)
        return [net, user]

    @classmethod
    def near_misses(cls):
        flip = {"+": "*", "*": "+"}
        mixed = ("f", "f", "g") if cls.same else ("f", "g", "g")
        misses = [
            cls._network(("f", "f", "f") if cls.same else ("f", "g", "h"), outer=flip[cls.outer],
                         inner=flip[cls.inner], label="other operations"),
            cls._network(mixed, label="mixed functions"),
        ]
        net = Network("shared variable")
        x = net.input("x")
        f = net.function("f")
        g, h = (f, f) if cls.same else (net.function("g"), net.function("h"))
        op = {"+": SUM, "*": PRODUCT}
        net.output("z", net.neuron(f, net.neuron(op[cls.inner], x, x)),
                   net.neuron(op[cls.outer], net.neuron(g, x), net.neuron(h, x)))
        misses.append(net)
        return misses


class CauchyAdditive(_OperationEquation):
    """Cauchy's additive equation (Aczel 1966, sec. 2.1).

    Equation
    --------
    f(x + y) = f(x) + f(y)

    General solution
    ----------------
    f(x) = c x, so the output becomes z = c x + c y.

    Conditions
    ----------
    f continuous at one point, or bounded (or monotone, or measurable) on an
    interval; x and y vary independently.  c is unique.

    Reference
    ---------
    A. L. Cauchy, Cours d'analyse (1821); J. Aczel, Lectures on Functional
    Equations and Their Applications, 1966, sec. 2.1.
    """

    name = "cauchy_additive"
    inner, outer, same = "+", "+", True
    reference = "Cauchy (1821); Aczel (1966), sec. 2.1"

    def solve(self, names, k):
        c = k["c"]
        return {names[0]: sympy.Lambda(_t, c * _t)}, lambda x, y: c * x + c * y


class CauchyExponential(_OperationEquation):
    """Cauchy's exponential equation (Aczel 1966, sec. 2.1).

    Equation
    --------
    f(x + y) = f(x) f(y)

    General solution
    ----------------
    f(x) = exp(c x) (or f = 0), so the output becomes z = exp(c x + c y).

    Conditions
    ----------
    f continuous at a point and not identically zero; x and y vary
    independently.  c is unique.

    Reference
    ---------
    J. Aczel, Lectures on Functional Equations and Their Applications, 1966,
    sec. 2.1.
    """

    name = "cauchy_exponential"
    inner, outer, same = "+", "*", True
    reference = "Aczel (1966), sec. 2.1"
    extra_conditions = ("f not identically zero (f = 0 is the other solution)",)

    def solve(self, names, k):
        c = k["c"]
        return {names[0]: sympy.Lambda(_t, sympy.exp(c * _t))}, lambda x, y: sympy.exp(c * x + c * y)


class CauchyLogarithmic(_OperationEquation):
    """Cauchy's logarithmic equation (Aczel 1966, sec. 2.1).

    Equation
    --------
    f(x y) = f(x) + f(y)

    General solution
    ----------------
    f(x) = c log(x), so the output becomes z = c log(x y).

    Conditions
    ----------
    x > 0 and y > 0; f continuous at a point; x and y vary independently.
    c is unique.

    Reference
    ---------
    J. Aczel, Lectures on Functional Equations and Their Applications, 1966,
    sec. 2.1.
    """

    name = "cauchy_logarithmic"
    inner, outer, same, positive = "*", "+", True, True
    reference = "Aczel (1966), sec. 2.1"

    def solve(self, names, k):
        c = k["c"]
        return {names[0]: sympy.Lambda(_t, c * sympy.log(_t))}, lambda x, y: c * sympy.log(x * y)


class CauchyPower(_OperationEquation):
    """Cauchy's power equation (Aczel 1966, sec. 2.1).

    Equation
    --------
    f(x y) = f(x) f(y)

    General solution
    ----------------
    f(x) = x^c (or f = 0), so the output becomes z = (x y)^c.

    Conditions
    ----------
    x > 0 and y > 0; f continuous at a point and not identically zero; x and
    y vary independently.  c is unique.

    Reference
    ---------
    J. Aczel, Lectures on Functional Equations and Their Applications, 1966,
    sec. 2.1.
    """

    name = "cauchy_power"
    inner, outer, same, positive = "*", "*", True, True
    reference = "Aczel (1966), sec. 2.1"
    extra_conditions = ("f not identically zero (f = 0 is the other solution)",)

    def solve(self, names, k):
        c = k["c"]
        return {names[0]: sympy.Lambda(_t, _t ** c)}, lambda x, y: (x * y) ** c


class PexiderAdditive(_OperationEquation):
    """Pexider's additive equation (Aczel 1966, sec. 3.1).

    Equation
    --------
    f(x + y) = g(x) + h(y)

    General solution
    ----------------
    f(x) = c x + d, g(x) = c x + a, h(x) = c x + d - a, so the output becomes
    z = c x + c y + d.

    Conditions
    ----------
    One of f, g, h continuous at a point; x and y vary independently.  c and
    d are unique; a is not identifiable from z (it splits d between g and h)
    and does not appear in the simplified network.

    Reference
    ---------
    J. Pexider, Notiz ueber Funktionaltheoreme, Monatsh. Math. Phys. 14
    (1903) 293-301; J. Aczel, Lectures on Functional Equations and Their
    Applications, 1966, sec. 3.1.
    """

    name = "pexider_additive"
    inner, outer, same = "+", "+", False
    reference = "Pexider (1903); Aczel (1966), sec. 3.1"

    def solve(self, names, k):
        c, d, a = k["c"], k["d"], k["a"]
        f, g, h = names
        solution = {
            f: sympy.Lambda(_t, c * _t + d),
            g: sympy.Lambda(_t, c * _t + a),
            h: sympy.Lambda(_t, c * _t + d - a),
        }
        return solution, lambda x, y: c * x + c * y + d


class PexiderExponential(_OperationEquation):
    """Pexider's exponential equation (Aczel 1966, sec. 3.1).

    Equation
    --------
    f(x + y) = g(x) h(y)

    General solution
    ----------------
    f(x) = d exp(c x), g(x) = a exp(c x), h(x) = (d / a) exp(c x), so the
    output becomes z = d exp(c x + c y).

    Conditions
    ----------
    g and h not identically zero (else f = 0); one of them continuous at a
    point; x and y vary independently.  c and d are unique.

    Reference
    ---------
    J. Pexider (1903); J. Aczel, Lectures on Functional Equations and Their
    Applications, 1966, sec. 3.1.
    """

    name = "pexider_exponential"
    inner, outer, same = "+", "*", False
    reference = "Pexider (1903); Aczel (1966), sec. 3.1"
    extra_conditions = ("the functions on the right are not identically zero",)

    def solve(self, names, k):
        c, d, a = k["c"], k["d"], k["a"]
        f, g, h = names
        solution = {
            f: sympy.Lambda(_t, d * sympy.exp(c * _t)),
            g: sympy.Lambda(_t, a * sympy.exp(c * _t)),
            h: sympy.Lambda(_t, d / a * sympy.exp(c * _t)),
        }
        return solution, lambda x, y: d * sympy.exp(c * x + c * y)


class PexiderLogarithmic(_OperationEquation):
    """Pexider's logarithmic equation (Aczel 1966, sec. 3.1).

    Equation
    --------
    f(x y) = g(x) + h(y)

    General solution
    ----------------
    f(x) = c log(x) + d, g(x) = c log(x) + a, h(x) = c log(x) + d - a, so
    the output becomes z = c log(x y) + d.

    Conditions
    ----------
    x > 0 and y > 0; one of f, g, h continuous at a point; x and y vary
    independently.  c and d are unique.

    Reference
    ---------
    J. Pexider (1903); J. Aczel, Lectures on Functional Equations and Their
    Applications, 1966, sec. 3.1.
    """

    name = "pexider_logarithmic"
    inner, outer, same, positive = "*", "+", False, True
    reference = "Pexider (1903); Aczel (1966), sec. 3.1"

    def solve(self, names, k):
        c, d, a = k["c"], k["d"], k["a"]
        f, g, h = names
        log = sympy.log
        solution = {
            f: sympy.Lambda(_t, c * log(_t) + d),
            g: sympy.Lambda(_t, c * log(_t) + a),
            h: sympy.Lambda(_t, c * log(_t) + d - a),
        }
        return solution, lambda x, y: c * log(x * y) + d


class PexiderPower(_OperationEquation):
    """Pexider's power equation (Aczel 1966, sec. 3.1).

    Equation
    --------
    f(x y) = g(x) h(y)

    General solution
    ----------------
    f(x) = d x^c, g(x) = a x^c, h(x) = (d / a) x^c, so the output becomes
    z = d (x y)^c.

    Conditions
    ----------
    x > 0 and y > 0; g and h not identically zero; one of them continuous at
    a point; x and y vary independently.  c and d are unique.

    Reference
    ---------
    J. Pexider (1903); J. Aczel, Lectures on Functional Equations and Their
    Applications, 1966, sec. 3.1.
    """

    name = "pexider_power"
    inner, outer, same, positive = "*", "*", False, True
    reference = "Pexider (1903); Aczel (1966), sec. 3.1"
    extra_conditions = ("the functions on the right are not identically zero",)

    def solve(self, names, k):
        c, d, a = k["c"], k["d"], k["a"]
        f, g, h = names
        solution = {
            f: sympy.Lambda(_t, d * _t ** c),
            g: sympy.Lambda(_t, a * _t ** c),
            h: sympy.Lambda(_t, d / a * _t ** c),
        }
        return solution, lambda x, y: d * (x * y) ** c
