"""Stage 4: learning the neural functions of a (simplified) functional network.

The modules, in the order data flow through them:

- :mod:`~funcnets.learn.spec`: :class:`ModelSpec`, what the learner needs of a model;
- :mod:`~funcnets.learn.linear_form`: the residual linear in the coefficients;
- :mod:`~funcnets.learn.lstsq`, :mod:`~funcnets.learn.lp`, :mod:`~funcnets.learn.penalty`,
  :mod:`~funcnets.learn.tensor`: the solvers;
- :mod:`~funcnets.learn.fit`: :func:`fit`, tying them together;
- :mod:`~funcnets.learn.fitted`: :class:`FittedNetwork`, the result;
- :mod:`~funcnets.learn.select`: :func:`select`, model selection (Step 7);
- :mod:`~funcnets.learn.estimator`: a scikit-learn-compatible estimator.
"""

from .estimator import FunctionalNetworkRegressor
from .fit import fit
from .fitted import FittedNetwork
from .linear_form import LinearForm
from .select import Selection, select
from .spec import ModelSpec

__all__ = ["fit", "FittedNetwork", "select", "Selection", "ModelSpec", "LinearForm",
           "FunctionalNetworkRegressor"]
