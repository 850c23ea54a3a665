"""Moved to :mod:`funcnets.learn.solvers._fit`; this path names the same module."""
import sys

from .solvers import _fit

sys.modules[__name__] = _fit
