"""How theorems are applied: :func:`simplify` and the :func:`score` it never lets get worse.

The algorithm (in the spirit of ``sympy.strategies.exhaust``):

1. Step 3, simplification: try the Step-3 theorems of the registry in order
   on every place where they match; the first application whose network
   scores no worse than the current one is kept, and the search starts
   again from the top.  Where none applies but equations are left (what
   a substitution leaves in a chained system, ``f(x + y) = c x + h(y)``
   after Cauchy solved ``g``), the theorems run again on each equation with
   its known terms generalized to unknown functions, and a solution that
   specializes back is kept (:mod:`funcnets.simplify.generalize`).  It
   stops when nothing applies (or after ``max_steps`` applications).
2. Step 4, uniqueness: every Step-4 theorem adds its conditions for each
   output it matches whose functions did not already receive constraints in
   Step 3.

A network's score is the tuple (unknown functions of two or more
arguments, unknown functions, neurons): smaller is simpler.  Unknown
functions come before neurons because a tensor product with many product
neurons but no unknown function (Fig. 2 of the paper) is what the learner
can fit linearly, unlike the few unknown functions of Fig. 1.

Results are cached on the network's build history (``Network._key``: model
selection simplifies the same network many times); each call gets its own
copy of the networks.

Examples
--------
>>> import funcnets as fn
>>> score(fn.models.associative())
(1, 1, 4)
>>> score(simplify(fn.models.associative()).network)
(0, 1, 5)
"""

from collections import OrderedDict

import sympy

from .._validation import check_int
from ..errors import ParameterError, SimplificationError
from .equation import equation_network
from .generalize import generalized_step
from .matching import constrained_functions, memoized
from .result import Simplification
from ..network import Network
from .registry import REGISTRY
from .base import Theorem

__all__ = ["simplify", "score", "clear_cache"]

_CACHE = OrderedDict()
_CACHE_SIZE = 64


def score(net):
    """``(unknown multivariate functions, unknown functions, neurons)`` of ``net``; lower is simpler."""
    multivariate, unknown = net._unknown_counts()  # kept by the builder: no walk over the neurons
    return (multivariate, unknown, len(net._neurons))


def clear_cache():
    """Forget the cached simplifications."""
    _CACHE.clear()


def simplify(net, theorems=None, max_steps=20, cache=True):
    """Simplify ``net`` with the functional-equation theorems of the registry.

    Parameters
    ----------
    net : Network, str or sympy.Eq
        The initial network (Step 2 of the method), or a functional equation
        as text (``"f(x + y) = f(x) + f(y)"``) or sympy: it stands for the
        network whose one output has the two sides as coincident links
        (:func:`funcnets.simplify.equation.equation_network`).
    theorems : sequence of Theorem, optional
        The theorems to use, in order; default :data:`REGISTRY`.
    max_steps : int, default 20
        At most this many Step-3 applications.
    cache : bool, default True
        Reuse the result of a network built by the same calls before (the
        key is the network's build history; every hit gets its own copy of
        the result).  Callers that keep their own cache pass False.

    Returns
    -------
    Simplification
        ``.applied`` is False when no theorem applies; the network is then
        returned unchanged and ``.unsolved`` lists its equations.  Never
        raises for that case.

    Examples
    --------
    >>> import funcnets as fn
    >>> result = simplify(fn.models.tensor_product_surface(2, 2))
    >>> [step.theorem for step in result.steps]
    ['tensor_product', 'separable_uniqueness']
    >>> len(result.network.constants)
    9
    >>> simplify("g(u)*g(v) = g(u + v)").solutions["g"]
    Lambda(t, exp(c*t))
    """
    if isinstance(net, sympy.Equality) or (isinstance(net, str) and not net.strip().isidentifier()):
        net = equation_network(net)
    if not isinstance(net, Network):
        got = f"the name {net!r}" if isinstance(net, str) else type(net).__name__
        raise ParameterError(
            f"simplify() needs a funcnets Network (fn.Network or fn.models.*) or a functional "
            f"equation (text such as 'f(x + y) = f(x) + f(y)', or a sympy Eq). Got {got} instead."
        )
    max_steps = check_int(max_steps, "max_steps", "simplify", minimum=0)
    theorems = REGISTRY if theorems is None else _check_theorems(theorems)
    key = None
    if theorems is REGISTRY and cache:
        key = (net._key(), max_steps)
        hit = _CACHE.get(key)
        if hit is not None and _stamps(hit[0]) == hit[1]:
            _CACHE.move_to_end(key)
            return hit[0].copy(original=net)
    with memoized():
        result = _run(net, theorems, max_steps)
    if key is not None:
        # the first caller shares the cached result; the stamps tell whether it changed it since
        _CACHE[key] = (result, _stamps(result))
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return result


def _stamps(result):
    """How far each network of ``result`` (its original aside, replaced on every hit) was built:
    a network changed after it was cached has a longer history (or another name)."""
    nets = {id(n): n for n in (result.network, *(s.network for s in result.steps))
            if n is not None and n is not result.original}
    return tuple((n.name, len(n._log)) for n in nets.values())


def _check_theorems(theorems):
    theorems = tuple(theorems) if not isinstance(theorems, (str, Theorem)) else (theorems,)
    bad = [t for t in theorems if not isinstance(t, Theorem)]
    if bad:
        raise ParameterError(
            f"The 'theorems' parameter of simplify must be a sequence of Theorem instances "
            f"(e.g. funcnets.simplify.REGISTRY[:3]). Got {bad[0]!r} instead."
        )
    return theorems


def _run(net, theorems, max_steps, generalize=True):
    current, steps, rejected = net, [], []
    simplifiers = [t for t in theorems if t.step == 3]
    for _ in range(max_steps):
        step = _first_improvement(current, simplifiers, rejected)
        if step is None and generalize and current.equations():
            # what a substitution left may match once its known terms are generalized
            step = generalized_step(current, lambda n: _run(n, simplifiers, max_steps, generalize=False))
            if step is not None and score(step.network) > score(current):
                step = None
        if step is None:
            break
        steps.append(step)
        current = step.network
    gauged = set()
    for step in steps:
        gauged |= constrained_functions(step.constraints)  # family steps answer without writing out
    for theorem in (t for t in theorems if t.step == 4):
        for match in theorem.candidates(current):
            if match.data.get("functions", set()) & gauged:
                continue
            steps.append(theorem.apply(current, match))
    return Simplification(
        network=current, original=net, steps=tuple(steps),
        unsolved=tuple(current.equations()), rejected=tuple(dict.fromkeys(rejected)),
    )


def _first_improvement(net, theorems, rejected):
    base = score(net)
    for theorem in theorems:
        for match in theorem.candidates(net):
            try:
                step = theorem.apply(net, match)
            except SimplificationError as err:
                rejected.append(f"{theorem.name} matched '{match.site}' but could not apply: {err}")
                continue
            new = score(step.network)
            if new <= base and step.network != net:
                return step
            rejected.append(
                f"{theorem.name} matched '{match.site}' but its result scores {new} "
                f"against {base} (unknown multivariate functions, unknown functions, neurons); "
                f"kept the network as it was."
            )
    return None
