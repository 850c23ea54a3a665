"""Equations on f(x + y) + f(x - y): d'Alembert's (cosines) and the quadratic one (squares).

Both equations put one unknown function at the sum and at the difference of
two independent variables.  They are matched on the equation written as one
side minus the other, so the sides may be swapped, terms moved across or the
whole equation scaled (``(f(x + y) + f(x - y))/2 = f(x) f(y)``), and the
difference may be ``y - x``; anything else (a minus between the two values,
another factor than 2, a second function) is declined.

Examples
--------
>>> from funcnets.simplify import simplify
>>> net = QuadraticEquation.examples()[0]
>>> net.equations()
[Eq(f(x - y) + f(x + y), 2*f(x) + 2*f(y))]
>>> simplify(net).expressions["z"]
c*((x - y)**2 + (x + y)**2)
>>> simplify(DAlembertEquation.examples()[0]).solutions["f"]
Lambda(t, cos(a*t))
"""

import itertools

import sympy

from ..network import PRODUCT, SUM, Network
from ..network.mathtext import MathText
from .base import Theorem
from .branches import Branch, make_branch
from .matching import applied_unknown, fresh_name, independent, taken_names, two_link_candidates
from .rebuild import rebuild, substitute

__all__ = ["DAlembertEquation", "QuadraticEquation"]

_t = sympy.Symbol("t")


def residual_terms(left, right):
    """``{term: coefficient}`` of ``left - right`` with products distributed (not inside functions).

    >>> x, y = sympy.symbols("x y"); f = sympy.Function("f")
    >>> residual_terms(f(x + y), 2*(f(x) + f(y))) == {f(x + y): 1, f(x): -2, f(y): -2}
    True
    """
    residual = sympy.expand(left - right, deep=False, power_exp=False, log=False, multinomial=False)
    return {term: coeff for term, coeff in residual.as_coefficients_dict().items() if coeff != 0}


def _same(a, b):
    """Two coefficient tables with the same terms and numerically equal coefficients."""
    return a.keys() == b.keys() and all(abs(complex(a[k]) - complex(b[k])) < 1e-12 for k in a)


class _SumDifference(Theorem):
    """Shared matching of k f(x + y) + k f(x - y) = k * (the subclass's right side).

    Subclasses give :meth:`_pairs` (the (f, x, y) their right side may be
    written in) and :meth:`_right` (its terms, moved to the left).
    """

    def candidates(self, net):
        return two_link_candidates(self, net, self._match)

    def _match(self, net, left, right):
        terms = residual_terms(left, right)
        for f, x, y in self._pairs(net, terms):
            k = terms.get(f(x + y))
            if k is None or not k.is_number:
                continue
            for a, b in ((x, y), (y, x)):
                if _same(terms, {f(a + b): k, f(a - b): k, **self._right(f, a, b, k)}):
                    return {"f": f.__name__, "args": (a, b)}
        return None

    def _solved(self, net, match, shape, new_constant, scale=False):
        """(solution, result, network, constant) of f(t) = shape(t, constant).

        The output is the first side of the equation with f substituted; with
        ``scale`` the constant is a factor of the solution and stays outside
        the substituted side (``c (2 x^2 + 2 y^2)``: one link weight).
        """
        taken = taken_names(net)
        constant = sympy.Symbol(fresh_name(new_constant, taken))
        solution = {match.data["f"]: sympy.Lambda(_t, shape(_t, constant))}
        if scale:
            unit = {match.data["f"]: sympy.Lambda(_t, shape(_t, 1))}
            result = constant * substitute(match.equation.lhs, unit)
        else:
            result = substitute(match.equation.lhs, solution)
        return solution, result, rebuild(net, {match.site: result}, solution, {}), constant


