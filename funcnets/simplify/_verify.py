"""Check a :class:`~funcnets.simplify.Simplification`, symbolically and numerically.

Symbolic check (per Step-3 step): substitute the general solution into both
sides of the matched equation, cancel ``f(f^-1(u)) = u``, expand (logs and
powers with positive arguments) and require zero; likewise the first side
against the expression that replaced the links.  Where the last step states
several branches of its general solution (:mod:`funcnets.simplify.branches`),
each is checked the same way.

Numeric check (independent of the symbolic one): draw random admissible
functions for the functions of the simplified network (random invertible
functions where an inverse is used, smooth random functions elsewhere) and
random constants, evaluate the simplified network with
:meth:`Network.evaluate`, realize the original functions from
:attr:`Simplification.solutions`, evaluate the original network, and require
that its coincident links agree and that its outputs equal the simplified
ones at random points (inputs drawn in [0.5, 1.5], inside every domain the
theorems need).

Examples
--------
>>> import funcnets as fn
>>> from funcnets.simplify import simplify
>>> report = simplify(fn.models.associative()).verify()
>>> report.ok, report.max_error < 1e-10
(True, True)
"""

from dataclasses import dataclass, field

import numpy as np
import sympy
from sympy.core.function import AppliedUndef

from .._validation import check_int
from ..errors import VerificationError
from ..network.functions import base_name, cancel_inverses, inverse_name, is_inverse_name
from ..network.numeric import lambdify
from .rebuild import substitute
from ..network.families import expand

__all__ = ["VerificationReport", "verify", "cancel_inverses", "is_zero"]


@dataclass
class VerificationReport:
    """What :func:`verify` checked: symbolic identities and the largest numeric error.

    ``unsolved`` lists the equations no theorem solved (as text, ``lhs = rhs``)
    and ``unsolved_sites`` the units that state them: their coincident links
    are left out of ``max_disagreement``, since nothing claims they agree.
    ``ok`` says every step taken is right; ``complete`` that, in addition,
    nothing is left unsolved.
    """

    symbolic: list = field(default_factory=list)
    max_error: float = 0.0
    max_disagreement: float = 0.0
    n_points: int = 0
    unsolved: list = field(default_factory=list)
    unsolved_sites: list = field(default_factory=list)

    @property
    def ok(self):
        return all(ok for _, ok in self.symbolic)

    @property
    def complete(self):
        return self.ok and not self.unsolved

    def __str__(self):
        lines = [f"{'ok ' if ok else 'FAIL'} {label}" for label, ok in self.symbolic]
        if not self.symbolic:
            lines.append("no step was taken: nothing to check symbolically")
        lines.append(
            f"numeric: {self.n_points} random points, largest output error {self.max_error:.3g}, "
            f"largest disagreement of the original's solved coincident links {self.max_disagreement:.3g}"
        )
        lines += [f"unsolved: {eq}" for eq in self.unsolved]
        return "\n".join(lines)


def is_zero(expr):
    """True when ``expr`` simplifies to zero (logs and powers taken with positive arguments)."""
    expr = sympy.expand(cancel_inverses(sympy.sympify(expr)))
    if expr == 0:
        return True
    expr = sympy.expand(sympy.expand_log(sympy.expand_power_base(expr, force=True), force=True))
    expr = sympy.powsimp(expr, force=True)
    if expr == 0:
        return True
    # common factors inside functions and powers: (c n^-k + d n^-k x)^(-1/k) = n (c + d x)^(-1/k)
    factored = sympy.powdenest(sympy.expand_power_base(sympy.factor_terms(expr), force=True), force=True)
    if sympy.powsimp(factored, force=True) == 0:
        return True
    if sympy.count_ops(expr) > 400:
        return False
    return sympy.simplify(expr) == 0


#: Largest number of terms a family-level (indexed) step is written out to for the symbolic check.
EXPAND_LIMIT = 2500


