"""B-spline curves: the value class, fitting through the engine, and spline spaces.

A curve is the one-dimensional case of the surface network: its coordinates
lie in the span of given functions ``f_0..f_m`` of one parameter ``s``::

    x(s) = sum_{i=0}^{m} P_i f_i(s),        s in [0, 1]

(:func:`funcnets.models.parametric_curve`).  With B-spline bases for the
family ``f`` the learned constants ``P_i`` are the control polygon.
:func:`fit_curve` prepares the data (parameters, knots) exactly as
:func:`~funcnets.surface.fit_surface` does -- the same parameterizations
(:mod:`funcnets.surface.parameterize`), the same knot rules
(:mod:`funcnets.surface.knots`) -- and hands the network to :func:`funcnets.fit`.

Curves also feed the Gordon surfaces and the curve constraints
(:mod:`funcnets.surface.gordon`, :mod:`funcnets.surface.curve_constraints`),
which need a curve in a *larger* spline space: :func:`common_space` finds the
smallest space holding several curves (knots merged, degree raised) and
:func:`embedding_matrix` moves coefficients into it exactly (knot insertion and
degree elevation in one step).

Examples
--------
>>> import numpy as np
>>> import funcnets as fn
>>> u = np.linspace(0, 1, 40)
>>> points = np.c_[np.cos(2 * u), np.sin(2 * u), u]          # a helix arc
>>> curve = fn.surface.fit_curve(points, size=8, params="uniform")
>>> curve, curve.control_points.shape
(BSplineCurve(size=8, degree=3, dim=3), (8, 3))
>>> bool(curve.metadata["max_error"] < 1e-4)
True
"""

from functools import lru_cache

import numpy as np
from scipy.interpolate import BSpline

from .._io import check_spline_file, jsonable, read_json_file, write_json
from .._validation import MAX_BASIS, MAX_DEGREE, check_choice, check_int, check_weights
from ..errors import DataError, FileFormatError, FuncNetError, ParameterError
from .cad_occt import read_one, write_cad
from .fit_summary import summary_text
from .knots import check_knots, resolve_knots
from .parameterize import GRID_METHODS, grid_parameters
from ..learn import fit
from .rational import RationalFiles, check_positive_weights, fit_rational_curve, rational_derivatives, read_nurbs

__all__ = ["BSplineCurve", "NURBSCurve", "fit_curve", "as_bspline", "common_space", "embedding_matrix",
           "space_difference", "KNOT_TOLERANCE"]

#: The ``format`` field of a curve's JSON file.
CURVE_FORMAT = "funcnets.BSplineCurve"
#: The ``format`` field of a rational curve's JSON file.
NURBS_CURVE_FORMAT = "funcnets.NURBSCurve"
#: Knots closer than this are the same knot when spaces are compared or merged.
KNOT_TOLERANCE = 1e-12
#: The refinement to a tolerance, ``[curve_to_tolerance]``: :mod:`funcnets.surface.tolerance` puts it
#: here when it loads (with the package: it needs the surface learner, which needs this module).
TO_TOLERANCE = []
#: Largest residual (relative to the coefficients) accepted when a curve is moved into a superspace.
EMBED_TOLERANCE = 1e-9


