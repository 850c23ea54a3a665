"""Moved to :mod:`funcnets.learn.smoothing` (``smoothing._search``); this old path names the same module."""
import sys

from .smoothing import _search

sys.modules[__name__] = _search
