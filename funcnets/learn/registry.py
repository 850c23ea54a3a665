"""Moved to :mod:`funcnets.learn.solvers.registry`; this path names the same module."""
import sys

from .solvers import registry

sys.modules[__name__] = registry
