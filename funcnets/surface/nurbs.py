"""Rational B-splines (NURBS): the surface and curve value classes with weights.

A :class:`NURBSSurface` is ::

    S(s, t) = sum_ij w_ij P_ij N_i,p(s) N_j,q(t) / sum_ij w_ij N_i,p(s) N_j,q(t)

with positive weights ``w`` of shape ``(M, N)``; a :class:`NURBSCurve` is the
one-parameter case.  Both are the B-spline classes with one more array: they
subclass :class:`~funcnets.surface.BSplineSurface` and
:class:`~funcnets.surface.BSplineCurve`, so meshes (OBJ, STL), ``.3dm`` files
(with the weights), pictures and the metadata of a fit work alike; what
depends on the weights -- evaluation, derivatives (the quotient rule in
homogeneous coordinates, NURBS Book eq. 4.8 and Algorithm A4.4), JSON -- is
here.  With all weights 1 a NURBS is its B-spline (:func:`as_rational`
makes that conversion).  STEP and IGES writing (OpenCASCADE) stays
non-rational and is refused by name.

Examples
--------
>>> import numpy as np
>>> from funcnets.surface.nurbs import NURBSCurve
>>> arc = NURBSCurve([[1, 0], [1, 1], [0, 1]], [1, np.sqrt(0.5), 1], [0, 0, 0, 1, 1, 1], 2)
>>> points = arc(np.linspace(0, 1, 7))                 # the exact quarter circle
>>> bool(np.allclose(np.hypot(points[:, 0], points[:, 1]), 1.0, atol=1e-14))
True
>>> NURBSCurve.from_json(arc.to_json()) == arc
True
"""

import numpy as np

from ..errors import DataError, ParameterError
from .bspline_surface import BSplineSurface, _params
from .curve import BSplineCurve, NURBSCurve
from .._io import read_json_file
from .._validation import check_int
from .rational import RationalFiles, basis_values, check_positive_weights, rational_derivatives, read_nurbs

__all__ = ["NURBSSurface", "NURBSCurve", "as_rational"]

SURFACE_FORMAT = "funcnets.NURBSSurface"


class _Partial:
    """The callable ``(s, t) -> d^(ds+dt) S / ds^ds dt^dt`` of a rational surface (not itself a NURBS)."""

    def __init__(self, surface, ds, dt):
        self.surface, self.ds, self.dt = surface, ds, dt

    def __call__(self, s, t, grid=False):
        return self.surface.partials(s, t, self.ds, self.dt, grid)[self.ds][self.dt]


