"""Moved to :mod:`funcnets.learn.solvers.outer`; this path names the same module."""
import sys

from .solvers import outer

sys.modules[__name__] = outer
