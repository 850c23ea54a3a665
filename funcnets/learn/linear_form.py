"""Moved to :mod:`funcnets.learn.form.linear_form`; this old path is that module (every name, as before)."""
import sys

from .form import linear_form

sys.modules[__name__] = linear_form
