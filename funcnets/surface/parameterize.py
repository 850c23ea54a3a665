"""Parameters (s, t) in [0, 1] for points that come without them.

Grids (``(n_s, n_t, d)`` arrays) get one parameter per grid line:

``"uniform"``
    ``s_a = a / (n_s - 1)``: index-uniform.  Right when the grid is evenly
    spaced along the surface; the paper's 16 x 16 grids are of this kind.
``"chord"``
    Chord length (NURBS Book, Sec. 9.2.5): along every grid line the
    cumulative distance between neighbours, normalized to [0, 1], averaged over
    the lines.  Follows uneven spacing; lines of zero length are skipped.

Scattered points (``(n, d)`` arrays) get ``"plane"`` parameters: the points
are projected onto their best-fit plane (principal component analysis: the
normal is the direction of least variance), the in-plane axes are turned to
the sides of the smallest rectangle that encloses the projections (rotating
calipers over their convex hull; principal axes alone are arbitrary for
square-ish regions and can put the data on the diagonals of the parameter
square, leaving its corners empty), and the projections are scaled to the
unit square.  :func:`foot_points` then refines them against a fitted surface
(foot-point parameter correction, Hoschek 1988): each parameter pair moves to
the nearest point of the surface by Gauss-Newton steps, and the surface is
refitted.

The default for scattered x y z points (``params=None``) is chosen by
:func:`choose_scattered`: ``"plane"``, unless the points fold over their
best-fit plane and are a graph over x, y -- then ``"xy"``.  A projection
direction *folds* the points where the surface turns edge-on to it: more than
:data:`FOLD_FRACTION` of the local normals (principal components of each
point's :data:`NEIGHBOURS` nearest neighbours) lie within
:data:`EDGE_ON_DEGREES` of perpendicular to it.  A height field
``z = f(x, y)`` with steep slopes can have a best-fit plane tilted so far
from z that its projection folds (two sheets over one parameter pair): no
foot-point correction can undo that, and the fit goes wild.

Limits of the plane parameterization (stated once, also in docs/surface.md):
it needs a surface that is a *height field over its best-fit plane* -- every
line normal to that plane meets it at most once.  Open patches, saddles,
gentle domes and tilted or rotated height fields qualify, and so do
half-cylinders up to a half turn (where the projection compresses near the
rims and the foot-point correction recovers most of the accuracy).  Closed or
folded surfaces (full cylinders, spheres, overhangs) do not: project them
piecewise or supply parameters.  The data should also roughly fill a
rectangle in the plane: the corners of the unit square that hold no data make
knot cells without data, which the solver refuses.

Examples
--------
>>> import numpy as np
>>> from funcnets.surface.parameterize import grid_parameters
>>> x = np.array([0.0, 1.0, 3.0])                       # uneven spacing in s
>>> P = np.stack([*np.meshgrid(x, [0.0, 1.0], indexing="ij"), np.zeros((3, 2))], axis=-1)
>>> s, t = grid_parameters(P, "chord")
>>> s.tolist(), t.tolist()
([0.0, 0.3333333333333333, 1.0], [0.0, 1.0])
"""

import numpy as np

from .._validation import check_choice, check_int
from ..errors import DataError

__all__ = ["grid_parameters", "plane_parameters", "plane_axes", "Moments", "PlaneFrame", "foot_points",
           "choose_scattered", "local_normals", "GRID_METHODS", "COLLINEAR"]

GRID_METHODS = ("chord", "uniform")

#: A local normal within this many degrees of perpendicular to a projection direction is edge-on to it.
EDGE_ON_DEGREES = 10.0
#: A projection folds the points when more than this fraction of their local normals are edge-on to it.
FOLD_FRACTION = 0.01
#: Points whose spread across their principal line (a standard deviation) is at most this fraction of
#: their spread along it are collinear: no plane to project them on (rounding of the scatter matrix
#: leaves about 1e-8 on exactly collinear points).
COLLINEAR = 1e-6
#: Points in each neighbourhood whose principal components give a local normal.
NEIGHBOURS = 16
#: Local normals are estimated on at most this many points (an even stride through larger clouds).
NORMAL_SAMPLE = 20000


def grid_parameters(points, method="chord"):
    """Parameters ``(s (n_s,), t (n_t,))`` of an ``(n_s, n_t, d)`` grid of points."""
    check_choice(method, "params", "fit_surface", GRID_METHODS)
    n_s, n_t = points.shape[:2]
    if method == "uniform":
        return np.linspace(0.0, 1.0, n_s), np.linspace(0.0, 1.0, n_t)
    return _chord(points), _chord(points.transpose(1, 0, 2))


