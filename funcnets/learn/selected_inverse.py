"""The band of an inverse, moved to :mod:`funcnets.learn.smoothing` (this path keeps working)."""

from .smoothing._selected_inverse import *  # noqa: F401,F403
from .smoothing._selected_inverse import __all__  # noqa: F401
