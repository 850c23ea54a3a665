"""Moved to :mod:`funcnets.learn.solvers.lp`; this path names the same module."""
import sys

from .solvers import lp

sys.modules[__name__] = lp
