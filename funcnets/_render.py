"""The render protocol: the one hook between the core objects and their pictures.

Core classes show themselves -- in a notebook (IPython's ``_repr_*_`` methods),
in ``summary()`` and in ``str()`` of a derivation -- by calling
:func:`render` with the name of a *view*; no core module imports
:mod:`funcnets.display`.  This module is the single place that loads it, on
the first call, so that ``import funcnets`` does not pay for matplotlib,
and the package's import graph runs one way: ``display`` (a later stage,
which draws networks, derivations, fitted models and surfaces) imports the
core, never the reverse.

The views are a closed table, :data:`VIEWS`: a name that is not in it is a
programming error, refused by name.

Examples
--------
>>> import funcnets as fn
>>> from funcnets._render import render
>>> print(render("network_latex", fn.models.associative()))
$$\\begin{aligned} F{\\left(F{\\left(x,y \\right)},w \\right)} &= F{\\left(x,F{\\left(y,w \\right)} \\right)} \\end{aligned}$$
>>> render("network_svg", fn.models.associative())
Traceback (most recent call last):
...
ValueError: 'network_svg' is not a view of funcnets.display; the views are derivation_latex, ...
"""

import importlib

__all__ = ["VIEWS", "render"]

#: View name -> what it returns (every entry is a function of ``funcnets.display`` of that name).
VIEWS = {
    "derivation_latex": "a Simplification as LaTeX, large families as sums",
    "derivation_markdown": "a Simplification as Markdown with $$ math",
    "fitted_html": "a FittedNetwork's summary as HTML tables",
    "fitted_summary": "a FittedNetwork's summary as text",
    "network_bundle": "a Network's MIME bundle: drawing (SVG), equations (LaTeX), both (Markdown)",
    "network_latex": "a Network's equations as LaTeX",
    "shown": "a Simplification with large families at family level (sums)",
    "surface_bundle": "a BSplineSurface's MIME bundle: picture (PNG) and facts (HTML)",
}

_DISPLAY = "funcnets.display"


def render(view, obj, *args, **kwargs):
    """Return ``funcnets.display.<view>(obj, *args, **kwargs)``, loading the display module on first use.

    Parameters
    ----------
    view : str
        One of :data:`VIEWS`.
    obj : object
        The object to show (a Network, Simplification, FittedNetwork or BSplineSurface).
    *args, **kwargs
        Passed on (``include``, ``exclude`` of IPython's ``_repr_mimebundle_``).
    """
    if view not in VIEWS:
        raise ValueError(f"{view!r} is not a view of {_DISPLAY}; the views are {', '.join(sorted(VIEWS))}")
    return getattr(importlib.import_module(_DISPLAY), view)(obj, *args, **kwargs)
