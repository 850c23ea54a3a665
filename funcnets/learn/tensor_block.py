"""Moved to :mod:`funcnets.learn.tensor` (``tensor._block``); this old path names the same module."""
import sys

from .tensor import _block

sys.modules[__name__] = _block
