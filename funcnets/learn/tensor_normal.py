"""Normal equations of scattered tensor fits, moved to :mod:`funcnets.learn.tensor` (this path keeps working)."""

from .tensor._normal import *  # noqa: F401,F403
from .tensor._normal import _accumulate, _row_supports, _scatter  # noqa: F401
from .tensor._solve import solve_scattered, solve_tensor_normal  # noqa: F401

__all__ = ["TensorNormal", "tensor_normal_equations", "solve_tensor_normal", "solve_scattered"]
