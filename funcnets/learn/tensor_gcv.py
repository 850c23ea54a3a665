"""The weight search, moved to :mod:`funcnets.learn.smoothing` (this path keeps working)."""

from .smoothing._search import *  # noqa: F401,F403
from .smoothing._search import __all__, _banded  # noqa: F401
