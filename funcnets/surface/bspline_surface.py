"""The B-spline surface value class.

A :class:`BSplineSurface` is the tensor product (paper eq. 3 and 10)::

    S(s, t) = sum_{i<M} sum_{j<N} P[i, j] N_{i,p}(s) N_{j,q}(t),    s, t in [0, 1]

with control points ``P`` of shape ``(M, N, d)`` (``d`` = 1, 2 or 3),
clamped knot vectors ``knots = (U, V)`` of lengths ``M + p + 1`` and
``N + q + 1`` and ``degree = (p, q)`` (polynomial degree; the paper's order
is ``degree + 1``).  Index order: the first control-point index goes with
``s``, the second with ``t``.

It is an immutable value: :func:`funcnets.surface.fit_surface` makes one,
:meth:`derivative` returns another, and it serializes losslessly to JSON.

Examples
--------
>>> import numpy as np
>>> from funcnets.surface import BSplineSurface
>>> from funcnets.surface.knots import uniform_knots
>>> P = np.zeros((4, 4, 3))
>>> P[..., 0], P[..., 1] = np.meshgrid(np.linspace(0, 1, 4), np.linspace(0, 2, 4), indexing="ij")
>>> surf = BSplineSurface(P, (uniform_knots(4, 3), uniform_knots(4, 3)), 3)
>>> surf(0.5, 0.25).round(6).tolist()          # a flat, affinely parameterized sheet
[[0.5, 0.5, 0.0]]
>>> surf.normals(0.5, 0.25).round(6).tolist()
[[0.0, 0.0, 1.0]]
>>> BSplineSurface.from_json(surf.to_json()) == surf
True
"""


import numpy as np
from scipy.interpolate import BSpline

from .._render import render
from .._validation import MAX_DEGREE, check_int
from ..bases.bspline_kernels import MIN_EVAL_POINTS, evaluate_tensor, kernels
from ..errors import DataError, FileFormatError, FuncNetError, ParameterError
from .fit_summary import summary_text
from .knots import check_knots
from .._io import write_json
from .._io import check_spline_file
from .._io import read_json_file
from .cad_occt import read_one, write_cad
from .export import write_3dm, write_obj, write_stl
from .geotiff import write_geotiff
from .view3d import to_pyvista

__all__ = ["BSplineSurface"]

_FORMAT = "funcnets.BSplineSurface"


