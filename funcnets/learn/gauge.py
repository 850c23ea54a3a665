"""Moved to :mod:`funcnets.learn.solvers.gauge`; this old path names the same module."""
import sys

from .solvers import gauge

sys.modules[__name__] = gauge
