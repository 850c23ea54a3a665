"""The :class:`Simplification`: what :func:`funcnets.simplify` returns.

It holds the simplified network, the steps of the derivation, and the views
the learner uses: ``expressions`` (output -> sympy expression), ``constraints``
and ``gauge`` (Step 4), ``solutions`` (original functions in terms of the new
ones).  ``str(result)`` reads like a page of the paper; ``to_latex()`` gives
the same derivation in LaTeX.

Examples
--------
>>> import funcnets as fn
>>> from funcnets.simplify import simplify
>>> result = simplify(fn.models.associative())
>>> result.applied
True
>>> result.solutions["F"]
Lambda((x, y), f^-1(f(x) + f(y)))
>>> result.gauge
{x_0: None, a: 1}
>>> print(str(result).splitlines()[0])
Simplification of the network 'associative'
"""

from dataclasses import dataclass, field, replace

import sympy

from .._render import render
from ..network.mathtext import MathText
from ..errors import SimplificationError
from .rebuild import substitute
from ._verify import verify

__all__ = ["Simplification"]


@dataclass(frozen=True)
class Simplification:
    """The result of simplifying a network with functional-equation theorems.

    Attributes
    ----------
    network : Network
        The equivalent simplified network (the input itself when nothing applied).
    original : Network
        The network that was simplified.
    steps : tuple of Step
        The theorems applied, in order (Step 3 simplifications, then Step 4
        uniqueness conditions).
    unsolved : tuple of sympy.Eq
        Functional equations the simplified network still states.
    rejected : tuple of str
        Theorems that matched but were not used, and why.
    """

    network: object
    original: object
    steps: tuple = ()
    unsolved: tuple = ()
    rejected: tuple = ()
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    # ----------------------------------------------------------------- views
    @property
    def applied(self):
        """True when at least one theorem applied (simplification or uniqueness)."""
        return bool(self.steps)

    @property
    def simplified(self):
        """True when a Step-3 theorem changed the network."""
        return any(step.step == 3 for step in self.steps)

    @property
    def expressions(self):
        """Output name -> sympy expression of the simplified network (its first link)."""
        if "expressions" not in self._cache:
            self._cache["expressions"] = {
                out: links[0] for out, links in self.network.expressions().items()
            }
        return dict(self._cache["expressions"])

    @property
    def constraints(self):
        """The uniqueness conditions (sympy relations) of every step, in order."""
        return [rel for step in self.steps for rel in step.constraints]

    @property
    def gauge(self):
        """Free symbols of :attr:`constraints` -> suggested value, or None (pick from data)."""
        out = {}
        for step in self.steps:
            out.update(step.gauge)
        return out

    @property
    def solutions(self):
        """Original function name -> ``sympy.Lambda`` in terms of the final network's functions.

        The general solutions of the steps are composed: a solution found in
        one step is rewritten with the solutions of the later steps.

        Raises
        ------
        SimplificationError
            If a solution uses the inverse of a function that a later step
            solved (``F = f^-1(f(x) + f(y))``, then ``f(x) = c x``): the
            solution cannot then be written in the final network's
            functions, and leaving it in terms of ``f``, which the final
            network no longer has, would be wrong.

        Examples
        --------
        >>> import sympy, funcnets as fn
        >>> from funcnets.simplify import Simplification, Step
        >>> x, y, c = sympy.symbols("x y c")
        >>> f, finv = sympy.Function("f"), sympy.Function("f^-1")
        >>> net = fn.models.associative()
        >>> first = Step("associativity", "u", sympy.Eq(x, x),
        ...              solution={"F": sympy.Lambda((x, y), finv(f(x) + f(y)))})
        >>> second = Step("cauchy_additive", "v", sympy.Eq(x, x), solution={"f": sympy.Lambda(x, c * x)})
        >>> Simplification(net, net, steps=(first,)).solutions
        {'F': Lambda((x, y), f^-1(f(x) + f(y)))}
        >>> Simplification(net, net, steps=(first, second)).solutions
        Traceback (most recent call last):
        ...
        funcnets.errors.SimplificationError: The solution of 'F' from step 1 (associativity) cannot be written in the functions of the simplified network, because step 2 (cauchy_additive) solved 'f': Cannot substitute the solution of 'f' into its inverse 'f^-1'. Simplify without that theorem: simplify(net, theorems=[t for t in REGISTRY if t.name != 'cauchy_additive']).
        """
        solving = [step for step in self.steps if step.solution]
        if len(solving) == 1:  # nothing to compose: the step's own (possibly lazy) mapping
            return solving[0].solution
        composed, origin = {}, {}
        for number, step in enumerate(self.steps, start=1):
            new = {k: v for k, v in step.solution.items() if v is not None}
            for name, lam in list(composed.items()):
                try:
                    composed[name] = sympy.Lambda(lam.variables, substitute(lam.expr, new))
                except SimplificationError as err:
                    solved = ", ".join(f"'{k}'" for k in new)
                    raise SimplificationError(
                        f"The solution of '{name}' from step {origin[name]} cannot be written in "
                        f"the functions of the simplified network, because step {number} "
                        f"({step.theorem}) solved {solved}: {str(err).rstrip('.')}. Simplify "
                        f"without that theorem: simplify(net, theorems=[t for t in REGISTRY "
                        f"if t.name != {step.theorem!r}])."
                    ) from err
            for name, lam in new.items():
                if name not in composed:
                    composed[name] = lam
                    origin[name] = f"{number} ({step.theorem})"
        return composed

    @property
    def branches(self):
        """Branch name -> the simplification with that branch of the last step's general solution.

        Empty unless the last step states several families of solutions
        (:mod:`funcnets.simplify.branches`: d'Alembert's cos, cosh, 1, 0);
        then the first entry is this simplification's own branch.  Each
        entry is a Simplification with one family (no branches of its own),
        which ``fn.fit`` fits as it is.
        """
        last = self.steps[-1] if self.steps else None
        if last is None or not last.branches:
            return {}
        if "branches" not in self._cache:
            out = {}
            for branch in last.branches:
                step = replace(last, solution=branch.solution, result=branch.result, network=branch.network,
                               conditions=branch.conditions, note=branch.note or last.note, branches=())
                out[branch.name] = Simplification(branch.network, self.original, self.steps[:-1] + (step,),
                                                  self.unsolved, self.rejected)
            self._cache["branches"] = out
        return dict(self._cache["branches"])

    @property
    def message(self):
        """One paragraph saying what happened."""
        net = self.original
        if self.simplified:
            names = ", ".join(step.theorem for step in self.steps)
            text = f"Simplified the network '{net.name}' with {names}."
        elif self.applied:
            names = ", ".join(step.theorem for step in self.steps)
            text = (
                f"The network '{net.name}' states no functional equation that needs solving; "
                f"{names} gave its uniqueness conditions."
            )
        elif self.unsolved:
            eqs = "; ".join(f"{sympy.sstr(eq.lhs)} = {sympy.sstr(eq.rhs)}" for eq in self.unsolved)
            text = (
                f"No theorem of the registry applies to the network '{net.name}'. Unsolved "
                f"functional equations: {eqs}. The network is returned unchanged; to learn it, "
                f"fit its coincident links as they are, restate the model, or register a "
                f"theorem for this equation (see docs/simplify.md)."
            )
        else:
            text = (
                f"The network '{net.name}' has no coincident links (no functional equation) "
                f"and no uniqueness theorem matches its outputs; it is returned unchanged."
            )
        if self.rejected:
            text += " " + " ".join(self.rejected)
        return text

    # --------------------------------------------------------------- actions
    def verify(self, n_points=64, seed=0, tolerance=1e-8):
        """Check the result symbolically and numerically; see :func:`funcnets.simplify.verify`."""
        return verify(self, n_points=n_points, seed=seed, tolerance=tolerance)

    def copy(self, original=None):
        """A copy with its own copies of the networks (``original`` replaces the original).

        When no Step-3 theorem changed the network, the copy's network is its
        original, as for a fresh :func:`simplify` call.
        """
        original = original if original is not None else self.original.copy()
        network = self.network.copy() if self.simplified else original
        steps = tuple(
            replace(s, network=network if s.network is self.network else _copy(s.network))
            for s in self.steps
        )
        return Simplification(
            network=network,
            original=original,
            steps=steps,
            unsolved=self.unsolved,
            rejected=self.rejected,
        )

    # ------------------------------------------------------------- printing
    def __str__(self):
        return _derivation(render("shown", self), _Text())  # large families at family level, as in a notebook

    def to_latex(self):
        """The derivation as a LaTeX fragment (one paragraph per step, displayed equations)."""
        return _derivation(render("shown", self), _Latex())

    def __repr__(self):
        steps = ", ".join(step.theorem for step in self.steps) or "nothing applied"
        return f"<Simplification of {self.original.name!r}: {steps}>"

    def _repr_markdown_(self):
        """IPython's display: the derivation with ``$$`` math (large families as sums); see funcnets.display."""
        return render("derivation_markdown", self)

    def _repr_latex_(self):
        """IPython's display (nbconvert to PDF): :meth:`to_latex`, large families as sums."""
        return render("derivation_latex", self)


