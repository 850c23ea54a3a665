"""B-spline surface reconstruction with functional networks (Iglesias et al. 2004).

The flagship of funcnets: points in, a B-spline surface out, through the
engine path of the paper -- the network of Fig. 1
(:func:`funcnets.models.tensor_product_surface`) simplified to Fig. 2 and
learned with B-spline bases.

- :func:`fit_surface` -- one surface of a given size and degree;
- :func:`select_surface` -- model selection over sizes (and degrees) with
  training / testing / cross-validation tables;
- :class:`BSplineSurface` -- the value class: evaluation, derivatives,
  normals, JSON, ``.3dm``, OBJ / STL;
- :mod:`funcnets.surface.paper` -- the paper's Surfaces I-IV and its experiment.

See docs/surface.md and docs/reproduction.md.
"""

from .api import fit_surface
from .bspline_surface import BSplineSurface
from .select import SurfaceSelection, select_surface

__all__ = ["fit_surface", "select_surface", "SurfaceSelection", "BSplineSurface"]
