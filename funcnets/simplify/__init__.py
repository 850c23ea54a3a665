"""Stage 3 of the method: simplify a network with functional-equation theorems.

Coincident links of a network state functional equations (Step 2); their
general solutions replace the network by an equivalent, simpler one (Step 3:
the paper's Theorem 1 turns Fig. 1 into Fig. 2); uniqueness conditions make
the representation unique so learning is well posed (Step 4).

The theorems live one family a module (:mod:`.tensor`, :mod:`.aczel`,
:mod:`.associativity`, :mod:`.cauchy`, :mod:`.uniqueness`) and are listed in
one ordered registry, :data:`REGISTRY` (:mod:`.registry`); :func:`simplify`
(:mod:`.strategies`) applies them and returns a :class:`Simplification`
(:mod:`.result`), which can check itself (:func:`verify`).  The package is callable:
``funcnets.simplify(net)`` is :func:`simplify` (``funcnets._callable``).

Examples
--------
>>> import funcnets as fn
>>> from funcnets.simplify import simplify
>>> result = simplify(fn.models.tensor_product_surface(1, 1))
>>> len(result.network.constants)
4
>>> result.constraints
[]
"""

from .base import Match, Step, Theorem
from .registry import REGISTRY, get
from .result import Simplification
from .strategies import clear_cache, score, simplify
from ._verify import VerificationReport, cancel_inverses, is_zero, verify
from .._callable import make_callable

make_callable(__name__, simplify)  # funcnets.simplify(net) is simplify(net)

__all__ = [
    "simplify",
    "Simplification",
    "Step",
    "Match",
    "Theorem",
    "REGISTRY",
    "get",
    "score",
    "clear_cache",
    "verify",
    "VerificationReport",
    "cancel_inverses",
    "is_zero",
]
