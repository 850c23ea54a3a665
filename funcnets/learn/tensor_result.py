"""Moved to :mod:`funcnets.learn.tensor` (``tensor._result``); this old path names the same module."""
import sys

from .tensor import _result

sys.modules[__name__] = _result