class QuadraticEquation(_SumDifference):
    """The quadratic functional equation (Jordan and von Neumann 1935; Aczel 1966).

    Equation
    --------
    f(x + y) + f(x - y) = 2 f(x) + 2 f(y)

    General solution
    ----------------
    f(x) = c x^2, so the output becomes z = c ((x + y)^2 + (x - y)^2)
    (= 2 c x^2 + 2 c y^2).

    Conditions
    ----------
    f continuous (or measurable, or bounded on an interval); x and y vary
    independently over the real line.  c is unique.

    Reference
    ---------
    P. Jordan and J. von Neumann, On inner products in linear, metric spaces,
    Ann. of Math. 36 (1935) 719-723; J. Aczel, Lectures on Functional
    Equations and Their Applications, Academic Press, 1966 (the quadratic
    equation among the equations of Cauchy type).
    """

    name = "quadratic_equation"
    step = 3
    reference = "Jordan & von Neumann (1935); Aczel (1966)"

    @staticmethod
    def _pairs(net, terms):
        """(f, x, y) for every two terms f(x), f(y) of one unknown f at independent arguments."""
        singles = [t for t in terms if applied_unknown(net, t, arity=1) is not None]
        for a, b in itertools.combinations(singles, 2):
            if a.func is b.func and independent(a.args[0], b.args[0]):
                yield a.func, a.args[0], b.args[0]

    @staticmethod
    def _right(f, x, y, k):
        return {f(x): -2 * k, f(y): -2 * k}

    def apply(self, net, match):
        solution, result, network, c = self._solved(net, match, lambda t, c: c * t**2, "c", scale=True)
        x, y = match.data["args"]
        return self.make_step(
            match, solution=solution, result=result, network=network,
            conditions=(MathText(f"${match.data['f']}$ continuous (or bounded on an interval)"),
                        MathText(f"${x}$ and ${y}$ vary independently over the real line")),
            note=("The values at the sum and the difference add up to twice the values at the "
                  "parts, as squares do (the parallelogram law): the function is a multiple of "
                  f"the square, and {c} becomes a link weight."),
        )

    @classmethod
    def examples(cls):
        return [_network("2*f(x) + 2*f(y)"),
                _network("2*f(a) + 2*f(b)", names=("q", "a", "b", "w"), swap=True, reverse=True)]

    @classmethod
    def near_misses(cls):
        return [_network("2*f(x) + 2*f(y)", label="difference of the values", minus=True),
                _network("f(x) + f(y)", label="factor 1 on the right"),
                _network("2*f(x) + 2*g(y)", label="two functions")]


