"""The tensor-product block, moved to :mod:`funcnets.learn.tensor` (this path keeps working)."""

from .tensor._block import *  # noqa: F401,F403
from .tensor._block import __all__  # noqa: F401
