"""The smoothing engine: roughness penalties, the one search of their weight, the penalized solve.

- :mod:`~funcnets.learn.smoothing._penalty`: the penalties -- the thin-plate
  energies of orders 2 and 3 of a tensor-product block (built once per pair
  of knot vectors and order, and cached) and the general learner's
  block-diagonal difference penalties (:func:`penalty_matrix`);
- :mod:`~funcnets.learn.smoothing._search`: the one GCV/REML search of a
  weight, :func:`choose_weight` (dense eigen, banded or constrained
  back-ends), and :func:`choose_roughness` among energies;
- :mod:`~funcnets.learn.smoothing._solve`: the penalized solve at one
  weight, the one :func:`edf`, the one :func:`gcv_score` (NaN, reported as
  ``None``, where ``n - edf <= 0.5``) and the one check of a penalty;
- :mod:`~funcnets.learn.smoothing._selected_inverse`: the band of an inverse.

Constraints are eliminated by the learner's one reduction
(:mod:`funcnets.learn._null_space`: :func:`reduce_penalized` is exported here
too), so that the search refuses inconsistent constraints as every solve does.

The general learner (:mod:`funcnets.learn.lstsq`) and the tensor learner
(:mod:`funcnets.learn.tensor`) search with the same code, so they choose the
same weight on the same problem.  The old paths ``funcnets.learn.tensor_gcv``,
``roughness``, ``penalty`` and ``selected_inverse`` re-export these names.
"""

from .._null_space import reduce_penalized
from ._penalty import (AUTO, AUTO_ORDERS, ROUGHNESS, check_tensor_roughness, penalty_matrix, roughness_order,
                       tensor_penalties, thin_plate_penalty)
from ._search import (BANDED_ABOVE, CRITERIA, DENSE_LIMIT, LAMBDA_GRID, NormalEquations, choose_penalty,
                      choose_roughness, choose_weight, score_tolerance, weight_scale)
from ._selected_inverse import bandwidth, inverse_band, trace_of_product, upper_band
from ._solve import EDF_LIMIT, check_penalty, check_penalty_matrix, edf, gcv_score, penalized_solve, reported_gcv

__all__ = ["thin_plate_penalty", "tensor_penalties", "penalty_matrix", "roughness_order", "check_tensor_roughness",
           "ROUGHNESS", "AUTO", "AUTO_ORDERS", "choose_weight", "choose_roughness", "choose_penalty",
           "reduce_penalized", "score_tolerance", "weight_scale", "NormalEquations", "CRITERIA", "DENSE_LIMIT",
           "BANDED_ABOVE", "LAMBDA_GRID", "penalized_solve", "edf", "gcv_score", "reported_gcv", "check_penalty", "check_penalty_matrix",
           "EDF_LIMIT", "bandwidth", "upper_band", "inverse_band", "trace_of_product"]