def _chord(points):
    """Averaged chord-length parameters along the first axis of a grid."""
    n = points.shape[0]
    steps = np.linalg.norm(np.diff(points, axis=0), axis=2)  # (n-1, lines)
    total = steps.sum(axis=0)
    ok = total > 0
    if not np.any(ok):
        return np.linspace(0.0, 1.0, n)
    cum = np.vstack([np.zeros(ok.sum()), np.cumsum(steps[:, ok], axis=0) / total[ok]])
    u = cum.mean(axis=1)
    u[0], u[-1] = 0.0, 1.0
    return u


def plane_parameters(points):
    """Parameters of scattered 2-D or 3-D points by projection onto their best-fit plane.

    Returns ``(s, t, frame)`` where ``frame`` is a dict with the plane's
    ``origin``, its two in-plane ``axes`` (rows) and ``normal``.  ``s`` runs
    along the direction of largest spread.  The plane is
    :func:`plane_axes` of the points' :class:`Moments` and the map
    :meth:`PlaneFrame.fitted` -- what the streamed fit computes from moments
    and hulls summed over chunks.
    """
    X = np.asarray(points, dtype=float)
    moments = Moments.of(X)
    axes, normal = plane_axes(moments)
    uv = (X - moments.mean) @ axes.T
    frame = PlaneFrame.fitted(moments.mean, axes, uv, moments.scatter)
    st = frame.of_projections(uv)
    return st[:, 0], st[:, 1], {"origin": moments.mean, "axes": frame.axes, "normal": normal}


class Moments:
    """Count, mean and scatter matrix of points; ``+`` merges (Chan et al.'s pairwise update).

    The best-fit plane's data: in memory of all the points at once, streamed
    of every chunk, added up.
    """

    def __init__(self, n, mean, scatter):
        self.n, self.mean, self.scatter = n, mean, scatter

    @classmethod
    def of(cls, X):
        mean = X.mean(axis=0)
        Y = X - mean
        return cls(len(X), mean, Y.T @ Y)

    def __add__(self, other):
        n = self.n + other.n
        delta = other.mean - self.mean
        mean = self.mean + delta * (other.n / n)
        scatter = self.scatter + other.scatter + np.outer(delta, delta) * (self.n * other.n / n)
        return Moments(n, mean, scatter)

    def spread(self):
        """``(d,)`` variances along the principal axes, largest first, and the axes (rows)."""
        evals, evecs = np.linalg.eigh(self.scatter)
        return np.maximum(evals[::-1], 0.0) / max(self.n, 1), evecs[:, ::-1].T

    def spans_plane(self):
        """Whether the points spread across their principal line by more than :data:`COLLINEAR` of their length.

        Relative to the cloud, at any scale; exactly collinear points (whose
        scatter matrix keeps rounding of about ``eps`` times its largest
        eigenvalue) are refused however the rounding falls.
        """
        var, _ = self.spread()
        return var.size >= 2 and var[0] > 0 and var[1] > COLLINEAR**2 * var[0]


def plane_axes(moments):
    """``(axes (2, d), normal or None)``: the best-fit plane of points with these :class:`Moments`.

    The in-plane axes are the principal axes of largest spread, with one sign
    convention (:func:`oriented_axes`); 2-D points are their own plane.
    Raises DataError for collinear or coincident points (:meth:`Moments.spans_plane`).
    """
    if moments.mean.shape[0] == 2:  # plane points: their own coordinates
        return np.eye(2), None
    if not moments.spans_plane():
        raise DataError(
            f"The {moments.n} points are collinear (or coincide): no plane to project them on, "
            f"so they cannot be parameterized as a surface. Give params=(s, t), or points "
            f"that span a surface.")
    _, axes = moments.spread()
    return oriented_axes(axes[:2]), axes[2]


