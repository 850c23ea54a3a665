"""Moved to :mod:`funcnets.learn.solvers.problem`; this path names the same module."""
import sys

from .solvers import problem

sys.modules[__name__] = problem
