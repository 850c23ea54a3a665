"""Moved to :mod:`funcnets.learn.solvers.system`; this path names the same module."""
import sys

from .solvers import system

sys.modules[__name__] = system