class NURBSSurface(RationalFiles, BSplineSurface):
    """A rational tensor-product B-spline surface on [0, 1] x [0, 1].

    Parameters
    ----------
    control_points : array_like, shape (M, N, d) or (M, N)
        The control net (Cartesian, not multiplied by the weights).
    weights : array_like, shape (M, N)
        Positive weights.
    knots, degree, metadata
        As :class:`~funcnets.surface.BSplineSurface`.

    ``derivative(ds, dt)`` returns a callable (the partial of a rational
    surface is not a NURBS of lower degree); :meth:`partials` evaluates all
    partials up to an order at once.

    >>> import numpy as np
    >>> from funcnets.surface.nurbs import NURBSSurface
    >>> r = np.sqrt(0.5)
    >>> P = [[[1, 0, z], [1, 1, z], [0, 1, z]] for z in (0.0, 2.0)]     # a quarter cylinder, radius 1
    >>> cyl = NURBSSurface(np.transpose(P, (1, 0, 2)), [[1, 1], [r, r], [1, 1]],
    ...                    ([0, 0, 0, 1, 1, 1], [0, 0, 1, 1]), (2, 1))
    >>> xyz = cyl(np.random.default_rng(0).random(50), np.random.default_rng(1).random(50))
    >>> bool(np.allclose(np.hypot(xyz[:, 0], xyz[:, 1]), 1.0, atol=1e-14))
    True
    >>> n = cyl.normals([0.5], [0.5])                    # radial, no z component
    >>> bool(np.allclose(np.abs(n[0]), [r, r, 0.0]))
    True
    """

    def __init__(self, control_points, weights, knots, degree, metadata=None):
        super().__init__(control_points, knots, degree, metadata)
        w = check_positive_weights(weights, self.size, "NURBSSurface")
        w.setflags(write=False)
        self._w = w

    @property
    def weights(self):
        """The ``(M, N)`` positive weights (read-only)."""
        return self._w

    @classmethod
    def _trusted(cls, control_points, knots, degree, metadata=None, weights=None):
        surface = super()._trusted(control_points, knots, degree, metadata)
        surface._w = np.array(weights, dtype=float)
        surface._w.setflags(write=False)
        return surface

    def with_metadata(self, metadata):
        surface = self._from_parts(self._P, self._knots, self._degree, metadata)
        surface._w = self._w
        return surface

    def homogeneous(self):
        """The ``(M, N, d + 1)`` homogeneous net ``(w P, w)``."""
        return np.concatenate([self._P * self._w[..., None], self._w[..., None]], axis=-1)

    def __repr__(self):
        (M, N), (p, q) = self.size, self.degree
        return f"NURBSSurface(size=({M}, {N}), degree=({p}, {q}), dim={self.dim})"

    def __eq__(self, other):
        if not isinstance(other, BSplineSurface):
            return NotImplemented
        mine = self._w
        theirs = getattr(other, "_w", np.ones(other.size))
        return BSplineSurface.__eq__(self, other) and np.array_equal(mine, theirs)

    __hash__ = None
    kind, plain = "surface", BSplineSurface  # (RationalFiles: the STEP and IGES files)

    # ------------------------------------------------------------------ evaluation
    def partials(self, s, t, ds=0, dt=0, grid=False):
        """``S[a][b]`` for ``a <= ds``, ``b <= dt``: the partials at the points (scattered or grid)."""
        if grid:
            s, t = _params(s, "s").ravel(), _params(t, "t").ravel()
        else:
            s, t = (x.ravel() for x in np.broadcast_arrays(_params(s, "s"), _params(t, "t")))
        (U, V), (p, q), Pw = self._knots, self._degree, self.homogeneous()
        Bs = [basis_values(U, p, s, a) for a in range(ds + 1)]
        Bt = [basis_values(V, q, t, b) for b in range(dt + 1)]
        rule = "ai,bj,ijk->abk" if grid else "ni,nj,ijk->nk"
        H = [[np.einsum(rule, Bs[a], Bt[b], Pw, optimize=True).reshape(-1, Pw.shape[-1])
              for b in range(dt + 1)] for a in range(ds + 1)]
        S = rational_derivatives(H, ds, dt)
        if grid:
            S = [[x.reshape(len(s), len(t), -1) for x in row] for row in S]
        return S

    def __call__(self, s, t, grid=False):
        """The points ``(n, d)`` (``grid=True``: ``(n_s, n_t, d)``), as :class:`BSplineSurface`."""
        return self.partials(s, t, 0, 0, grid)[0][0]

    def derivative(self, ds=1, dt=0):
        """The partial ``d^(ds+dt) S / ds^ds dt^dt`` as a callable ``(s, t, grid=False)``."""
        ds = check_int(ds, "ds", "NURBSSurface.derivative", minimum=0)
        dt = check_int(dt, "dt", "NURBSSurface.derivative", minimum=0)
        return _Partial(self, ds, dt)

    def as_3d(self):
        """Plane surfaces (``d = 2``) get ``z = 0``; heights (``d = 1``) are refused.

        The graph ``(s, t, z)`` of a rational height field is not a NURBS of
        the same degree (``s`` is not reproduced by weighted Greville
        abscissae), so it is not exported.
        """
        if self.dim == 3:
            return self
        if self.dim == 1:
            raise DataError("A rational height field (d = 1) has no exact 3-D NURBS of the same "
                            "degree; fit the x y z points (d = 3) with rational=True to export it.")
        P = np.concatenate([self._P, np.zeros(self.size + (1,))], axis=-1)
        return NURBSSurface(P, self._w, self._knots, self._degree, self.metadata)

    # ------------------------------------------------------------------ files
    def to_dict(self):
        """A JSON-ready dict (lossless), with the ``weights``."""
        return {**super().to_dict(), "format": SURFACE_FORMAT, "weights": self._w.tolist()}

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict`; FileFormatError on anything else (:func:`~funcnets.surface.rational.read_nurbs`)."""
        return read_nurbs(cls, data, SURFACE_FORMAT, "surface")

    @classmethod
    def from_json(cls, text_or_path):
        """Read :meth:`to_json` output (text, or a path to a ``.json`` file)."""
        return cls.from_dict(read_json_file(text_or_path, "The NURBS surface file"))


def as_rational(spline):
    """A :class:`BSplineSurface` or :class:`BSplineCurve` as the same NURBS, all weights 1.

    >>> import numpy as np
    >>> from funcnets.surface import BSplineCurve
    >>> line = BSplineCurve([[0.0, 0.0], [2.0, 1.0]], [0, 0, 1, 1], 1)
    >>> as_rational(line), as_rational(line)(0.5).tolist(), as_rational(line) == line
    (NURBSCurve(size=2, degree=1, dim=2), [[1.0, 0.5]], True)
    """
    if isinstance(spline, (NURBSSurface, NURBSCurve)):
        return spline
    if isinstance(spline, BSplineSurface):
        return NURBSSurface.of_plain(spline)
    if isinstance(spline, BSplineCurve):
        return NURBSCurve.of_plain(spline)
    raise ParameterError(f"as_rational takes a BSplineSurface or a BSplineCurve. Got "
                         f"{type(spline).__name__} instead.")
