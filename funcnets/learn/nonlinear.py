"""Moved to :mod:`funcnets.learn.solvers.nonlinear`; this path names the same module."""
import sys

from .solvers import nonlinear

sys.modules[__name__] = nonlinear
