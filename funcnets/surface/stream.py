"""``fit_surface`` on points that do not fit in memory: memory-mapped, chunked or dask arrays.

The surface is learned through the same engine path as in memory (the
simplified network of Fig. 2 and :func:`funcnets.fit`), with the tensor
block's normal equations accumulated chunk by chunk
(:mod:`funcnets.learn.chunked`) -- or block by block on a Dask cluster
(:mod:`funcnets.learn.distributed`).  Memory holds one chunk of points and
the ``M N x M N`` banded normal matrix.

Points (``(n, d)`` scattered, or ``(n,)`` heights with given parameters):

* a memory-mapped array, ``np.load("cloud.npy", mmap_mode="r")`` -- or any
  numpy array (read ``chunk_rows`` rows at a time);
* a function returning a fresh iterable of ``(n_i, d)`` arrays (each pass
  over the data calls it once), or a list of such arrays given as
  ``chunks=``-style :func:`point_chunks`;
* a dask array (blocks along the first axis).

Parameters (``params=``):

``"xy"``
    x and y scaled to [0, 1] by their ranges (a height field ``z = f(x, y)``;
    the errors are vertical).  One pass finds the ranges.
``None`` (the default)
    As in memory: ``"plane"``, or ``"xy"`` where the points fold over their
    best-fit plane and not over x, y (:func:`~funcnets.surface.parameterize.choose_scattered`,
    applied to an even stride of at most 20000 points collected in the first pass).
``"plane"``
    As in memory: projection onto the best-fit plane (the plane from the
    mean and scatter matrix summed over chunks), axes turned to the smallest
    enclosing rectangle (of the union of the chunks' convex hulls, which is
    the hull of all points), then ``iterations`` rounds of foot-point
    correction, each chunk's parameters moved to the nearest points of the
    current surface.  The map is the in-memory fit's
    (:class:`~funcnets.surface.parameterize.PlaneFrame`), its axes the
    eigenvectors of the scatter matrix (the in-memory fit's right singular
    vectors of the points) with one sign convention
    (:func:`~funcnets.surface.parameterize.oriented_axes`): both give the same
    parameters and the same control net to rounding.
``(s, t)``
    Arrays of the same kind as the points (memory-mapped arrays, dask arrays,
    or functions returning iterables of chunks aligned with the points').

Not streamed: grids, ``knots="averaging"`` (it sorts every parameter) and
model selection.

Examples
--------
>>> import os, tempfile
>>> import numpy as np
>>> import funcnets as fn
>>> rng = np.random.default_rng(0)
>>> xy = rng.random((20000, 2))
>>> cloud = np.c_[xy, np.sin(3 * xy[:, 0]) * xy[:, 1]]
>>> path = os.path.join(tempfile.mkdtemp(), "cloud.npy")
>>> np.save(path, cloud)
>>> points = np.load(path, mmap_mode="r")                 # nothing read yet
>>> surf = fit_surface_streamed(points, params="xy", size=(8, 8), chunk_rows=5000)
>>> surf.metadata["parameterization"], surf.metadata["n_points"]
('xy', 20000)
>>> bool(surf.metadata["rms_error"] < 1e-3)
True
"""

import os
import tempfile
import types

import numpy as np

from .._progress import progress
from .._validation import WeightTally, check_int
from ..errors import DataError, ParameterError
from ..learn.chunked import (WEIGHTS, ArraySource, ChunkSource, IterableSource, Range, Sums,
                             fit_streamed, is_dask)
from ..learn.distributed import DaskSource  # (imports dask only when a dask array is fitted)
from .bspline_surface import BSplineSurface
from .fit_check import Box, check_fit
from .knots import resolve_knots
from .learner import fit_in_memory, learner_meta, spline_family, surface_network
from .problem import (check_enough, check_roughness, check_shape, check_smoothing, curve_constraints,
                      knot_specs)
from .parameterize import PlaneFrame, choose_scattered, foot_points, oriented_axes, thinned
from ..learn.chunked import CHUNK_ROWS

__all__ = ["fit_surface_streamed", "is_streamed_points", "point_chunks"]


def is_streamed_points(points):
    """True for memory-mapped or dask arrays, chunk functions and chunk sources.

    >>> import numpy as np
    >>> is_streamed_points(np.zeros((4, 3))), is_streamed_points(lambda: [np.zeros((4, 3))])
    (False, True)
    """
    return (isinstance(points, (np.memmap, ChunkSource)) or is_dask(points)
            or (callable(points) and not isinstance(points, np.ndarray)))