class BSplineSurface:
    """A tensor-product B-spline surface on [0, 1] x [0, 1].

    Parameters
    ----------
    control_points : array_like, shape (M, N, d) or (M, N)
        The control net; ``(M, N)`` is read as ``d = 1`` (heights).
    knots : pair of array_like
        Clamped knot vectors ``(U, V)`` on [0, 1], lengths ``M + p + 1`` and ``N + q + 1``.
    degree : int or pair of int
        Polynomial degrees ``(p, q)``.
    metadata : dict, optional
        JSON-serializable information about how the surface was made (errors,
        parameterization); kept by :meth:`to_json` and ignored by ``==``.
    """

    def __init__(self, control_points, knots, degree, metadata=None):
        P = np.array(control_points, dtype=float)
        if P.ndim == 2:
            P = P[:, :, None]
        if P.ndim != 3 or P.shape[2] not in (1, 2, 3):
            raise DataError(
                "control_points must have shape (M, N, d) with d in 1, 2, 3. "
                f"Got shape {np.shape(control_points)} instead."
            )
        if not np.all(np.isfinite(P)):
            raise DataError("control_points must be finite.")
        p, q = _degree_pair(degree, "BSplineSurface")
        if len(knots) != 2:
            raise ParameterError(
                "The 'knots' parameter of BSplineSurface must be a pair (U, V). "
                f"Got {len(knots)} entries instead."
            )
        M, N = P.shape[:2]
        for n_basis, deg, name in ((M, p, "s"), (N, q, "t")):
            if n_basis < deg + 1:
                raise ParameterError(
                    f"A degree-{deg} B-spline needs at least {deg + 1} control points in the "
                    f"{name}-direction. Got {n_basis} instead."
                )
        U = check_knots(knots[0], M, p, "s")
        V = check_knots(knots[1], N, q, "t")
        self._P, self._knots, self._degree = P, (U, V), (p, q)
        self._P.setflags(write=False)
        U.setflags(write=False)
        V.setflags(write=False)
        self.metadata = dict(metadata or {})

    # ------------------------------------------------------------------ properties
    @property
    def control_points(self):
        """The control net, shape ``(M, N, d)`` (read-only)."""
        return self._P

    @property
    def knots(self):
        """The pair of clamped knot vectors ``(U, V)``."""
        return self._knots

    @property
    def degree(self):
        """The pair of polynomial degrees ``(p, q)``."""
        return self._degree

    @property
    def size(self):
        """``(M, N)``, the numbers of control points."""
        return self._P.shape[:2]

    @property
    def dim(self):
        """``d``, the dimension of the points (1 for heights)."""
        return self._P.shape[2]

    @classmethod
    def _trusted(cls, control_points, knots, degree, metadata=None):
        """A surface from the learner's own output: knots from ``resolve_knots``, finite ``(M, N, d)`` net.

        Skips the validation of the public constructor (the inputs were checked on the way in).
        """
        P = np.array(control_points, dtype=float)
        U, V = (np.array(k, dtype=float) for k in knots)
        for array in (P, U, V):
            array.setflags(write=False)
        return cls._from_parts(P, (U, V), tuple(degree), metadata)

    def with_metadata(self, metadata):
        """The same surface (shared read-only arrays, no re-validation) with other ``metadata``."""
        return self._from_parts(self._P, self._knots, self._degree, metadata)

    @classmethod
    def _from_parts(cls, P, knots, degree, metadata):
        surface = object.__new__(cls)
        surface._P, surface._knots, surface._degree = P, knots, degree
        surface.metadata = dict(metadata or {})
        return surface

    # ---------------------------------------------------------- fitted data
    @property
    def parameters(self):
        """``(s, t)``: the parameters every point was fitted at (after foot-point correction).

        ``None`` for a surface that :func:`~funcnets.surface.fit_surface` did not
        fit in this session (the points are not stored in files).  Scattered:
        two ``(n,)`` arrays; grid: ``(n_s,)`` and ``(n_t,)``.
        """
        data = getattr(self, "_fit_data", None)
        return None if data is None else (data.s, data.t)

    @property
    def residuals(self):
        """``points - S(s, t)`` at the fitted parameters, ``(n, d)`` (grid: ``(n_s, n_t, d)``), or None.

        >>> import numpy as np
        >>> from funcnets.surface import fit_surface
        >>> xy = np.random.default_rng(0).random((300, 2))
        >>> surf = fit_surface(np.c_[xy, xy[:, 0] * xy[:, 1]], params="xy", size=5)
        >>> s, t = surf.parameters
        >>> surf.residuals.shape, bool(np.abs(surf.residuals).max() < 1e-12)
        ((300, 3), True)
        """
        data = getattr(self, "_fit_data", None)
        if data is None:
            return None
        if getattr(self, "_residuals", None) is None:
            grid = data.layout == "grid"
            self._residuals = data.values - self(data.s, data.t, grid=grid)
        return self._residuals

    def at_xy(self, x, y):
        """Evaluate a height-field surface (``params="xy"``) at ``(x, y)`` in the data's units.

        Returns the ``(n, 3)`` surface points over ``(x, y)``: x and y are
        reproduced exactly (they are planes), z is the fitted height.

        >>> import numpy as np
        >>> from funcnets.surface import fit_surface
        >>> rng = np.random.default_rng(1)
        >>> x, y = 100 + 50 * rng.random(400), -20 + 10 * rng.random(400)
        >>> surf = fit_surface(np.c_[x, y, 0.1 * x - y], params="xy", size=4)
        >>> np.round(surf.at_xy([120.0], [-15.0]), 9).tolist()
        [[120.0, -15.0, 27.0]]
        """
        frame = self.metadata.get("xy_frame")
        if frame is None:
            raise ParameterError(
                "at_xy needs a surface fitted with params='xy' (its metadata 'xy_frame' maps x, y "
                "to the parameters); call the surface with (s, t) in [0, 1] instead.")
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        (x0, y0), (sx, sy) = frame["origin"], frame["span"]
        s, t = (x.ravel() - x0) / sx, (y.ravel() - y0) / sy
        outside = (s < -1e-12) | (s > 1 + 1e-12) | (t < -1e-12) | (t > 1 + 1e-12)
        if np.any(outside):
            raise DataError(
                f"{int(outside.sum())} of the (x, y) points lie outside the fitted rectangle "
                f"x in [{x0:.6g}, {x0 + sx:.6g}], y in [{y0:.6g}, {y0 + sy:.6g}].")
        return self(np.clip(s, 0, 1), np.clip(t, 0, 1))

    def summary(self):
        """Size, errors at the data and, for a fit to a tolerance, the knots and the error per round (text)."""
        return summary_text(self)

    def __repr__(self):
        (M, N), (p, q) = self.size, self.degree
        return f"BSplineSurface(size=({M}, {N}), degree=({p}, {q}), dim={self.dim})"

    def __eq__(self, other):
        if not isinstance(other, BSplineSurface):
            return NotImplemented
        return (
            self.degree == other.degree
            and self._P.shape == other._P.shape
            and np.array_equal(self._P, other._P)
            and all(np.array_equal(a, b) for a, b in zip(self.knots, other.knots))
        )

    __hash__ = None

    def _repr_mimebundle_(self, include=None, exclude=None):
        """IPython's display: a small picture (PNG) with the size, degree and errors (HTML)."""
        return render("surface_bundle", self, include, exclude)

    # ------------------------------------------------------------------ evaluation
    def __call__(self, s, t, grid=False):
        """Evaluate the surface.

        Parameters
        ----------
        s, t : array_like
            Parameters in [0, 1].  Scattered (default): broadcast together and
            flattened to ``n`` points.  ``grid=True``: 1-D arrays of lengths
            ``n_s`` and ``n_t``.

        Returns
        -------
        ndarray
            ``(n, d)``, or ``(n_s, n_t, d)`` with ``grid=True``.

        Raises
        ------
        DataError
            A parameter lies outside [0, 1] or is not finite.

        Scattered points are evaluated by scipy's ``NdBSpline``, or with
        ``funcnets[fast]`` installed by a compiled loop
        (:mod:`funcnets.bases.bspline_kernels`), the same values to rounding.
        """
        if grid:
            s, t = _params(s, "s").ravel(), _params(t, "t").ravel()
            Bs = BSpline.design_matrix(s, self._knots[0], self._degree[0])
            Bt = BSpline.design_matrix(t, self._knots[1], self._degree[1])
            M, N, d = self._P.shape
            A = (Bs @ self._P.reshape(M, N * d)).reshape(len(s), N, d)
            return np.matmul(A.transpose(0, 2, 1), Bt.toarray().T).transpose(0, 2, 1)
        s, t = np.broadcast_arrays(_params(s, "s"), _params(t, "t"))
        if kernels(s.size, MIN_EVAL_POINTS) is not None:  # funcnets[fast]: the numba loop
            return evaluate_tensor(s.ravel(), t.ravel(), self._knots, self._degree, self._P)
        # scipy's compiled tensor-product evaluation (same knots, same control net)
        return self._ndbspline()(np.column_stack([s.ravel(), t.ravel()]))

    def _ndbspline(self):
        if getattr(self, "_nd", None) is None:
            from scipy.interpolate import NdBSpline

            self._nd = NdBSpline(self._knots, self._P, self._degree, extrapolate=False)
        return self._nd

    def derivative(self, ds=1, dt=0):
        """The partial derivative surface ``d^(ds+dt) S / ds^ds dt^dt``.

        It is again a B-spline surface, of degrees ``(p - ds, q - dt)``, on the
        inner knots (NURBS Book eq. 3.7).  Beyond the degree it is zero.

        >>> import numpy as np
        >>> from funcnets.surface.knots import uniform_knots
        >>> P = np.arange(9.0).reshape(3, 3)           # z = 6 s + 2 t, bilinear-exact
        >>> S = BSplineSurface(P, (uniform_knots(3, 2), uniform_knots(3, 2)), 2)
        >>> S.derivative(1, 0)(0.3, 0.8).round(12).tolist(), S.derivative(0, 1)(0.1, 0.2).round(12).tolist()
        ([[6.0]], [[2.0]])
        """
        ds = check_int(ds, "ds", "BSplineSurface.derivative", minimum=0)
        dt = check_int(dt, "dt", "BSplineSurface.derivative", minimum=0)
        P, (U, V), (p, q) = self._P, self._knots, self._degree
        if ds > p or dt > q:
            return BSplineSurface(np.zeros((1, 1, self.dim)), ([0.0, 1.0], [0.0, 1.0]), 0)
        for _ in range(ds):
            P, U, p = _differentiate(P, U, p)
        for _ in range(dt):
            Pt, V, q = _differentiate(P.transpose(1, 0, 2), V, q)
            P = Pt.transpose(1, 0, 2)
        return BSplineSurface(P, (U, V), (p, q))

    def normals(self, s, t):
        """Unit normals ``S_s x S_t / |S_s x S_t|`` at the points, shape ``(n, 3)``.

        Only for ``d = 3``; where the cross product vanishes (a degenerate
        point) the normal is NaN.
        """
        if self.dim != 3:
            raise DataError(f"Normals need a surface in 3-D; this one has d = {self.dim}.")
        n = np.cross(self.derivative(1, 0)(s, t), self.derivative(0, 1)(s, t))
        length = np.linalg.norm(n, axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(length > 0, n / length, np.nan)

    def greville(self):
        """Greville abscissae ``(xi (M,), eta (N,))``: ``sum_i xi_i N_i(s) = s``."""
        out = []
        for knots, deg, n in zip(self._knots, self._degree, self.size):
            if deg == 0:
                out.append((knots[:-1] + knots[1:]) / 2)
            else:
                out.append(np.array([knots[i + 1 : i + deg + 1].mean() for i in range(n)]))
        return tuple(out)

    def as_3d(self):
        """The surface as a 3-D surface, for export and pictures.

        ``d = 3`` is returned unchanged.  Heights (``d = 1``) become the graph
        ``(s, t, z)``: the x and y control coordinates are the Greville abscissae,
        which reproduce ``x = s`` and ``y = t`` exactly.  Plane curves
        (``d = 2``) get ``z = 0``.
        """
        if self.dim == 3:
            return self
        M, N = self.size
        P = np.zeros((M, N, 3))
        if self.dim == 1:
            xi, eta = self.greville()
            P[..., 0], P[..., 1] = np.meshgrid(xi, eta, indexing="ij")
            P[..., 2] = self._P[..., 0]
        else:
            P[..., :2] = self._P
        return BSplineSurface(P, self._knots, self._degree, self.metadata)

    # ------------------------------------------------------------------ files
    def to_dict(self):
        """A JSON-ready dict (lossless: floats are written with full precision)."""
        return {
            "format": _FORMAT,
            "version": 1,
            "degree": list(self._degree),
            "knots": [k.tolist() for k in self._knots],
            "control_points": self._P.tolist(),
            "metadata": self.metadata,
        }

    def to_json(self, path=None):
        """Serialize to JSON text; with ``path``, also write it (atomically)."""
        return write_json(self.to_dict(), path)

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict`; FileFormatError on anything else."""
        data = check_spline_file(data, _FORMAT, "surface")  # every field typed and bounded
        try:
            P = np.array(data["control_points"], dtype=float)
            knots = tuple(np.array(k, dtype=float) for k in data["knots"])
            return cls(P, knots, data["degree"], data.get("metadata"))
        except FuncNetError as err:
            raise FileFormatError(f"The B-spline surface file is inconsistent: {err}") from err

    @classmethod
    def from_json(cls, text_or_path):
        """Read :meth:`to_json` output (text, or a path to a ``.json`` file)."""
        return cls.from_dict(read_json_file(text_or_path, "The B-spline surface file"))

    def to_3dm(self, path):
        """Write a Rhino ``.3dm`` file with this surface as a NURBS surface (needs rhino3dm)."""
        write_3dm(self, path)

    def to_step(self, path):
        """Write a STEP file (AP214) with this surface, exactly (needs the extra ``step``, OpenCASCADE).

        Heights and plane surfaces are lifted to 3-D first (:meth:`as_3d`);
        :meth:`from_step` reads the file back to the same surface (docs/export.md).
        """
        write_cad(self, path, "step")

    def to_iges(self, path):
        """Write an IGES file (entity 128) with this surface, exactly (needs the extra ``step``)."""
        write_cad(self, path, "iges")

    @classmethod
    def from_step(cls, path, index=None):
        """The B-spline surface of a STEP file (the ``index``-th where it holds several; needs ``step``).

        Knots are mapped affinely onto [0, 1] (the file's range is kept in
        ``metadata["parameter_range"]``); rational (NURBS) surfaces are refused.
        """
        return read_one(path, cls, index, "step")

    @classmethod
    def from_iges(cls, path, index=None):
        """The B-spline surface of an IGES file, as :meth:`from_step` (needs the extra ``step``)."""
        return read_one(path, cls, index, "iges")

    def to_geotiff(self, path, like, shape=None):
        """Write the heights of a DEM's fit as a GeoTIFF on the grid of the raster ``like`` (extra ``gis``).

        ``shape=(rows, cols)`` resamples the extent of ``like``; see
        :func:`funcnets.surface.geotiff.write_geotiff`.  Returns the heights.
        """
        return write_geotiff(self, path, like, shape)

    def to_pyvista(self, resolution=64, points=None):
        """A ``pyvista.MultiBlock`` to rotate in a notebook: the mesh, the control net, the data (extra ``view``).

        See :func:`funcnets.surface.view3d.to_pyvista`.
        """
        return to_pyvista(self, resolution, points)

    def to_obj(self, path, resolution=64):
        """Write a triangulated mesh of the surface as Wavefront OBJ."""
        write_obj(self, path, resolution)

    def to_stl(self, path, resolution=64):
        """Write a triangulated mesh of the surface as binary STL."""
        write_stl(self, path, resolution)


def _differentiate(P, U, p):
    """The derivative along the first axis of the net ``P``: (control points, knots, degree).

    An interior knot of multiplicity ``p + 1`` (a jump) leaves one function of
    degree ``p - 1`` with an empty support; it is dropped with one copy of the
    knot, so that the derivative is again a valid B-spline of the same values.
    """
    span = U[p + 1 : -1] - U[1 : -p - 1]
    keep = span > 0
    P = p * (P[1:] - P[:-1])[keep] / span[keep][:, None, None]
    return P, np.delete(U[1:-1], np.flatnonzero(~keep)), p - 1


def _degree_pair(degree, owner):
    if isinstance(degree, (tuple, list, np.ndarray)):
        if len(degree) != 2:
            raise ParameterError(
                f"The 'degree' parameter of {owner} must be an int or a pair of ints. "
                f"Got {degree!r} instead."
            )
        return tuple(check_int(d, "degree", owner, minimum=0, limit=MAX_DEGREE) for d in degree)
    d = check_int(degree, "degree", owner, minimum=0, limit=MAX_DEGREE)
    return d, d


def _params(x, name):
    x = np.asarray(x, dtype=float)
    bad = ~((x >= 0.0) & (x <= 1.0))
    if np.any(bad):
        raise DataError(
            f"{int(bad.sum())} of the {x.size} '{name}' parameters lie outside [0, 1] "
            "(or are not finite). B-spline surfaces are defined on [0, 1] x [0, 1]; "
            "rescale the parameters."
        )
    return x
