"""Moved to :mod:`funcnets.learn.solvers.invert`; this path names the same module."""
import sys

from .solvers import invert

sys.modules[__name__] = invert