def point_chunks(arrays, chunk_rows=None):
    """A function returning, on every call, row chunks of a list of ``(n_i, d)`` arrays.

    Each array (a memory-mapped ``.npy`` file, say) is read ``chunk_rows``
    rows at a time.

    >>> import numpy as np
    >>> chunks = point_chunks([np.zeros((5, 3)), np.ones((2, 3))], chunk_rows=3)
    >>> [c.shape for c in chunks()]
    [(3, 3), (2, 3), (2, 3)]
    """
    arrays, step = list(arrays), int(chunk_rows or CHUNK_ROWS)

    def chunks():
        for arr in arrays:
            for lo in range(0, len(arr), step):
                yield arr[lo:lo + step]

    return chunks


def fit_surface_streamed(points, params=None, size=None, degree=3, knots="uniform", weights=None,
                         *, smoothing=None, roughness="auto", curves=None, iterations=4,
                         chunk_rows=None, client=None):
    """:func:`funcnets.surface.fit_surface` on streamed points (same arguments, same surface).

    Parameters
    ----------
    points : memory-mapped array, dask array, function or ChunkSource
        See the module docstring.
    params : None, "xy", "plane", or (s, t) of the same kind as ``points``
    size, degree, knots, smoothing, roughness, curves, iterations
        As for :func:`~funcnets.surface.fit_surface` (``knots`` "uniform" or arrays).
    weights : array of the same kind as ``points``, optional
    chunk_rows : int, optional
        Rows per chunk (array input) or per dask block (rechunked).
    client : dask.distributed.Client, optional
        The cluster for dask input (default: the current scheduler).

    Returns
    -------
    BSplineSurface
    """
    if isinstance(points, np.memmap) and _needs_memory(points, params, knots):
        return fit_in_memory(np.asarray(points), _loaded(params), size, degree, knots, _loaded(weights),
                             smoothing=smoothing, roughness=roughness, curves=curves,
                             iterations=iterations)
    extra = {k: v for k, v in (("smoothing", smoothing), ("curves", curves)) if v is not None}
    if smoothing is not None:
        extra["roughness"] = check_roughness(roughness)
    (M, N), (p, q) = check_shape(size, degree)
    U, V = (_streamed_knots(spec, n, deg, d) for spec, n, deg, d in
            zip(knot_specs(knots), (M, N), (p, q), "st"))
    source = _source(points, params, weights, chunk_rows, client)
    scan = source.reduce(_scan, desc="points: scan")
    method = _method(params, scan)
    if not extra:
        check_enough(types.SimpleNamespace(layout="scattered", n_points=scan["n"]), M, N)
    learner = _Learner(U, V, (p, q), **extra)
    parameterized = source.mapped(_parameterizer(source, method, scan), **_keep(source))
    if method != "plane" or not iterations:
        surf = learner(parameterized)
    else:
        with _Parameters(source, parameterized, scan["n"]) as current:
            surf = learner(current.source)
            for _ in range(check_int(iterations, "iterations", "fit_surface", minimum=0)):
                current.advance(_FootStep(surf))
                surf = learner(current.source)
        method = f"plane+foot-point({iterations})"
    surf = _packed(surf, scan["n"], method, scan if method == "xy" else None, scan.get("reason"))
    moments = scan["moments"]
    check_fit(surf, scan["box"], float(np.sqrt(np.trace(moments.scatter) / moments.n)))
    return surf


def _packed(surf, n, method, xy, reason=None):
    """The surface with the metadata the in-memory fit gives it (errors from the learner)."""
    known = surf.metadata
    meta = {"size": list(surf.size), "degree": list(surf.degree), "n_points": int(n),
            "layout": "scattered", "parameterization": method,
            "rms_error": float(known["distance_rms"]), "mean_error": float(known["distance_mean"]),
            "max_error": float(known["distance_max"])}
    meta.update({k: v for k, v in known.items() if not k.startswith("distance_")})
    if reason is not None:
        meta["parameterization_reason"] = reason
    if xy is not None:
        meta["xy_frame"] = {"origin": [xy["x"].lo, xy["y"].lo],
                            "span": [xy["x"].hi - xy["x"].lo, xy["y"].hi - xy["y"].lo]}
    return BSplineSurface(surf.control_points, surf.knots, surf.degree, meta)


