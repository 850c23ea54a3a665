"""The one explicit, ordered registry of theorems.

:func:`funcnets.simplify` tries the Step-3 theorems in this order (the first
that applies wins, then it starts again from the top), and then applies the
Step-4 theorems to the final network.  More specific theorems come first:
Cauchy's equations (one function) before Pexider's (three), associativity
(one function) before generalized associativity (four).

To add a theorem, write its class (see :class:`funcnets.simplify.Theorem`)
and add an instance here; the generated tests and the documentation check
pick it up from this tuple.

Examples
--------
>>> [t.name for t in REGISTRY][:3]
['tensor_product', 'aczel_bilinear', 'aczel_partly_given']
>>> get("cauchy_additive").step
3
"""

from ..errors import ParameterError
from .aczel import AczelBilinear
from .aczel_given import AczelPartlyGiven
from .additive_split import AdditiveSplit
from .associativity import Associativity, GeneralizedAssociativity
from .bisymmetry import Bisymmetry
from .bracketing import BracketedAssociativity
from .cauchy import (
    CauchyAdditive,
    CauchyExponential,
    CauchyLogarithmic,
    CauchyPower,
    PexiderAdditive,
    PexiderExponential,
    PexiderLogarithmic,
    PexiderPower,
)
from .jensen import JensenEquation
from .levi_civita import LeviCivitaEquation
from .reproductive import ReproductiveFamily
from .serial import SerialNetwork
from .stability import GumbelStability, MaxStability
from .sum_difference import DAlembertEquation, QuadraticEquation
from .repeated import (
    PexiderAdditiveRepeated,
    PexiderExponentialRepeated,
    PexiderLogarithmicRepeated,
    PexiderPowerRepeated,
)
from .tensor import TensorProduct
from .translation import TranslationEquation
from .uniqueness import AdditiveUniqueness, SeparableUniqueness

__all__ = ["REGISTRY", "get"]

REGISTRY = (
    TensorProduct(),
    AczelBilinear(),
    AczelPartlyGiven(),
    Associativity(),
    GeneralizedAssociativity(),
    SerialNetwork(),
    BracketedAssociativity(),
    TranslationEquation(),
    Bisymmetry(),
    AdditiveSplit(),
    CauchyAdditive(),
    CauchyExponential(),
    CauchyLogarithmic(),
    CauchyPower(),
    PexiderAdditive(),
    PexiderExponential(),
    PexiderLogarithmic(),
    PexiderPower(),
    PexiderAdditiveRepeated(),
    PexiderExponentialRepeated(),
    PexiderLogarithmicRepeated(),
    PexiderPowerRepeated(),
    JensenEquation(),
    QuadraticEquation(),
    DAlembertEquation(),
    ReproductiveFamily(),
    LeviCivitaEquation(),
    MaxStability(),
    GumbelStability(),
    AdditiveUniqueness(),
    SeparableUniqueness(),
)
"""Every theorem funcnets knows, in the order simplify tries them."""


def get(name):
    """The registered theorem called ``name``.

    >>> get("associativity")
    Associativity()
    >>> get("associativty")
    Traceback (most recent call last):
    ...
    funcnets.errors.ParameterError: The 'name' parameter of get must be one of the registered theorems (associativity?). Got 'associativty' instead.
    """
    for theorem in REGISTRY:
        if theorem.name == name:
            return theorem
    import difflib

    close = difflib.get_close_matches(name, [t.name for t in REGISTRY], n=1)
    hint = f" ({close[0]}?)" if close else f": {', '.join(t.name for t in REGISTRY)}"
    raise ParameterError(
        f"The 'name' parameter of get must be one of the registered theorems{hint}. "
        f"Got {name!r} instead."
    )
