"""Moved to :mod:`funcnets.learn.form.spec`; this old path is that module (every name, as before)."""
import sys

from .form import spec

sys.modules[__name__] = spec