_LATEX_SPECIALS = {c: "\\" + c for c in "_#{}&%$"}


def _escape(text):
    """Text for LaTeX: escape its special characters."""
    return "".join(_LATEX_SPECIALS.get(c, c) for c in str(text))


def _formulas(text, escape):
    """A condition for LaTeX or Markdown: its formulas (a :class:`MathText`) as ``$`` math, the rest escaped.

    >>> print(_formulas(MathText("fix $f(x_0) = a$ with $a != 0$"), _escape))
    fix $f(x_{0}) = a$ with $a \\neq 0$
    >>> print(_formulas("a_b, plain text of a theorem of one's own", _escape))
    a\\_b, plain text of a theorem of one's own
    """
    return text.latex(escape) if isinstance(text, MathText) else escape(text)


def _copy(net):
    return None if net is None else net.copy()


class _Text:
    """Plain-text pieces of a derivation."""

    def title(self, text):
        return text

    def heading(self, text):
        return text

    def text(self, text):
        return text

    def item(self, text):
        return f"  - {text}"

    def math(self, lhs, rhs=None):
        return f"  {sympy.sstr(lhs)}" + ("" if rhs is None else f" = {sympy.sstr(rhs)}")


class _Latex:
    """LaTeX pieces of a derivation: escaped text, displayed equations."""

    def title(self, text):
        return f"\\paragraph{{{_escape(text)}}}"

    def heading(self, text):
        return f"\\subparagraph{{{_escape(text)}}}"

    def text(self, text):
        return _formulas(text, _escape)

    def item(self, text):
        return f"-- {_formulas(text, _escape)}"

    def math(self, lhs, rhs=None):
        body = sympy.latex(lhs) + ("" if rhs is None else f" = {sympy.latex(rhs)}")
        return f"\\[ {body} \\]"


