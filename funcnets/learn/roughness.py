"""Moved to :mod:`funcnets.learn.smoothing` (``smoothing._penalty``); this old path names the same module."""
import sys

from .smoothing import _penalty

sys.modules[__name__] = _penalty
