"""Moved to :mod:`funcnets.learn.form.outer`; this old path names the same module."""
import sys

from .form import outer

sys.modules[__name__] = outer
