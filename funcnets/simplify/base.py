"""The vocabulary every theorem shares: :class:`Theorem`, :class:`Match`, :class:`Step`.

A theorem is a rule in the sense of ``sympy.strategies``: it looks at a
network and either declines (``matches`` returns None) or says where and how
it applies (a :class:`Match`); ``apply`` then turns the network and the match
into a :class:`Step`, which carries the new network together with everything a
reader needs to follow the derivation: the functional equation that was
matched, its general solution, the conditions under which the solution is
the general one, a literature reference, and the uniqueness constraints
(Step 4 of the method) that the new functions must satisfy.

Two kinds of theorem exist, named after the steps of the method in Castillo,
Cobo, Gutierrez and Pruneda (1999) and in the paper of Iglesias, Echevarria
and Galvez (2004, Section 5):

* ``step = 3`` (simplification): the theorem solves a functional equation
  imposed by coincident links and replaces the network by an equivalent,
  simpler one;
* ``step = 4`` (uniqueness of representation): the theorem leaves the network
  as it is and states the conditions that make its neural functions unique.

Every theorem class also supplies ``examples()`` (networks it must simplify)
and ``near_misses()`` (networks that look alike but that it must not touch);
the test suite runs each registered theorem through the same contract checks
built from them.

Examples
--------
>>> from funcnets.simplify.base import Step
>>> import sympy
>>> x = sympy.Symbol("x")
>>> step = Step(theorem="demo", site="z", equation=sympy.Eq(x, x))
>>> step.constraints
()
"""

import abc
from dataclasses import dataclass, field
from typing import Any


__all__ = ["Theorem", "Match", "Step"]


@dataclass(frozen=True)
class Match:
    """Where a theorem applies: the coincident unit (``site``) and what was found there.

    ``data`` is a dict private to the theorem that produced the match (the
    variables, the families, the functions involved); ``equation`` is the
    sympy equation the theorem recognised.
    """

    theorem: str
    site: str
    equation: Any
    data: dict = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class Step:
    """One application of a theorem, as it appears in a derivation.

    Attributes
    ----------
    theorem : str
        The theorem's ``name``.
    site : str
        The unit (usually an output) whose coincident links were solved, or
        whose expression received uniqueness conditions.
    equation : sympy.Eq
        The functional equation that was matched.
    solution : dict
        Original function name -> ``sympy.Lambda`` of its general solution in
        terms of the new functions and constants (empty for Step 4 theorems).
    result : sympy.Expr or None
        The expression that replaced the coincident links (None for Step 4).
    conditions : tuple of str
        Hypotheses under which the solution is the general one (continuity,
        monotonicity, linear independence).
    reference : str
        Where the theorem is proved.
    constraints : tuple of sympy relations
        Uniqueness conditions on the new functions and constants.
    gauge : dict
        Free symbol of ``constraints`` -> suggested value, or None when the
        learner should choose it from the data (a point of the domain).
    network : Network or None
        The network after this step.
    note : str
        One or two sentences of explanation shown in the derivation.
    step : int
        3 for a simplification, 4 for uniqueness conditions.
    admissible : dict
        New function name -> "monotone" when the solution uses its inverse
        (verification then draws random invertible functions for it).
    branches : tuple of Branch
        Every family of the general solution the theorem states
        (:mod:`funcnets.simplify.branches`), the one of ``solution`` first;
        empty when the solution is one family.
    """

    theorem: str
    site: str
    equation: Any
    solution: dict = field(default_factory=dict)
    result: Any = None
    conditions: tuple = ()
    reference: str = ""
    constraints: tuple = ()
    gauge: dict = field(default_factory=dict)
    network: Any = field(default=None, compare=False, repr=False)
    note: str = ""
    step: int = 3
    admissible: dict = field(default_factory=dict)
    branches: tuple = field(default=(), compare=False)


class Theorem(abc.ABC):
    """Base class of the registered theorems.

    Subclasses set ``name`` and ``step``, write a docstring with the sections
    *Equation*, *General solution*, *Conditions* and *Reference*, and
    implement :meth:`candidates` (every place where the theorem applies, as
    :class:`Match` objects) and :meth:`apply`.  They also provide
    :meth:`examples` and :meth:`near_misses`, small networks built with the
    public API, used by the documentation and by the generated tests.

    ``matches(net)`` is the first candidate, or None.
    """

    name = "theorem"
    step = 3
    reference = ""

    def candidates(self, net):
        """Yield every :class:`Match` of this theorem in ``net`` (none by default)."""
        return iter(())

    def matches(self, net):
        """Return the first :class:`Match` of this theorem in ``net``, or None."""
        return next(iter(self.candidates(net)), None)

    @abc.abstractmethod
    def apply(self, net, match):
        """Return the :class:`Step` that applies this theorem to ``net`` at ``match``."""

    def make_step(self, match, **fields):
        """A :class:`Step` of this theorem at ``match``; ``fields`` fill the rest."""
        return Step(theorem=self.name, site=match.site, equation=match.equation,
                    reference=self.reference, step=self.step, **fields)

    @classmethod
    def examples(cls):
        """Networks this theorem must match (each one simplifies)."""
        return []

    @classmethod
    def near_misses(cls):
        """Networks that resemble the examples but that this theorem must not match."""
        return []

    def summary(self):
        """The first paragraph of the docstring: one line naming the theorem."""
        doc = (type(self).__doc__ or "").strip()
        return doc.split("\n\n", 1)[0].replace("\n", " ")

    def section(self, title):
        """The text of the docstring section ``title`` ("Equation", "Reference", ...)."""
        return docstring_section(type(self).__doc__ or "", title)

    def __repr__(self):
        return f"{type(self).__name__}()"


def docstring_section(doc, title):
    """Return the body of the numpydoc-style section ``title`` of ``doc``, dedented.

    >>> docstring_section('''Head.
    ...
    ...     Equation
    ...     --------
    ...     f(x + y) = f(x) + f(y)
    ...
    ...     Reference
    ...     ---------
    ...     Aczel (1966).
    ...     ''', "Equation")
    'f(x + y) = f(x) + f(y)'
    """
    import textwrap

    lines = textwrap.dedent("\n".join(doc.splitlines()[1:])).splitlines()
    body, inside = [], False
    for k, line in enumerate(lines):
        underline = k + 1 < len(lines) and set(lines[k + 1].strip()) == {"-"}
        if underline and line.strip():
            if inside:
                break
            inside = line.strip() == title
            continue
        if inside and set(line.strip()) != {"-"}:
            body.append(line)
    return "\n".join(body).strip()

