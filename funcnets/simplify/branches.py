"""The branches of a general solution: every family of solutions a theorem states.

A functional equation's general solution is often a union of families:
d'Alembert's equation is solved by cos(a x), by cosh(b x), by 1 and by 0;
the Levi-Civita equation by exponential polynomials whose exponents are
distinct, coincide (polynomial factors) or come in complex pairs (cosines and
sines); max-stability by the GEV distributions of nonzero shape and by the
Gumbel distribution, their limit.  A network can state one of them at a time,
so a theorem that knows several states each as a :class:`Branch` of its
:class:`~funcnets.simplify.base.Step` (``step.branches``, the principal one
first): its name, its general solution, the expression that replaces the
coincident links, the network that computes it, its conditions and the
constants it leaves to learn.

:attr:`Simplification.branches <funcnets.simplify.result.Simplification.branches>`
turns them into one simplification each (the derivation with that branch as
its last step); ``fn.fit`` fits every one on the data and chooses by the
data (:mod:`funcnets.learn.solvers.branches`), and ``verify()`` checks every
one.

Examples
--------
>>> import funcnets as fn
>>> result = fn.simplify("f(x + y) + f(x - y) = 2*f(x)*f(y)")
>>> [b.name for b in result.steps[0].branches]
['cos', 'cosh', 'one', 'zero']
>>> result.branches["cosh"].expressions["z"]
cosh(b*(x - y)) + cosh(b*(x + y))
>>> result.steps[0].branches[1].parameters
('b',)
"""

from dataclasses import dataclass, field
from typing import Any

from .rebuild import rebuild

__all__ = ["Branch", "make_branch"]


@dataclass(frozen=True)
class Branch:
    """One family of the general solution of a step's equation.

    Attributes
    ----------
    name : str
        Short name ("cos", "cosh", "gumbel", "exp+poly1*exp").
    solution : dict
        Original function name -> ``sympy.Lambda``, as :attr:`Step.solution`.
    result : sympy.Expr
        What replaces the coincident links in this branch.
    network : Network
        The network that computes it.
    conditions : tuple of str
        The conditions of this branch.
    parameters : tuple of str
        The constants this branch leaves to learn (in the network's order).
    note : str
        One sentence on the branch.
    """

    name: str
    solution: dict
    result: Any
    network: Any = field(default=None, compare=False, repr=False)
    conditions: tuple = ()
    parameters: tuple = ()
    note: str = ""


def make_branch(net, match, name, solution, result, conditions=(), note="", new_functions=None):
    """The :class:`Branch` ``name`` of the equation matched at ``match`` in ``net``: its network
    rebuilt with ``result`` at the site and ``solution`` substituted elsewhere."""
    network = rebuild(net, {match.site: result}, solution, new_functions or {})
    return Branch(name, solution, result, network, tuple(conditions), tuple(network.constants), note)
