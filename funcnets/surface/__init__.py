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
- :func:`gordon_surface`, :func:`coons_patch` -- transfinite interpolation of a
  network of curves (the paper's Sec. 7, Theorem 3);
- :func:`fit_curve`, :class:`BSplineCurve` -- B-spline curves from points
  (the one-parameter case of the same network);
- :class:`NURBSSurface`, :class:`NURBSCurve`, :func:`as_rational` -- rational
  B-splines (``fit_surface(..., rational=True)``, ``fit_curve(..., rational=True)``;
  :mod:`funcnets.surface.rational`, docs/nurbs.md);
- :func:`isocurve_constraints` -- prescribed isoparametric curves as linear
  equality constraints on a control net;
- :mod:`funcnets.surface.paper` -- the paper's Surfaces I-IV and its experiment;
- :mod:`funcnets.surface.plots` -- pictures of surfaces and selection tables (matplotlib);
- :mod:`funcnets.surface.pointfiles` -- point-cloud files (:func:`funcnets.files.read_points`).

See docs/surface.md, docs/gordon.md and docs/reproduction.md.
"""

from .api import fit_surface
from .bspline_surface import BSplineSurface
from .curve import BSplineCurve, NURBSCurve, fit_curve
from .curve_constraints import isocurve_constraints
from .gordon import GordonSurface, coons_patch, gordon_surface
from .nurbs import NURBSSurface, as_rational
from .select import SurfaceSelection, select_surface

__all__ = ["fit_surface", "select_surface", "SurfaceSelection", "BSplineSurface",
           "gordon_surface", "coons_patch", "GordonSurface", "fit_curve", "BSplineCurve",
           "isocurve_constraints", "NURBSSurface", "NURBSCurve", "as_rational"]
