"""Moved to :mod:`funcnets.learn.solvers.projection`; this path names the same module."""
import sys

from .solvers import projection

sys.modules[__name__] = projection