def _needs_memory(points, params, knots):
    """A memory-mapped input that only the in-memory fit handles (a grid, averaging knots)."""
    averaging = any(isinstance(k, str) and k == "averaging" for k in knot_specs(knots))
    return points.ndim == 3 or averaging or (isinstance(params, str) and params not in ("xy", "plane"))


def _loaded(value):
    if isinstance(value, (tuple, list)):
        return type(value)(_loaded(v) for v in value)
    return np.asarray(value) if isinstance(value, np.memmap) else value


def _streamed_knots(spec, n_basis, degree, direction):
    if isinstance(spec, str) and spec == "averaging":
        raise ParameterError(
            "The 'knots' parameter of fit_surface must be 'uniform' or knot arrays for streamed "
            "points ('averaging' sorts every parameter value). Got 'averaging' instead.")
    return resolve_knots(spec, n_basis, degree, None, direction)


def _keep(source):
    """Dask sources keep each stage's parameters in the workers' memory; local ones recompute."""
    return {"persist": True} if isinstance(source, DaskSource) else {}


# ----------------------------------------------------------------------- sources
def _source(points, params, weights, chunk_rows, client):
    columns = {"X": points}
    if isinstance(params, (tuple, list)):
        if len(params) != 2:
            raise ParameterError(
                "The 'params' parameter of fit_surface must be a pair (s, t) of arrays or a method "
                f"name. Got {len(params)} entries instead.")
        columns.update(s=params[0], t=params[1])
    elif params not in (None, "xy", "plane"):
        raise ParameterError(
            "The 'params' parameter of fit_surface must be 'xy', 'plane' or a pair of arrays for "
            f"streamed points. Got {params!r} instead.")
    if is_dask(points):
        return DaskSource(columns, weights, chunk_rows, client)
    if isinstance(points, ChunkSource):
        return points
    if callable(points):
        factories = {k: v for k, v in columns.items()}
        if weights is not None:
            factories[WEIGHTS] = weights
        return IterableSource(lambda: _zipped(factories))
    return ArraySource(columns, weights, chunk_rows)


def _zipped(factories):
    iterators = {}
    for name, value in factories.items():
        if not callable(value):
            raise DataError(f"With points given as a function of chunks, '{name}' must be one too "
                            f"(chunks aligned with the points'). Got {type(value).__name__} instead.")
        iterators[name] = iter(value())
    for chunk in iterators["X"]:
        out = {"X": chunk}
        for name, it in iterators.items():
            if name != "X":
                out[name] = next(it)
        yield out


def _scan(chunk):
    X = chunk["X"]
    X = X[:, None] if X.ndim == 1 else X
    if X.ndim != 2 or X.shape[1] not in (1, 2, 3):
        raise DataError(
            "Streamed points must be (n, d) scattered points or (n,) heights with params, with d "
            f"in 1, 2, 3. Got a chunk of shape {chunk['X'].shape}.")
    out = Sums(n=len(X), nonfinite=int(np.sum(~np.isfinite(X))), d=Sums({X.shape[1]: 1}))
    if "s" in chunk:
        for name in ("s", "t"):
            p = chunk[name].ravel()
            if len(p) != len(X):
                raise DataError(f"params must have one value per point: a chunk of {len(X)} points "
                                f"has {len(p)} '{name}' parameters.")
            out[f"outside_{name}"] = int(np.sum(~((p >= 0) & (p <= 1))))
    elif X.shape[1] >= 2:
        out["x"], out["y"] = Range.of(X[:, 0]), Range.of(X[:, 1])
        out["sample"] = _Sample(X)
    out["moments"], out["box"] = _Moments.of(X), Box.of(X)
    if WEIGHTS in chunk:
        w = chunk[WEIGHTS]
        if w.shape != (len(X),):
            raise DataError(f"The 'weights' parameter of fit_surface must be one number per point: a "
                            f"chunk of {len(X)} points got weights of shape {w.shape}.")
        out["weights"] = WeightTally.of(w)
    return out


