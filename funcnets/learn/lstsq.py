"""Moved to :mod:`funcnets.learn.solvers.lstsq`; this path names the same module."""
import sys

from .solvers import lstsq

sys.modules[__name__] = lstsq
