"""Moved to :mod:`funcnets.learn.form.linearize`; this old path is that module (every name, as before)."""
import sys

from .form import linearize

sys.modules[__name__] = linearize
