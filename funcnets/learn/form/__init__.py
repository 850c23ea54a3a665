"""The model's linear form: what the learner solves, before any solver runs.

The modules, in the order a model goes through them:

- :mod:`~funcnets.learn.form.spec`: :class:`ModelSpec`, what the learner needs of a model
  (its outputs' expressions, unknown and given functions, constants, uniqueness constraints);
- :mod:`~funcnets.learn.form.linearize`: an output's expression as a sum of coefficient
  terms (a known outer function peeled off first);
- :mod:`~funcnets.learn.form.linear_form`: :class:`LinearForm`, the residual linear in the
  coefficients, its column blocks and bases (a single tensor-product block is
  :class:`~funcnets.learn.tensor_block.TensorBlock`);
- :mod:`~funcnets.learn.form.context`: the numeric values of its data terms;
- :mod:`~funcnets.learn.form.constraints`: :class:`CoefficientConstraints`, linear
  constraints on a tensor block's constants;
- :mod:`~funcnets.learn.form.outer`: the known outer functions an output's expression
  is peeled of (:class:`~funcnets.learn.form.outer.OuterTransform`).

Which uniqueness constraints a fit keeps is the solvers' (:mod:`funcnets.learn.solvers.gauge`).

Each module keeps its old path (``funcnets.learn.spec`` is this package's ``spec``).
"""

from .constraints import CoefficientConstraints
from .linear_form import LinearForm
from .spec import ModelSpec

__all__ = ["ModelSpec", "LinearForm", "CoefficientConstraints"]

