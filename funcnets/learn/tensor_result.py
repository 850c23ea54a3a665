"""The tensor solvers' result and error sums, moved to :mod:`funcnets.learn.tensor` (this path keeps working)."""

from .tensor._result import *  # noqa: F401,F403
from .tensor._result import __all__  # noqa: F401