def _method(params, scan):
    if scan["nonfinite"]:
        raise DataError(f"points contain {scan['nonfinite']} non-finite values.")
    if len(scan["d"]) != 1:
        raise DataError(f"Every chunk of points must have the same number of coordinates. Got "
                        f"chunks with {sorted(scan['d'])}.")
    if "weights" in scan:
        scan["weights"].check("fit_surface", "point")
    d = next(iter(scan["d"]))
    if isinstance(params, (tuple, list)):
        for name in ("s", "t"):
            if scan[f"outside_{name}"]:
                raise DataError(
                    f"{scan[f'outside_{name}']} of the '{name}' parameters lie outside [0, 1]. "
                    "Rescale them, e.g. (x - x.min()) / (x.max() - x.min()).")
        return "given"
    if d == 1:
        raise DataError("Scattered heights (d = 1) need params=(s, t).")
    if params is None:
        params, scan["reason"] = choose_scattered(scan["sample"].points)
    if params == "xy":
        if d != 3:
            raise DataError("params='xy' needs scattered x y z points, shape (n, 3): it treats z as "
                            f"a height over (x, y). Got shape ({scan['n']}, {d}).")
        if not (scan["x"].hi > scan["x"].lo and scan["y"].hi > scan["y"].lo):
            raise DataError("params='xy' needs points that vary in both x and y.")
        return "xy"
    return "plane"


# -------------------------------------------------------------------- parameters
def _parameterizer(source, method, scan):
    if method == "given":
        return _given
    if method == "xy":
        x, y = scan["x"], scan["y"]
        return _Affine(PlaneFrame(np.zeros(3), np.eye(2, 3), np.array([x.lo, y.lo]),
                                  np.array([x.hi - x.lo, y.hi - y.lo])))
    return _plane_frame(source, scan["moments"])


def _given(chunk):
    return {**chunk, "s": chunk["s"].ravel(), "t": chunk["t"].ravel()}


class _Affine:
    """Each chunk's parameters by a :class:`~funcnets.surface.parameterize.PlaneFrame`."""

    def __init__(self, frame):
        self.frame = frame

    def __call__(self, chunk):
        st = self.frame(chunk["X"])
        return {**chunk, "s": st[:, 0], "t": st[:, 1]}


class _Moments:
    """Count, mean and scatter matrix of points; ``+`` merges (Chan et al.'s pairwise update)."""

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
        return _Moments(n, mean, scatter)


class _Sample:
    """An even stride through the points, at most ``NORMAL_SAMPLE`` of them; ``+`` pools and thins.

    The sample on which the default parameterization is chosen (:func:`choose_scattered`)."""

    def __init__(self, X):
        self.points = np.asarray(thinned(X), dtype=float)

    def __add__(self, other):
        return _Sample(np.vstack([self.points, other.points]))


class _Hull:
    """The convex-hull vertices of the points seen; ``+`` keeps the hull of the union."""

    def __init__(self, uv):
        self.uv = _hull_vertices(uv)

    def __add__(self, other):
        return _Hull(np.vstack([self.uv, other.uv]))


def _hull_vertices(uv):
    from scipy.spatial import ConvexHull, QhullError

    try:
        return uv[ConvexHull(uv).vertices]
    except (QhullError, ValueError):
        return uv


def _plane_frame(source, moments):
    """The ``_Affine`` map of the plane parameterization: the in-memory fit's
    :class:`~funcnets.surface.parameterize.PlaneFrame`, from the summed moments
    and the hull of the chunks' projections."""
    axes = np.eye(2) if moments.mean.shape[0] == 2 else _scatter_axes(moments)
    hull = source.reduce(_HullOf(moments.mean, axes), desc="points: plane")
    return _Affine(PlaneFrame.fitted(moments.mean, axes, hull.uv))


def _scatter_axes(moments):
    """The in-plane axes (rows, :func:`~funcnets.surface.parameterize.oriented_axes`) of the scatter matrix.

    The eigenvectors of ``sum (x - mean)(x - mean)^T``: the right singular
    vectors of the centred points that the in-memory fit computes.
    """
    evals, evecs = np.linalg.eigh(moments.scatter)
    sv = np.sqrt(np.maximum(evals[::-1], 0.0))
    if sv[1] <= 1e-9 * max(sv[0], np.finfo(float).tiny):
        raise DataError(
            f"The {moments.n} points are collinear (or coincide): no plane to project them on, "
            f"so they cannot be parameterized as a surface. Give params=(s, t), or points "
            f"that span a surface.")
    return oriented_axes(evecs[:, ::-1][:, :2].T)


