"""Moved to :mod:`funcnets.learn.solvers.distributed`; this old path names the same module."""
import sys

from .solvers import distributed

sys.modules[__name__] = distributed
