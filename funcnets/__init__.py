"""funcnets: functional networks (Castillo) as a usable engine.

The pipeline, one subpackage a stage::

    Network (funcnets.network) -> equations -> simplify (funcnets.simplify)
      -> learn (funcnets.bases, funcnets.learn) -> FittedNetwork -> use / export
    funcnets.surface: B-spline surface reconstruction (Iglesias et al. 2004)

Examples
--------
>>> import funcnets as fn
>>> net = fn.models.associative()
>>> net.equations()
[Eq(F(F(x, y), w), F(x, F(y, w)))]
"""

from . import bases, draw, models  # draw and simplify: modules called as their functions
from .errors import (
    BasisError,
    DataError,
    FileFormatError,
    FitError,
    FuncNetError,
    FuncNetWarning,
    NetworkStructureError,
    NotFittedError,
    NotMonotoneError,
    ParameterError,
    SimplificationError,
    SingularSystemError,
    UnusedInputWarning,
    SmoothingWeightWarning,
    SurfaceFitWarning,
    VerificationError,
)
from .network import PRODUCT, SUM, TENSOR, Evaluation, NeuralFunction, Network, Unit
from . import simplify
from .simplify import Simplification
from .learn import FittedNetwork, FunctionalNetworkRegressor, Selection, fit, select
from . import surface  # noqa: E402  (the flagship builds on every stage above)
from .surface import BSplineCurve, BSplineSurface  # noqa: E402  (named so in their files)
from .files import read_points  # noqa: E402  (the point readers are the surface stage's)

__version__ = "0.1.0"

__all__ = [
    "Network",
    "NeuralFunction",
    "Unit",
    "Evaluation",
    "SUM",
    "PRODUCT",
    "TENSOR",
    "draw",
    "read_points",
    "models",
    "simplify",
    "Simplification",
    "bases",
    "fit",
    "FittedNetwork",
    "select",
    "Selection",
    "FunctionalNetworkRegressor",
    "surface",
    "BSplineSurface",
    "BSplineCurve",
    "FuncNetError",
    "NetworkStructureError",
    "SimplificationError",
    "VerificationError",
    "DataError",
    "ParameterError",
    "BasisError",
    "FitError",
    "SingularSystemError",
    "NotFittedError",
    "NotMonotoneError",
    "FileFormatError",
    "FuncNetWarning",
    "UnusedInputWarning",
    "SmoothingWeightWarning",
    "SurfaceFitWarning",
]
