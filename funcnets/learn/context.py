"""Moved to :mod:`funcnets.learn.form.context`; this old path is that module (every name, as before)."""
import sys

from .form import context

sys.modules[__name__] = context
