"""Moved to :mod:`funcnets.learn.smoothing` (``smoothing._selected_inverse``); this old path names the same module."""
import sys

from .smoothing import _selected_inverse

sys.modules[__name__] = _selected_inverse
