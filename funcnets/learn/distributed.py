"""Moved to :mod:`funcnets.learn.sources.distributed`; this path names the same module."""
import sys

from .sources import distributed

sys.modules[__name__] = distributed