class BSplineCurve:
    """A B-spline curve on [0, 1]: ``x(s) = sum_i P[i] N_{i,p}(s)``.

    Parameters
    ----------
    control_points : array_like, shape (n, d) or (n,)
        The control polygon; ``(n,)`` is read as ``d = 1``.
    knots : array_like
        Clamped knot vector on [0, 1] of length ``n + degree + 1``.
    degree : int
        Polynomial degree (cubic = 3).
    metadata : dict, optional
        How the curve was made (errors, parameterization); ignored by ``==``.

    Examples
    --------
    >>> import numpy as np
    >>> line = BSplineCurve([[0.0, 0.0], [2.0, 1.0]], [0, 0, 1, 1], 1)
    >>> line([0.0, 0.5, 1.0]).tolist()
    [[0.0, 0.0], [1.0, 0.5], [2.0, 1.0]]
    >>> line.bspline.c.shape                       # a scipy BSpline with vector coefficients
    (2, 2)
    """

    def __init__(self, control_points, knots, degree, metadata=None):
        P = np.array(control_points, dtype=float)
        if P.ndim == 1:
            P = P[:, None]
        if P.ndim != 2 or not np.all(np.isfinite(P)):
            raise DataError(
                "control_points must be a finite (n, d) array. "
                f"Got shape {np.shape(control_points)} instead."
            )
        degree = check_int(degree, "degree", "BSplineCurve", minimum=0, limit=MAX_DEGREE)
        if len(P) < degree + 1:
            raise ParameterError(
                f"A degree-{degree} B-spline curve needs at least {degree + 1} control points. "
                f"Got {len(P)} instead."
            )
        knots = check_knots(knots, len(P), degree, "s")
        P.setflags(write=False)
        knots.setflags(write=False)
        self._P, self._knots, self._degree = P, knots, degree
        self.metadata = dict(metadata or {})

    @property
    def control_points(self):
        """The control polygon, shape ``(n, d)`` (read-only)."""
        return self._P

    @property
    def knots(self):
        """The clamped knot vector."""
        return self._knots

    @property
    def degree(self):
        """The polynomial degree."""
        return self._degree

    @property
    def size(self):
        """``n``, the number of control points."""
        return len(self._P)

    @property
    def dim(self):
        """``d``, the dimension of the points."""
        return self._P.shape[1]

    @property
    def bspline(self):
        """The same curve as a ``scipy.interpolate.BSpline`` (coefficients ``(n, d)``)."""
        return BSpline(self._knots, self._P, self._degree, extrapolate=False)

    def __call__(self, s):
        """The points at parameters ``s`` in [0, 1]: an ``(len(s), d)`` array."""
        s = check_curve_parameters(s)
        return np.asarray(BSpline.design_matrix(s, self._knots, self._degree) @ self._P)

    def summary(self):
        """Size, errors at the data and, for a fit to a tolerance, the knots and the error per round (text)."""
        return summary_text(self)

    def __repr__(self):
        return f"BSplineCurve(size={self.size}, degree={self._degree}, dim={self.dim})"

    # ------------------------------------------------------------------ files
    def to_dict(self):
        """A JSON-ready dict (lossless: floats are written with full precision).

        >>> line = BSplineCurve([[0.0, 0.0], [2.0, 1.0]], [0, 0, 1, 1], 1)
        >>> BSplineCurve.from_json(line.to_json()) == line
        True
        """
        return {"format": CURVE_FORMAT, "version": 1, "degree": self._degree,
                "knots": self._knots.tolist(), "control_points": self._P.tolist(),
                "metadata": jsonable(self.metadata)}

    def to_json(self, path=None):
        """Serialize to JSON text; with ``path``, also write it (atomically)."""
        return write_json(self.to_dict(), path)

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict`; FileFormatError on anything else."""
        data = check_spline_file(data, CURVE_FORMAT, "curve")  # every field typed and bounded
        try:
            return cls(np.array(data["control_points"], dtype=float), np.array(data["knots"], dtype=float),
                       data["degree"], data.get("metadata"))
        except (ValueError, TypeError, FuncNetError) as err:
            raise FileFormatError(f"The B-spline curve file is inconsistent: {err}") from err

    @classmethod
    def from_json(cls, text_or_path):
        """Read :meth:`to_json` output (text, or a path to a ``.json`` file)."""
        return cls.from_dict(read_json_file(text_or_path, "The B-spline curve file"))

    def to_step(self, path):
        """Write a STEP file with this curve, exactly (needs the extra ``step``, OpenCASCADE).

        Plane curves get ``z = 0``; see :mod:`funcnets.surface.cad_occt`.
        """
        write_cad(self, path, "step")

    def to_iges(self, path):
        """Write an IGES file (entity 126) with this curve, exactly (needs the extra ``step``)."""
        write_cad(self, path, "iges")

    @classmethod
    def from_step(cls, path, index=None):
        """The free B-spline curve of a STEP file (the ``index``-th where it holds several)."""
        return read_one(path, cls, index, "step")

    @classmethod
    def from_iges(cls, path, index=None):
        """The free B-spline curve of an IGES file, as :meth:`from_step`."""
        return read_one(path, cls, index, "iges")

    def __eq__(self, other):
        if not isinstance(other, BSplineCurve):
            return NotImplemented
        return (self._degree == other._degree and np.array_equal(self._knots, other._knots)
                and self._P.shape == other._P.shape and np.array_equal(self._P, other._P))

    __hash__ = None


class NURBSCurve(RationalFiles, BSplineCurve):
    """A rational B-spline curve on [0, 1]: ``sum_i w_i P_i N_i(s) / sum_i w_i N_i(s)``.

    Parameters
    ----------
    control_points : array_like, shape (n, d) or (n,)
    weights : array_like, shape (n,)
        Positive weights.
    knots, degree, metadata
        As :class:`~funcnets.surface.BSplineCurve`.
    """

    def __init__(self, control_points, weights, knots, degree, metadata=None):
        super().__init__(control_points, knots, degree, metadata)
        w = check_positive_weights(weights, (self.size,), "NURBSCurve")
        w.setflags(write=False)
        self._w = w

    @property
    def weights(self):
        """The ``(n,)`` positive weights (read-only)."""
        return self._w

    @property
    def bspline(self):
        """Refused: a scipy ``BSpline`` has no weights (use :meth:`homogeneous_bspline`)."""
        raise ParameterError("A NURBSCurve is not a scipy BSpline (it has weights); use "
                             "curve.homogeneous_bspline, the (w P, w) curve, and divide by its last "
                             "coordinate.")

    @property
    def homogeneous_bspline(self):
        """The homogeneous curve ``(w P, w)`` as a ``scipy.interpolate.BSpline`` (coefficients ``(n, d + 1)``)."""
        return BSpline(self._knots, np.c_[self._P * self._w[:, None], self._w], self._degree,
                       extrapolate=False)

    def derivatives(self, s, order=1):
        """``[C, C', ..., C^(order)]`` at ``s``: each ``(len(s), d)`` (NURBS Book eq. 4.8)."""
        s = check_curve_parameters(s)
        hom = self.homogeneous_bspline
        H = [[hom(s, k)] for k in range(order + 1)]
        S = rational_derivatives(H, order, 0)
        return [row[0] for row in S]

    def __call__(self, s):
        return self.derivatives(s, 0)[0]

    def __repr__(self):
        return f"NURBSCurve(size={self.size}, degree={self._degree}, dim={self.dim})"

    def __eq__(self, other):
        if not isinstance(other, BSplineCurve):
            return NotImplemented
        theirs = getattr(other, "_w", np.ones(other.size))
        return BSplineCurve.__eq__(self, other) and np.array_equal(self._w, theirs)

    __hash__ = None
    kind, plain = "curve", BSplineCurve  # (RationalFiles: the STEP and IGES files)

    def to_dict(self):
        """A JSON-ready dict (lossless), with the ``weights``."""
        return {**super().to_dict(), "format": NURBS_CURVE_FORMAT, "weights": self._w.tolist(),
                "metadata": jsonable(self.metadata)}

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict`; FileFormatError on anything else (:func:`~funcnets.surface.rational.read_nurbs`)."""
        return read_nurbs(cls, data, NURBS_CURVE_FORMAT, "curve")

    @classmethod
    def from_json(cls, text_or_path):
        """Read :meth:`to_json` output (text, or a path to a ``.json`` file)."""
        return cls.from_dict(read_json_file(text_or_path, "The NURBS curve file"))


def check_curve_parameters(s):
    """``s`` as a flat float array in [0, 1] (DataError counting those outside or not finite)."""
    s = np.atleast_1d(np.asarray(s, dtype=float)).ravel()
    bad = ~((s >= 0.0) & (s <= 1.0))
    if np.any(bad):
        raise DataError(f"{int(bad.sum())} of the {s.size} parameters lie outside [0, 1] (or are "
                        "not finite). B-spline curves here are defined on [0, 1].")
    return s


# ---------------------------------------------------------------------- fitting
def fit_curve(points, size=None, degree=3, params="chord", knots="uniform", weights=None, *, rational=False,
              tolerance=None, norm="rms", max_rounds=None, refine_positions=False):
    """Fit a B-spline curve to ordered points by the curve network (least squares).

    Parameters
    ----------
    points : array_like, shape (n, d)
        The points in their order along the curve (``d >= 1``; ``(n,)`` is
        read as ``d = 1``).
    size : int
        Number of control points (at least ``degree + 1``, at most ``n``); with
        ``tolerance``, the largest number allowed (optional).
    degree : int, default 3
        Polynomial degree.
    params : "chord", "uniform" or array of shape (n,)
        Parameters of the points: averaged chord length or index-uniform
        (:func:`funcnets.surface.parameterize.grid_parameters` applied to the
        one line of points), or given values in [0, 1], nondecreasing along
        the points.
    knots : "uniform", "averaging" or array
        Knot placement (:func:`funcnets.surface.knots.resolve_knots`): a rule,
        a full clamped knot vector or only the interior knots.
    weights : array_like, shape (n,), optional
        Nonnegative weight of each point's squared error.
    rational : bool, default False
        Fit a NURBS curve (:class:`~funcnets.surface.nurbs.NURBSCurve`): the
        homogeneous linear fit of :func:`funcnets.models.rational_curve`, then
        weights, control points and the points' parameters refined on the
        distances (:mod:`funcnets.surface.rational`; the errors are at the
        final parameters, and ``parameterization`` says how many steps moved
        them; docs/nurbs.md).
    tolerance : float, optional
        Fit to a tolerance instead of a size: knots are inserted where the
        residual is until the error in ``norm`` (``"rms"``, ``"max"`` or
        ``"sse"``, the sum of squares: scipy's ``make_splrep(s=...)``) is at
        most ``tolerance`` (:mod:`funcnets.surface.tolerance`, docs/tolerance.md).
    norm : {"rms", "max", "sse"}
    max_rounds : int, optional
        Refinement rounds at most; at the limit, the best fit and a ``ToleranceWarning``.
    refine_positions : bool, default False
        With ``tolerance``: move the knots to a least-squares optimum after each round (free knots).

    Returns
    -------
    BSplineCurve
        ``metadata`` holds ``size``, ``degree``, ``n_points``,
        ``parameterization`` and the errors at the data (Euclidean distances
        ``|x(s_k) - x_k|``): ``rms_error``, ``mean_error``, ``max_error``;
        with ``tolerance``, also ``tolerance`` (the knots, and the size and
        error of every round).

    Raises
    ------
    DataError
        Bad shapes, non-finite values, fewer points than control points,
        parameters outside [0, 1] or not in the order of the points.
    ParameterError
        Size or degree out of range, unknown parameter or knot rule.
    BasisError
        Bad knots, or a basis function without data in its support.

    Examples
    --------
    >>> import numpy as np
    >>> s = np.linspace(0, 1, 30)
    >>> curve = fit_curve(np.c_[s, s**3], size=4, params=s)     # a cubic: recovered exactly
    >>> bool(curve.metadata["max_error"] < 1e-12)
    True
    """
    X = _curve_points(points)
    degree = check_int(degree, "degree", "fit_curve", minimum=0, limit=MAX_DEGREE)
    if tolerance is not None:
        if rational:
            raise ParameterError("fit_curve(..., rational=True) takes a size, not a tolerance: the "
                                 "refinement to a tolerance inserts knots into B-spline curves only. "
                                 "Fit rational=True with size=, or tolerance= without rational.")
        return _curve_to_tolerance(X, size, degree, params, knots, weights, tolerance, norm, max_rounds,
                                   refine_positions)
    if size is None:
        raise ParameterError("fit_curve needs size= (the number of control points) or tolerance= "
                             "(an error to meet, knots placed where the data need them).")
    size = check_int(size, "size", "fit_curve", minimum=degree + 1, limit=MAX_BASIS)
    if len(X) < size:
        raise DataError(
            f"{len(X)} points cannot determine {size} control points. "
            "Use fewer control points or more points."
        )
    s, method = _curve_parameters(X, params)
    w = check_weights(weights, (len(X),), "fit_curve", per="point")
    if isinstance(knots, str):
        check_choice(knots, "knots", "fit_curve", ("uniform", "averaging"))
    U = resolve_knots(knots, size, degree, s, "s")
    if rational:
        P, weights, s, U, steps = fit_rational_curve(X, s, U, degree, w)
        curve = NURBSCurve(P, weights, U, degree)
        method = f"{method}+orthogonal({steps})" if steps else method
    else:
        curve = BSplineCurve(_learn_control_polygon(s, X, U, degree, w), U, degree)
    dist = np.linalg.norm(curve(s) - X, axis=1)
    curve.metadata = {
        "size": size, "degree": degree, "n_points": len(X), "parameterization": method,
        "rms_error": float(np.sqrt(np.mean(dist**2))), "mean_error": float(np.mean(dist)),
        "max_error": float(np.max(dist)),
    }
    return curve


def _curve_to_tolerance(X, size, degree, params, knots, weights, tolerance, norm, max_rounds, refine_positions):
    """:func:`fit_curve` with ``tolerance``: the refinement of :mod:`funcnets.surface.tolerance`."""
    if size is not None:
        size = check_int(size, "size", "fit_curve", minimum=degree + 1, limit=MAX_BASIS)
    s, method = _curve_parameters(X, params)
    w = check_weights(weights, (len(X),), "fit_curve", per="point")
    if isinstance(knots, str):
        check_choice(knots, "knots", "fit_curve (with a tolerance)", ("uniform",))
    P, U, meta = TO_TOLERANCE[0](X, s, method, degree, knots, w, tolerance=tolerance, norm=norm,
                                    max_rounds=max_rounds, size=size, refine_positions=refine_positions)
    return BSplineCurve(P, U, degree, meta)


def _curve_points(points):
    if isinstance(points, (str, bytes)) or hasattr(points, "__fspath__"):
        raise DataError(f"points must be an array, not the file name {str(points)!r}; read the "
                        "file first with funcnets.files.read_points(path).")
    try:
        X = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as err:
        raise DataError(f"points must be a numeric (n, d) array with rows of equal length; "
                        f"numpy could not read it ({err}).") from None
    if X.ndim == 1:
        X = X[:, None]
    if X.ndim != 2 or X.shape[0] < 2 or X.shape[1] == 0:
        raise DataError(f"points must be an (n, d) array of at least 2 points along the curve. "
                        f"Got shape {np.shape(points)} instead.")
    if not np.all(np.isfinite(X)):
        raise DataError(f"points contain {int(np.sum(~np.isfinite(X)))} non-finite values.")
    return X


def _curve_parameters(X, params):
    if isinstance(params, str):
        check_choice(params, "params", "fit_curve", GRID_METHODS)
        return grid_parameters(X[:, None, :], params)[0], params
    try:
        s = np.asarray(params, dtype=float)
    except (TypeError, ValueError) as err:
        raise DataError(f"params must be 'chord', 'uniform' or a numeric array ({err}).") from None
    if s.shape != (len(X),):
        raise DataError(f"params must have shape ({len(X)},), one parameter per point. "
                        f"Got shape {s.shape} instead.")
    bad = ~((s >= 0) & (s <= 1))
    if np.any(bad):
        raise DataError(f"{int(bad.sum())} of the parameters lie outside [0, 1] (or are not "
                        "finite). Rescale them, e.g. (u - u.min()) / (u.max() - u.min()).")
    drops = np.flatnonzero(np.diff(s) < 0)
    if drops.size:
        k = int(drops[0])
        raise DataError(
            f"params must be nondecreasing along the points (the points are ordered along the "
            f"curve): params[{k + 1}] = {s[k + 1]:.6g} < params[{k}] = {s[k]:.6g}. Sort the points "
            "by their parameter, or let params='chord' compute them."
        )
    return s, "given"


def _learn_control_polygon(s, X, U, degree, weights):
    """The engine path: ``models.parametric_curve`` -> ``fit`` with a B-spline family ``f``."""
    from .. import bases

    n_basis = len(U) - degree - 1
    family = bases.BSpline(n_basis, degree=degree, knots=np.asarray(U), domain=(0.0, 1.0))
    family.check_coverage(s)
    fitted = fit(curve_network(n_basis), {"s": s, "x": X}, bases={"f": family}, weights=weights)
    return np.asarray(fitted.coefficients("P"), dtype=float).reshape(n_basis, X.shape[1])


@lru_cache(maxsize=64)
def curve_network(n_basis):
    """The curve network ``x = sum_i P_i f_i(s)`` with ``n_basis`` members (cached)."""
    from .. import models

    return models.parametric_curve(n_basis - 1)


# ---------------------------------------------------------------------- curves as B-splines
def as_bspline(curve, name):
    """``(knots, degree, coefficients (n, d))`` of a B-spline curve, or None for a callable.

    ``curve`` is a :class:`BSplineCurve` or a ``scipy.interpolate.BSpline``
    (coefficients ``(n,)`` or ``(n, d)``); a B-spline must be clamped on [0, 1].
    ``name`` (e.g. ``"g_2"``) is used in the messages.
    """
    if isinstance(curve, NURBSCurve) and np.ptp(curve.weights) > 0:
        raise DataError(f"The curve {name} is rational (a NURBSCurve with unequal weights); prescribed "
                        "curves and Gordon surfaces take polynomial B-spline curves. Fit it with "
                        "rational=False, or pass it as a callable.")
    if isinstance(curve, BSplineCurve):
        return curve.knots, curve.degree, curve.control_points
    if not isinstance(curve, BSpline):
        return None
    k = int(curve.k)
    c = np.asarray(curve.c, dtype=float)
    n = len(curve.t) - k - 1
    c = c[:n].reshape(n, -1) if c.ndim <= 2 else None
    if c is None:
        raise DataError(f"The curve {name} has coefficients of shape {np.shape(curve.c)}; a curve "
                        "needs coefficients of shape (n,) or (n, d).")
    try:
        knots = check_knots(curve.t, n, k, "s")
    except FuncNetError as err:
        raise DataError(
            f"The B-spline curve {name} must be clamped on [0, 1] (its parameter is the "
            f"surface's): {err} Reparameterize it to [0, 1], or pass it as a callable."
        ) from None
    return knots, k, c


def common_space(spaces):
    """The smallest clamped spline space ``(knots, degree)`` that holds every space given.

    ``spaces`` is a list of ``(knots, degree)``.  The degree is the largest
    one; every interior breakpoint ``x`` of a space of degree ``p`` with
    multiplicity ``m`` needs multiplicity ``m + (degree - p)`` (a spline that
    is ``C^(p-m)`` at ``x`` stays so when its degree is raised).  Knots closer
    than :data:`KNOT_TOLERANCE` are one knot (the first value seen is kept).

    >>> knots, degree = common_space([([0, 0, 0.5, 1, 1], 1), ([0, 0, 0, 1, 1, 1], 2)])
    >>> knots.tolist(), degree
    ([0.0, 0.0, 0.0, 0.5, 0.5, 1.0, 1.0, 1.0], 2)
    """
    degree = max(int(p) for _, p in spaces)
    need = []
    for knots, p in spaces:
        need += [(x, m + degree - int(p)) for x, m in _breakpoints(knots, p)]
    merged = {}
    for x, m in sorted(need):
        key = _find(merged, x)
        key = x if key is None else key
        merged[key] = max(merged.get(key, 0), m)
    inner = [x for x in sorted(merged) for _ in range(merged[x])]
    return np.r_[np.zeros(degree + 1), inner, np.ones(degree + 1)], degree


def space_difference(knots, degree, space_knots, space_degree):
    """Why the spline space ``(knots, degree)`` is not inside ``(space_knots, space_degree)``.

    Returns None when it is (then :func:`embedding_matrix` moves its
    coefficients exactly), else a sentence naming the degree or the missing
    knots.

    >>> print(space_difference([0, 0, 0.3, 1, 1], 1, [0, 0, 0.5, 1, 1], 1))
    its knots are not a subset of the surface's knots: missing 0.3 (needs multiplicity 1, has 0) (knot insertion makes a curve on a subset of the knots exactly representable, no other)
    """
    if degree > space_degree:
        return (f"its degree {degree} is higher than the surface's degree {space_degree} (a spline "
                f"cannot lower its degree exactly)")
    have = dict(_breakpoints(space_knots, space_degree))
    missing = []
    for x, m in _breakpoints(knots, degree):
        need, key = m + space_degree - degree, _find(have, x)
        got = have[key] if key is not None else 0
        if got < need:
            missing.append(f"{x:.6g} (needs multiplicity {need}, has {got})")
    if not missing:
        return None
    raised = f" once raised to degree {space_degree}" if degree < space_degree else ""
    return (f"its knots{raised} are not a subset of the surface's knots: missing "
            f"{', '.join(missing[:4])}{', ...' if len(missing) > 4 else ''} (knot insertion makes a "
            "curve on a subset of the knots exactly representable, no other)")


def embedding_matrix(knots, degree, new_knots, new_degree):
    """The matrix ``R`` with ``c_new = R @ c`` for a spline moved into a larger space.

    Exact (to rounding) whenever :func:`space_difference` returns None: every
    piece of the old basis is a polynomial on the spans of the new knots, so
    least squares on ``new_degree + 1`` Gauss points per span reproduces it.
    Knot insertion and degree elevation are both special cases.

    >>> R = embedding_matrix([0, 0, 1, 1], 1, [0, 0, 0.5, 1, 1], 1)     # insert 0.5
    >>> R.round(12).tolist()
    [[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]]
    """
    knots, new_knots = np.asarray(knots, dtype=float), np.asarray(new_knots, dtype=float)
    if degree == new_degree and knots.shape == new_knots.shape and np.array_equal(knots, new_knots):
        return np.eye(len(knots) - degree - 1)
    x = _gauss_points(new_knots, new_degree)
    B_new = BSpline.design_matrix(x, new_knots, new_degree).toarray()
    B_old = BSpline.design_matrix(x, knots, degree).toarray()
    R = np.linalg.lstsq(B_new, B_old, rcond=None)[0]
    R[np.abs(R) < 1e-14] = 0.0
    residual = float(np.max(np.abs(B_new @ R - B_old), initial=0.0))
    if residual > EMBED_TOLERANCE:
        reason = space_difference(knots, degree, new_knots, new_degree) or "rounding"
        raise DataError(f"A spline of degree {degree} does not lie in the target space: {reason} "
                        f"(residual {residual:.1e}).")
    return R


def _breakpoints(knots, degree):
    """``[(x, multiplicity), ...]`` of the interior breakpoints of a clamped knot vector."""
    inner = np.asarray(knots, dtype=float)[int(degree) + 1: len(knots) - int(degree) - 1]
    out = []
    for x in np.sort(inner):
        if out and x - out[-1][0] <= KNOT_TOLERANCE:
            out[-1][1] += 1
        else:
            out.append([float(x), 1])
    return [(x, m) for x, m in out]


def _find(breakpoints, x):
    """The key of ``breakpoints`` (a dict by knot value) within KNOT_TOLERANCE of ``x``, or None."""
    close = [k for k in breakpoints if abs(k - x) <= KNOT_TOLERANCE]
    return close[0] if close else None


def _gauss_points(knots, degree):
    nodes, _ = np.polynomial.legendre.leggauss(degree + 1)
    edges = np.unique(knots)
    a, b = edges[:-1, None], edges[1:, None]
    return ((a + b) / 2 + (b - a) / 2 * nodes[None, :]).ravel()

