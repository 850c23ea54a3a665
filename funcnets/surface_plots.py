"""The old name of :mod:`funcnets.surface.plots` (pictures of surfaces and selection tables).

It has no ``__all__``: the names are documented in :mod:`funcnets.surface.plots`.
"""

from .surface.plots import plot_error_table, plot_gcv, plot_selection, plot_surface, plot_surfaces  # noqa: F401