class PlaneFrame:
    """Parameters ``clip(((X - origin) @ axes.T - lo) / span, 0, 1)``: the map of the plane parameterization.

    Made by :meth:`fitted` from the plane's origin and axes and the points'
    projections (or only the vertices of their convex hull, which the
    streamed fit gathers chunk by chunk); applied to points ``(n, d)`` it
    gives their ``(n, 2)`` parameters.
    """

    def __init__(self, origin, axes, lo, span, rotation=None):
        self.origin, self.axes, self.lo, self.span = origin, axes, lo, span
        self.rotation = np.eye(2) if rotation is None else rotation
        # the x-y frame projects by taking x and y: the same numbers as the product with the
        # identity's rows, without a matrix product of inner size d (slow for millions of points)
        self._plain = not np.any(origin) and np.array_equal(axes, np.eye(2, len(origin)))

    @classmethod
    def fitted(cls, origin, plane, uv, scatter):
        """The frame of the plane through ``origin`` along ``plane`` (rows), whose points project to ``uv``.

        Its axes are ``plane`` turned to the sides of the smallest rectangle
        enclosing ``uv`` (:func:`_enclosing_rectangle`), scaled to its sides;
        the side along which the points vary most (by their ``(d, d)``
        ``scatter`` matrix, :class:`Moments`) is the first.  ``uv`` may be
        only the vertices of the projections' convex hull: the frame is the same.
        """
        rotation = _enclosing_rectangle(uv, plane @ scatter @ plane.T)
        turned = uv @ rotation.T
        lo, hi = turned.min(axis=0), turned.max(axis=0)
        return cls(origin, rotation @ plane, lo, np.where(hi > lo, hi - lo, 1.0), rotation)

    @classmethod
    def xy(cls, lo, span):
        """The frame of ``params="xy"``: ``(s, t) = ((x, y) - lo) / span`` of ``(n, 3)`` points."""
        lo, span = np.asarray(lo, dtype=float), np.asarray(span, dtype=float)
        return cls(np.zeros(3), np.eye(2, 3), lo, span)

    def __call__(self, X):
        """The ``(n, 2)`` parameters of points ``X`` (n, d)."""
        uv = X[:, :2] if self._plain else (X - self.origin) @ self.axes.T
        return np.clip((uv - self.lo) / self.span, 0.0, 1.0)

    def of_projections(self, uv):
        """The parameters of points whose projections on the unturned plane axes are ``uv``."""
        return np.clip((uv @ self.rotation.T - self.lo) / self.span, 0.0, 1.0)