class DAlembertEquation(_SumDifference):
    """D'Alembert's functional equation (Cauchy 1821; Aczel 1966).

    Equation
    --------
    f(x + y) + f(x - y) = 2 f(x) f(y)

    General solution
    ----------------
    Four branches: f(x) = cos(a x) (a real, nonzero), f(x) = cosh(b x)
    (b real, nonzero: a = i b imaginary), f = 1 (a = 0) and f = 0.  The
    output becomes z = cos(a (x + y)) + cos(a (x - y)) (= 2 cos(a x) cos(a y)),
    z = cosh(b (x + y)) + cosh(b (x - y)), z = 2 or z = 0.

    Conditions
    ----------
    f continuous; x and y vary independently over the real line.  The
    general solution has four branches, each stated
    (``step.branches``): cos(a x) with a real and nonzero (a and -a give the
    same f: a is unique up to its sign), cosh(b x) with b real and nonzero
    (a = i b), f = 1 (a = 0) and f = 0.  The network of the step computes
    the first.

    Reference
    ---------
    A. L. Cauchy, Cours d'analyse de l'Ecole Royale Polytechnique, 1821
    (the continuous solutions); J. Aczel, Lectures on Functional Equations
    and Their Applications, Academic Press, 1966 (d'Alembert's equation);
    J. Aczel and J. Dhombres, Functional Equations in Several Variables,
    Cambridge University Press, 1989.

    Learning
    --------
    ``fn.fit`` fits every branch (cos and cosh by variable projection,
    :mod:`funcnets.learn.projection`, on the frequency inside the function;
    a and -a fit the same, a > 0 is reported) and keeps the one the data
    choose by BIC (:mod:`funcnets.learn.solvers.branches`); a branch whose
    frequency the data do not determine (cos on data from f = 1) drops out.
    """

    name = "dalembert_equation"
    step = 3
    reference = "Cauchy (1821); Aczel (1966); Aczel & Dhombres (1989)"

    @staticmethod
    def _pairs(net, terms):
        """(f, x, y) for every term f(x) f(y) of one unknown f at two independent arguments."""
        for term in terms:
            factors = sympy.Mul.make_args(term)
            if len(factors) != 2 or factors[0].func is not factors[1].func:
                continue
            if all(applied_unknown(net, g, arity=1) is not None for g in factors):
                x, y = (g.args[0] for g in factors)
                if independent(x, y):
                    yield factors[0].func, x, y

    @staticmethod
    def _right(f, x, y, k):
        return {f(x) * f(y): -2 * k}

    def apply(self, net, match):
        solution, result, network, a = self._solved(net, match, lambda t, a: sympy.cos(a * t), "a")
        x, y = match.data["args"]
        f = match.data["f"]
        common = (MathText(f"${f}$ continuous"), MathText(f"${x}$ and ${y}$ vary independently over the real line"))
        conditions = common + (MathText(f"${a}$ real and nonzero; ${a}$ and $-{a}$ give the same ${f}$ "
                                        f"(the branches cosh, 1 and 0 are stated besides)"),)
        note = ("The values at the sum and the difference add up to twice the product of the "
                f"values at the parts, as cosines do: the function is cos({a} t), and the "
                f"frequency {a} is a constant to learn inside the cosine.")
        b = sympy.Symbol(fresh_name("b", taken_names(net) | {a.name}))
        branches = [Branch("cos", solution, result, network, conditions, (a.name,), note)]
        for name, shape, extra, text in (
                ("cosh", sympy.cosh(b * _t), f"${b}$ real and nonzero (${a} = i {b}$ imaginary)",
                 f"as hyperbolic cosines do: the function is cosh({b} t)"),
                ("one", sympy.Integer(1), f"${f} = 1$ (${a} = 0$)", "as the constant 1 does"),
                ("zero", sympy.Integer(0), f"${f} = 0$", "as 0 does")):
            other = {f: sympy.Lambda(_t, shape)}
            branches.append(make_branch(net, match, name, other, substitute(match.equation.lhs, other),
                                        common + (MathText(extra),),
                                        "The values at the sum and the difference add up to twice the "
                                        f"product of the values at the parts, {text}."))
        return self.make_step(match, solution=solution, result=result, network=network,
                              conditions=conditions, note=note, branches=tuple(branches))

    @classmethod
    def examples(cls):
        return [_network("2*f(x)*f(y)"),
                _network("f(a)*f(b)", names=("phi", "a", "b", "w"), swap=True, reverse=True,
                         half=True)]

    @classmethod
    def near_misses(cls):
        return [_network("2*f(x)*f(y)", label="difference of the values", minus=True),
                _network("f(x)*f(y)", label="factor 1 on the right"),
                _network("2*f(x)*g(y)", label="two functions (Wilson's equation)")]


def _network(right, names=("f", "x", "y", "z"), swap=False, reverse=False, minus=False,
             half=False, label=None):
    """f(x + y) + f(x - y) = right, built neuron by neuron with the public API.

    ``right`` is one of "2*f(x) + 2*f(y)", "f(x) + f(y)", "2*f(x) + 2*g(y)" (a sum of the
    values) or "2*f(x)*f(y)", "f(x)*f(y)", "2*f(x)*g(y)" (a product), written with the
    names of ``names``; ``reverse`` writes the difference as y - x, ``minus`` subtracts
    the two values on the left, ``half`` halves the left side, ``swap`` puts the right
    side first.
    """
    fn_name, xn, yn, out = names
    kind = "quadratic" if "+" in right else "dalembert"
    net = Network(label or (f"user {kind}" if swap else kind))
    x, y = net.inputs(xn, yn)
    f = net.function(fn_name)
    g = net.function("g") if "g(" in right else f
    difference = net.neuron(SUM, y, x, weights=[1, -1]) if reverse else net.neuron(SUM, x, y, weights=[1, -1])
    scale = 0.5 if half else 1
    left = net.neuron(SUM, net.neuron(f, net.neuron(SUM, x, y)), net.neuron(f, difference),
                      weights=[scale, -scale if minus else scale])
    factor = 2 if right.startswith("2") else 1
    if kind == "quadratic":
        other = net.neuron(SUM, net.neuron(f, x), net.neuron(g, y), weights=[factor, factor])
    else:
        other = net.neuron(SUM, net.neuron(PRODUCT, net.neuron(f, x), net.neuron(g, y)),
                           weights=[factor])
    net.output(out, *((other, left) if swap else (left, other)))
    return net
