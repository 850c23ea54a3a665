"""Moved to :mod:`funcnets.learn.solvers.rank`; this path names the same module."""
import sys

from .solvers import rank

sys.modules[__name__] = rank