def _symbolic(result, report):
    for k, step in enumerate(result.steps, start=1):
        if step.step != 3:
            continue
        equation, output = step.equation, step.result
        if equation.has(sympy.Sum) or (output is not None and output.has(sympy.Sum)):
            size = len(step.solution) ** 2 // 4 + len(step.solution)
            if size > EXPAND_LIMIT:
                report.symbolic.append((
                    f"step {k} ({step.theorem}): not checked symbolically at this size (families "
                    f"of {len(step.solution)} members in all; the numeric check covers it)", True))
                continue
            equation = expand(equation)
            output = None if output is None else expand(output)
        lams = {n: v for n, v in step.solution.items() if v is not None}
        lhs = substitute(equation.lhs, lams)
        rhs = substitute(equation.rhs, lams)
        report.symbolic.append((f"step {k} ({step.theorem}): the solution satisfies the equation",
                                is_zero(lhs - rhs)))
        if output is not None:
            report.symbolic.append((f"step {k} ({step.theorem}): the new output equals the old links",
                                    is_zero(lhs - output)))


def _monotone(rng):
    a = rng.uniform(0.5, 1.5) * rng.choice([-1.0, 1.0])
    k, b, c = rng.uniform(0.5, 1.5), rng.uniform(-1, 1), rng.uniform(-0.5, 0.5)
    forward = lambda t: a * np.sinh(k * (np.asarray(t) - c)) + b  # noqa: E731
    inverse = lambda u: c + np.arcsinh((np.asarray(u) - b) / a) / k  # noqa: E731
    return forward, inverse


def _smooth(rng):
    a, b, c, w, p = rng.uniform(-1, 1, 5)
    w = 1.0 + abs(w)
    return lambda t: a + b * np.asarray(t) + c * np.sin(w * np.asarray(t) + p)  # noqa: E731


def _applied_names(exprs):
    names = set()
    for expr in exprs:
        names |= {f.func.__name__ for f in sympy.sympify(expr).atoms(AppliedUndef)}
    return names


def _random_functions(result, rng):
    """Random callables for every function used by the new network or the solutions.

    A function gets a random invertible function (and its inverse) when a
    step declares it "monotone" or when its inverse is used anywhere.
    """
    solutions = result.solutions
    names = _applied_names([lam.expr for lam in solutions.values()])
    names |= {f.name for f in result.network.neural_functions.values() if not f.is_concrete}
    names |= {f.name for f in result.original.neural_functions.values()
              if not f.is_concrete and f.name not in solutions}
    names |= {n.function.name for n in result.network.neurons.values()
              if not (n.function.is_operator or n.function.is_concrete)}
    invertible = {base_name(n) for n in names if is_inverse_name(n)}
    invertible |= {n for step in result.steps for n, kind in step.admissible.items() if kind == "monotone"}
    concrete = {f.name for net in (result.network, result.original)
                for f in net.neural_functions.values() if f.is_concrete}
    table = {}
    for name in sorted(n for n in names if not is_inverse_name(n) and n not in concrete):
        arity = _arity(result, name)
        if name in invertible:
            table[name], table[inverse_name(name)] = _monotone(rng)
        elif arity == 1:
            table[name] = _smooth(rng)
        else:
            coeffs = rng.uniform(-1, 1, arity + 1)
            table[name] = lambda *a, c=coeffs: c[0] + sum(ci * np.sin(ai) for ci, ai in zip(c[1:], a))
    return table


def _arity(result, name):
    for net in (result.network, result.original):
        if name in net.neural_functions:
            return net.neural_functions[name].arity
    return 1


def _lambdify(lam, table, constants):
    """A numpy callable for ``lam`` whose applied functions call ``table``."""
    # only the constants the solution uses, replaced exactly (subs with every constant is quadratic)
    used = {s for s in lam.expr.free_symbols if s.name in constants}
    expr = lam.expr.xreplace({s: sympy.Float(constants[s.name]) for s in used})
    compiled = lambdify(lam.variables, expr, table, what="A solution")
    return lambda *a: np.broadcast_to(compiled(*a), np.broadcast(*a).shape) * 1.0


def _random_constants(result, rng):
    """Random values in [0.5, 1.5] for the constants of both networks and of the solutions."""
    names = set(result.network.constants) | set(result.original.constants)
    for lam in result.solutions.values():
        names |= {s.name for s in lam.expr.free_symbols} - {v.name for v in lam.variables}
    return {name: rng.uniform(0.5, 1.5) for name in sorted(names)}


