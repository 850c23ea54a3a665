"""Moved to :mod:`funcnets.learn.form.gauge`; this old path is that module (every name, as before)."""
import sys

from .form import gauge

sys.modules[__name__] = gauge
