"""Stage 4: learning the neural functions of a (simplified) functional network.

The modules, in the order data flow through them:

- :mod:`~funcnets.learn.spec`: :class:`ModelSpec`, what the learner needs of a model;
- :mod:`~funcnets.learn.linearize`: an output's expression, linear in the coefficients;
- :mod:`~funcnets.learn.linear_form`: the residual linear in the coefficients, its column
  blocks and bases (:mod:`~funcnets.learn.context`: the numeric values of its data terms);
- :mod:`~funcnets.learn.lstsq`, :mod:`~funcnets.learn.lp`, :mod:`~funcnets.learn.penalty`,
  :mod:`~funcnets.learn.tensor`: the solvers;
- :mod:`~funcnets.learn.problem`: the checked :class:`~funcnets.learn.problem.Problem`
  (arguments validated once); :mod:`~funcnets.learn.registry`: which learner
  (:mod:`~funcnets.learn.learners`, :mod:`~funcnets.learn.rank`,
  :mod:`~funcnets.learn.projection`) solves it;
- ``funcnets.learn._fit``: :func:`fit`, tying them together;
- :mod:`~funcnets.learn.fitted`: :class:`FittedNetwork`, the result;
- ``funcnets.learn._select``: :func:`select`, model selection (Step 7);
- :mod:`~funcnets.learn.estimator`: a scikit-learn-compatible estimator.

The modules of :func:`fit` and :func:`select` are private (their names are the functions').
"""

from .estimator import FunctionalNetworkRegressor
from ._fit import METHODS, FormSystem, fit, with_uniqueness
from .fitted import FittedNetwork
from .linear_form import LinearForm
from ._select import CRITERIA, Selection, kfold_labels, select
from .spec import ModelSpec

__all__ = ["fit", "FittedNetwork", "select", "Selection", "ModelSpec", "LinearForm",
           "FunctionalNetworkRegressor", "METHODS", "FormSystem", "with_uniqueness", "CRITERIA",
           "kfold_labels"]
