"""Moved to :mod:`funcnets.learn.form.constraints`; this old path is that module (every name, as before)."""
import sys

from .form import constraints

sys.modules[__name__] = constraints
