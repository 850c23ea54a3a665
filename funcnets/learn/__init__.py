"""Stage 4: learning the neural functions of a (simplified) functional network.

A package per idea, in the order a fit goes through them:

- :mod:`funcnets.learn.solvers`: the checked problem (:func:`fit`'s arguments
  validated once into a frozen ``Problem``), the one registry that decides which
  learner runs, and the learners (linear least squares, minimax/L1 by linear
  programming, rank-limited sums, variable projection, known outer functions);
- :mod:`funcnets.learn.sources`: the data-source protocol (in memory is one chunk;
  chunked files and Dask blocks are other sources);
- :mod:`funcnets.learn.tensor`: the one tensor-block solver and its dispatch;
- :mod:`funcnets.learn.smoothing`: penalties built once per basis and knots, the one
  GCV/REML weight search, one edf;
- :mod:`funcnets.learn.form`: the model's linear form, what every learner solves
  (:class:`ModelSpec`, linearization and known outer functions, :class:`LinearForm`,
  coefficient constraints);
- :mod:`~funcnets.learn.fitted`: :class:`FittedNetwork`, the result
  (:mod:`~funcnets.learn.invert` inverts its monotone learned functions);
- ``funcnets.learn._fit``: :func:`fit`; ``funcnets.learn._select``: :func:`select`,
  model selection (Step 7); :mod:`~funcnets.learn.estimator`: a
  scikit-learn-compatible estimator; :mod:`~funcnets.learn.catalogue`: what the
  registry's learners do with each theorem (docs/catalogue.md).

The modules of :func:`fit` and :func:`select` are private (their names are the
functions').  A module that moved into a package keeps its old flat path
(``funcnets.learn.spec`` is ``funcnets.learn.form.spec``, the same module object:
:data:`_MOVED`), so every documented import works as before.
"""

import importlib.machinery
import sys

from .estimator import FunctionalNetworkRegressor
from .solvers._fit import METHODS, FormSystem, fit, with_uniqueness
from .fitted import FittedNetwork
from .form.linear_form import LinearForm
from ._select import CRITERIA, Selection, kfold_labels, nearly_best, select
from .form.spec import ModelSpec

__all__ = ["fit", "FittedNetwork", "select", "Selection", "ModelSpec", "LinearForm",
           "FunctionalNetworkRegressor", "METHODS", "FormSystem", "with_uniqueness", "CRITERIA",
           "kfold_labels"]

#: The old flat paths of the modules that moved into the packages -> the module each is now
#: (``import funcnets.learn.spec`` gives ``funcnets.learn.form.spec`` itself: every name,
#: pickle and documented import of the old path keeps working); :class:`_OldPath` imports them.
_MOVED = {
    **{name: f"form.{name}" for name in ("constraints", "context", "linear_form", "linearize", "outer", "spec")},
    **{name: f"solvers.{name}" for name in ("_fit", "distributed", "gauge", "learners", "lp", "lstsq",
                                            "nonlinear", "problem", "projection", "rank", "registry", "system")},
    "roughness": "smoothing._penalty", "selected_inverse": "smoothing._selected_inverse",
    "tensor_gcv": "smoothing._search", "tensor_block": "tensor._block", "tensor_result": "tensor._result",
}


class _OldPath:
    """The import hook of :data:`_MOVED`, last on ``sys.meta_path`` (a file of the package comes first)."""

    def find_spec(self, name, path=None, target=None):
        package, _, old = name.rpartition(".")
        return importlib.machinery.ModuleSpec(name, self) if package == __name__ and old in _MOVED else None

    def create_module(self, spec):
        return None

    def exec_module(self, module):
        # the module replaces itself in sys.modules, which the import then returns (the moved
        # module, its own name and spec untouched), as a file ``sys.modules[__name__] = moved`` would
        old = module.__name__.rpartition(".")[2]
        sys.modules[module.__name__] = importlib.import_module(f"{__name__}.{_MOVED[old]}")


if not any(type(finder).__name__ == "_OldPath" for finder in sys.meta_path):  # (once, also when reimported)
    sys.meta_path.append(_OldPath())
