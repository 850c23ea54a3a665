"""Moved to :mod:`funcnets.learn.solvers.learners`; this path names the same module."""
import sys

from .solvers import learners

sys.modules[__name__] = learners