def thinned(X, limit=NORMAL_SAMPLE):
    """At most ``limit`` rows of ``X``: an even stride through it."""
    return X[:: -(-len(X) // limit)] if len(X) > limit else X


def local_normals(points, k=NEIGHBOURS, limit=NORMAL_SAMPLE):
    """Unit normals ``(m, 3)`` of the surface through ``(n, 3)`` points, at ``m <= limit`` of them.

    Each is the direction of least spread of a point's ``k`` nearest neighbours
    (principal components, as for the best-fit plane); its sign is arbitrary.
    Clouds above ``limit`` points are thinned by an even stride first.
    """
    from scipy.spatial import cKDTree

    X = thinned(np.asarray(points, dtype=float), limit)
    k = min(k, len(X))
    _, idx = cKDTree(X).query(X, k)
    hood = X[idx] - X[idx].mean(axis=1, keepdims=True)
    _, vectors = np.linalg.eigh(np.einsum("nki,nkj->nij", hood, hood))
    return vectors[:, :, 0]


def edge_on_fraction(normals, direction):
    """Fraction of ``normals`` within :data:`EDGE_ON_DEGREES` of perpendicular to ``direction``."""
    return float(np.mean(np.abs(normals @ direction) < np.sin(np.radians(EDGE_ON_DEGREES))))


def choose_scattered(points):
    """The parameterization of scattered points: ``(method, reason)``, method ``"plane"`` or ``"xy"``.

    ``"plane"`` unless the points fold over their best-fit plane (more than
    :data:`FOLD_FRACTION` of their local normals edge-on to it) and do not
    fold over x, y; then ``"xy"``.  Surfaces that fold both ways (half
    cylinders, closed surfaces) keep ``"plane"``.  ``reason`` says which rule
    decided, with the measured fractions.

    >>> rng = np.random.default_rng(0)
    >>> xy = rng.uniform(-1, 1, (3000, 2))
    >>> steep = np.c_[xy, np.sin(3 * xy[:, 0]) + 0.5 * xy[:, 1] ** 2]     # z = f(x, y), steep
    >>> choose_scattered(steep)[0], choose_scattered(steep @ [[0, 1, 0], [0, 0, 1], [1, 0, 0]])[0]
    ('xy', 'plane')
    """
    X = np.asarray(points, dtype=float)
    if X.ndim != 2 or X.shape[1] != 3 or len(X) < 4:
        return "plane", "plane: the points' own plane (fewer than 3 coordinates or 4 points)"
    moments = Moments.of(X)
    if not moments.spans_plane():  # no surface: plane_parameters says so
        return "plane", "plane: the points span no plane"
    normal = plane_axes(moments)[1]
    normals = local_normals(X)
    over_plane = edge_on_fraction(normals, normal)
    tilt = float(np.degrees(np.arccos(min(1.0, abs(normal[2])))))
    if over_plane <= FOLD_FRACTION:
        return "plane", (f"plane: the points are a graph over their best-fit plane ({over_plane:.1%} of "
                         f"the local normals edge-on to it)")
    over_xy = edge_on_fraction(normals, np.array([0.0, 0.0, 1.0]))
    flat = np.any(np.ptp(X[:, :2], axis=0) == 0)
    if over_xy <= FOLD_FRACTION and not flat:
        return "xy", (f"xy: the points fold over their best-fit plane, tilted {tilt:.0f} degrees from z "
                      f"({over_plane:.1%} of the local normals edge-on to it), and are a graph over "
                      f"x, y ({over_xy:.1%})")
    return "plane", (f"plane: the points fold over their best-fit plane ({over_plane:.1%} of the local "
                     f"normals edge-on to it) and over x, y ({over_xy:.1%}); give params=(s, t) for a "
                     "closed or folded surface")


def oriented_axes(axes):
    """Principal axes (rows) with one sign convention: each row's largest component positive.

    An eigenvector's sign is arbitrary (and the scatter matrices of the points
    summed in memory and over chunks differ in rounding); with one convention
    both parameterize the same points alike.
    """
    axes = np.array(axes, dtype=float)
    flip = axes[np.arange(len(axes)), np.argmax(np.abs(axes), axis=1)] < 0
    axes[flip] *= -1
    return axes


def hull_vertices(uv):
    """The vertices of the convex hull of 2-D points ``uv``, or None where they enclose no area."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return uv[ConvexHull(uv).vertices]
    except (QhullError, ValueError):
        return None


def _enclosing_rectangle(uv, scatter):
    """Rotation (2 x 2) taking ``uv`` to the axes of its minimum-area enclosing rectangle.

    The side along which the points vary most (by their ``(2, 2)`` in-plane
    ``scatter``) becomes the first axis (as with principal axes).  An optimal
    rectangle has a side on an edge of the convex hull, so only the hull's
    edge directions are tried.
    """
    hull = hull_vertices(uv)
    if hull is None:  # too few or degenerate points: keep the principal axes
        return np.eye(2)
    edges = np.roll(hull, -1, axis=0) - hull
    angles = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2))
    best, best_area = np.eye(2), np.inf
    for a in angles:
        R = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
        r = hull @ R.T
        extent = r.max(axis=0) - r.min(axis=0)
        if extent[0] * extent[1] < best_area * (1 - 1e-9):
            best_area, best = extent[0] * extent[1], R
    spread = np.einsum("ij,jk,ik->i", best, scatter, best)
    return best if spread[0] >= spread[1] else np.array([best[1], -best[0]])


def foot_points(surface, points, s, t, iterations=4):
    """Move ``(s, t)`` towards the nearest surface point of each data point.

    Gauss-Newton on ``|S(s, t) - x|^2`` with the step clipped to [0, 1]
    (vectorized over the points).  Returns the new ``(s, t)``.
    """
    iterations = check_int(iterations, "iterations", "foot_points", minimum=0)
    X = np.asarray(points, dtype=float)
    Ss, St = surface.derivative(1, 0), surface.derivative(0, 1)
    s, t = np.array(s, dtype=float), np.array(t, dtype=float)
    for _ in range(iterations):
        r = surface(s, t) - X
        a, b = Ss(s, t), St(s, t)
        g1, g2 = np.sum(r * a, axis=1), np.sum(r * b, axis=1)
        h11, h12, h22 = np.sum(a * a, axis=1), np.sum(a * b, axis=1), np.sum(b * b, axis=1)
        det = h11 * h22 - h12**2
        ok = det > 1e-14 * (h11 * h22 + 1e-300)
        safe = np.where(ok, det, 1.0)
        ds = np.where(ok, -(h22 * g1 - h12 * g2) / safe, 0.0)
        dt = np.where(ok, -(h11 * g2 - h12 * g1) / safe, 0.0)
        s, t = np.clip(s + ds, 0.0, 1.0), np.clip(t + dt, 0.0, 1.0)
    return s, t