def _numeric(result, report, n_points, rng):
    """Evaluate both networks on random admissible functions; record the errors in ``report``."""
    table = _random_functions(result, rng)
    constants = _random_constants(result, rng)
    data = {name: rng.uniform(0.5, 1.5, n_points) for name in result.original.input_names}
    new = result.network.evaluate(data, functions=table, constants=constants)
    old_table = dict(table)
    for name, lam in result.solutions.items():
        old_table[name] = _lambdify(lam, table, constants)
    old = result.original.evaluate(data, functions=old_table, constants=constants)
    scale = 1.0 + max(float(np.max(np.abs(v), initial=0.0)) for v in old.outputs.values())
    solved = {unit: value for unit, value in old.disagreement.items()
              if unit not in report.unsolved_sites}
    report.max_disagreement = max(solved.values(), default=0.0) / scale
    report.max_error = max(
        float(np.max(np.abs(np.asarray(new.outputs[o]) - np.asarray(old.outputs[o])), initial=0.0))
        for o in result.original.output_names
    ) / scale


def _coincident_units(net):
    """The units of ``net`` with several links: where its unsolved equations are stated."""
    units = {**dict(net.outputs), **dict(net.units)}
    return sorted(name for name, sources in units.items() if len(sources) >= 2)


def verify(result, n_points=64, seed=0, tolerance=1e-8):
    """Check ``result`` symbolically and numerically; return a :class:`VerificationReport`.

    Parameters
    ----------
    result : Simplification
    n_points : int, default 64
        Random points of the numeric check.
    seed : int, default 0
        Seed of the random functions, constants and points (reproducible).
    tolerance : float, default 1e-8
        Largest accepted error, relative to 1 + the size of the outputs.

    Returns
    -------
    VerificationReport
        What was checked, and the equations left unsolved (``report.unsolved``;
        ``report.complete`` is False when there are any).  Equations that no
        theorem solved are reported, never raised: only a wrong step raises.

    Raises
    ------
    VerificationError
        When a symbolic identity of a step taken fails, or the networks
        disagree numerically by more than ``tolerance`` (outputs, or the
        coincident links that a step solved).

    Examples
    --------
    Nothing applies to F(F(x, y), z) = F(z, F(y, x)); the report says so:

    >>> import funcnets as fn
    >>> from funcnets.simplify import simplify
    >>> net = fn.Network("permuted")
    >>> x, y, z = net.inputs("x", "y", "z")
    >>> F = net.function("F", arity=2)
    >>> _ = net.output("u", net.neuron(F, net.neuron(F, x, y), z), net.neuron(F, z, net.neuron(F, y, x)))
    >>> report = simplify(net).verify()
    >>> report.ok, report.complete, report.unsolved
    (True, False, ['F(F(x, y), z) = F(z, F(y, x))'])
    """
    n_points = check_int(n_points, "n_points", "verify", minimum=1)
    report = VerificationReport(n_points=n_points)
    report.unsolved = [f"{sympy.sstr(eq.lhs)} = {sympy.sstr(eq.rhs)}" for eq in result.unsolved]
    report.unsolved_sites = _coincident_units(result.network) if result.unsolved else []
    _symbolic(result, report)
    _numeric(result, report, n_points, np.random.default_rng(seed))
    for name, branch in list(result.branches.items())[1:]:  # the other families of the last step
        other = VerificationReport(n_points=n_points, unsolved_sites=report.unsolved_sites)
        _symbolic(branch, other)
        _numeric(branch, other, n_points, np.random.default_rng(seed))
        report.symbolic += [(f"branch {name}: {label}", ok) for label, ok in other.symbolic[-2:]]
        report.max_error = max(report.max_error, other.max_error)
        report.max_disagreement = max(report.max_disagreement, other.max_disagreement)
    failed = [label for label, ok in report.symbolic if not ok]
    if failed or report.max_error > tolerance or report.max_disagreement > tolerance:
        raise VerificationError(
            f"The simplification of '{result.original.name}' failed verification: "
            + (f"symbolic checks failed: {'; '.join(failed)}. " if failed else "")
            + f"Largest numeric error {report.max_error:.3g}, disagreement of the original's "
            f"coincident links {report.max_disagreement:.3g} (tolerance {tolerance:g})."
        )
    return report
