"""funcnets: functional networks (Castillo) as a usable engine.

The pipeline, one subpackage a stage::

    Network (funcnets.network) -> equations -> simplify (funcnets.simplify)
      -> learn (funcnets.bases, funcnets.learn) -> FittedNetwork -> use / export
    funcnets.surface: B-spline surface reconstruction (Iglesias et al. 2004)

``import funcnets`` loads only the exceptions: each public name below is
imported from its stage on first use (PEP 562, as scipy and networkx load
their subpackages), so that ``funcnets --help`` and a script that needs one
stage do not pay for sympy, scipy and networkx at start-up.  ``dir(funcnets)``
lists every public name and stage.

Examples
--------
>>> import funcnets as fn
>>> net = fn.models.associative()
>>> net.equations()
[Eq(F(F(x, y), w), F(x, F(y, w)))]
"""

import importlib

from .errors import (
    BasisError,
    ConstraintError,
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
    ToleranceError,
    ToleranceWarning,
    VerificationError,
)

__version__ = "0.1.0"

#: The public names that live in a stage: name -> the module that defines it, imported on first use.
_LAZY_NAMES = {
    **dict.fromkeys(("Network", "NeuralFunction", "Unit", "Evaluation", "SUM", "PRODUCT", "TENSOR"),
                    "funcnets.network"),
    "Simplification": "funcnets.simplify",
    **dict.fromkeys(("fit", "FittedNetwork", "select", "Selection", "FunctionalNetworkRegressor"),
                    "funcnets.learn"),
    "BSplineSurface": "funcnets.surface",
    "BSplineCurve": "funcnets.surface",
    "read_points": "funcnets.files",
}
#: The stages and public modules reached as attributes (``fn.models``, ``fn.simplify(net)``), imported on first use.
_SUBMODULES = ("network", "simplify", "bases", "learn", "surface", "models", "draw", "files", "display",
               "surface_plots", "errors", "cli")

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
    "ConstraintError",
    "NotFittedError",
    "NotMonotoneError",
    "FileFormatError",
    "FuncNetWarning",
    "UnusedInputWarning",
    "SmoothingWeightWarning",
    "SurfaceFitWarning",
    "ToleranceError",
    "ToleranceWarning",
]


def __getattr__(name):
    """A public name or stage of funcnets, imported on first use and kept (PEP 562)."""
    if name in _LAZY_NAMES:
        value = getattr(importlib.import_module(_LAZY_NAMES[name]), name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__) | set(_SUBMODULES))