#: Sums over families of at most this many members are written out in a derivation (as
#: ``fn.draw`` expands them); larger ones stay indexed (``Sum(..., (k, 0, 79))``).
WRITTEN_OUT = 8


def _written_out(expr):
    """``expr`` with every ``Sum`` over at most :data:`WRITTEN_OUT` values per index expanded."""
    def small(term):
        return all(lim[1].is_Integer and lim[2].is_Integer and int(lim[2] - lim[1]) < WRITTEN_OUT
                   for lim in term.limits)

    sums = [term for term in expr.atoms(sympy.Sum) if small(term)]
    return expr.xreplace({term: term.doit() for term in sums}) if sums else expr


def _relation(fmt, rel):
    if isinstance(rel, sympy.Eq):
        return fmt.math(_written_out(rel.lhs), _written_out(rel.rhs))
    return fmt.math(_written_out(rel))


def _step_lines(fmt, step, number):
    kind = "simplification" if step.step == 3 else "uniqueness"
    lines = ["", fmt.heading(f"Step {step.step}.{number} ({kind}): {step.theorem} at '{step.site}'")]
    lines += [fmt.text("Equation:"), _relation(fmt, step.equation)]
    if step.solution:
        lines.append(fmt.text("General solution:"))
        for name, lam in step.solution.items():
            lines.append(fmt.math(sympy.Function(name)(*lam.variables), lam.expr))
    if step.result is not None:
        lines += [fmt.text("Result:"), fmt.math(sympy.Symbol(step.site), _written_out(step.result))]
    if step.conditions:
        lines.append(fmt.text("Conditions:"))
        lines += [fmt.item(c) for c in step.conditions]
    if step.note:
        lines.append(fmt.text(step.note))
    lines.append(fmt.text(f"Reference: {step.reference}"))
    return lines


def _derivation(result, fmt):
    lines = [fmt.title(f"Simplification of the network '{result.original.name}'")]
    counts = {3: 0, 4: 0}
    for step in result.steps:
        counts[step.step] += 1
        lines += _step_lines(fmt, step, counts[step.step])
    lines += ["", fmt.heading("Uniqueness constraints:")]
    lines += [_relation(fmt, rel) for rel in result.constraints] or [fmt.text("  none")]
    if result.gauge:
        parts = [f"${s} = {v}$" if v is not None else f"${s}$ chosen from the data"
                 for s, v in result.gauge.items()]
        lines.append(fmt.text(MathText("Gauge: " + ", ".join(parts) + ".")))
    if result.unsolved:
        lines += ["", fmt.heading("Unsolved equations:")]
        lines += [_relation(fmt, eq) for eq in result.unsolved]
    if not result.applied:
        lines += ["", fmt.text(result.message)]
    head = "Simplified network" if result.simplified else "Network"
    tail = ":" if result.simplified else " (unchanged):"
    lines += ["", fmt.heading(f"{head} '{result.network.name}'{tail}")]
    lines += [fmt.math(sympy.Symbol(out), expr) for out, expr in result.expressions.items()]
    return "\n".join(lines)
