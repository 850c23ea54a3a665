"""Roughness penalties, moved to :mod:`funcnets.learn.smoothing` (this path keeps working)."""

from .smoothing._penalty import *  # noqa: F401,F403
from .smoothing._penalty import _CACHE, __all__  # noqa: F401