class _HullOf:
    """The hull of a chunk's projections onto the plane through ``origin`` along ``axes``."""

    def __init__(self, origin, axes):
        self.origin, self.axes = origin, axes

    def __call__(self, chunk):
        X = chunk["X"]
        uv = (X - self.origin) @ self.axes.T
        return _Hull(uv)


class _Parameters:
    """Where the parameters of the foot-point rounds live between passes.

    On a Dask cluster, in the workers' memory (each round's blocks persisted);
    locally, in two temporary memory-mapped files of ``n`` floats (disk, not
    memory), rewritten chunk by chunk by every round.
    """

    def __init__(self, points, parameterized, n):
        self.points, self.n, self.folder = points, n, None
        self.source = parameterized

    def __enter__(self):
        if not isinstance(self.points, DaskSource):
            self.folder = tempfile.TemporaryDirectory(prefix="funcnets-params-")
            self.s, self.t = (np.lib.format.open_memmap(os.path.join(self.folder.name, f"{k}.npy"),
                                                        mode="w+", shape=(self.n,)) for k in "st")
            self._store(self.source, "points: parameters")
            self.source = _StoredParameters(self.points, self.s, self.t)
        return self

    def advance(self, step):
        """Apply ``step`` (chunk -> chunk with new s, t) to every chunk's parameters."""
        if self.folder is None:
            self.source = self.source.mapped(step, persist=True)
            return
        self._store(self.source.mapped(step), "points: foot points")

    def _store(self, source, desc):
        lo = 0
        for chunk in progress(source.chunks(), total=source.n_chunks, desc=desc):
            hi = lo + len(chunk["s"])
            self.s[lo:hi], self.t[lo:hi] = chunk["s"], chunk["t"]
            lo = hi

    def __exit__(self, *exc):
        if self.folder is not None:
            del self.s, self.t, self.source
            self.folder.cleanup()


class _StoredParameters(ChunkSource):
    """The points' chunks with their parameters read from the memory-mapped files."""

    def __init__(self, points, s, t):
        self.points, self.s, self.t = points, s, t
        self.n_chunks = points.n_chunks

    def chunks(self):
        lo = 0
        for chunk in self.points.chunks():
            hi = lo + len(chunk["X"])
            yield {**chunk, "s": np.array(self.s[lo:hi]), "t": np.array(self.t[lo:hi])}
            lo = hi


class _FootStep:
    """One round of foot-point correction of every chunk's parameters against ``surface``."""

    def __init__(self, surface):
        self.surface = surface

    def __call__(self, chunk):
        s, t = foot_points(self.surface, chunk["X"], chunk["s"], chunk["t"])
        return {**chunk, "s": s, "t": t}


# ------------------------------------------------------------------------ solve
class _Learner:
    """One streamed engine fit per call: the surface for a source's current parameters.

    ``smoothing`` and ``curves`` go to the learner as in memory (a penalty on
    the tensor block, curve constraints on its coefficients).
    """

    def __init__(self, U, V, degree, smoothing=None, curves=None, roughness="auto"):
        self.U, self.V, self.degree, self.roughness = U, V, degree, roughness
        self.M, self.N = len(U) - degree[0] - 1, len(V) - degree[1] - 1
        self.family = spline_family(U, V, degree)  # the in-memory fit's bases (one cache)
        self.smoothing = None if smoothing is None else check_smoothing(smoothing)
        self.held = None if curves is None else curve_constraints(curves, U, V, degree)

    def __call__(self, source):
        fitted = fit_streamed(surface_network(self.M, self.N), source.mapped(_engine_chunk),
                              self.family, penalty=self.smoothing, constraints=self.held,
                              roughness=self.roughness)
        meta = learner_meta(fitted.training_errors.get("P", {}), fitted.diagnostics, self.smoothing,
                            self.held, self.roughness)
        P = np.asarray(fitted.coefficients("P"), dtype=float).reshape(self.M, self.N, -1)
        return BSplineSurface(P, (self.U, self.V), self.degree, meta)


def _engine_chunk(chunk):
    X = chunk["X"]
    out = {"s": chunk["s"], "t": chunk["t"], "P": X[:, None] if X.ndim == 1 else X}
    if WEIGHTS in chunk:
        out[WEIGHTS] = chunk[WEIGHTS]
    return out
