"""``fit_surface`` on points that do not fit in memory: memory-mapped, chunked or dask arrays.

The surface is learned by the fit of points in memory with another source:
:func:`~funcnets.surface.learner.fit_data` with one
:class:`~funcnets.surface.learner.SurfaceLearner` (the simplified network of
Fig. 2, its linear form and penalties built once), whose every solve --
the first fit and each foot-point round -- is one pass over the points that
sums the tensor block's normal equations chunk by chunk
(:func:`~funcnets.learn.tensor.tensor_normal_equations`), or block by block on
a Dask cluster (:class:`~funcnets.learn.sources.DaskSource`).  The points are
checked once, in the first pass (the scan); memory holds one chunk of points
and the ``M N x M N`` banded normal matrix.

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
    current surface.  The plane and the map are the in-memory fit's
    (:func:`~funcnets.surface.parameterize.plane_axes` of the points'
    :class:`~funcnets.surface.parameterize.Moments`, summed over chunks;
    :class:`~funcnets.surface.parameterize.PlaneFrame`): both give the same
    parameters and the same control net to rounding.
``(s, t)``
    Arrays of the same kind as the points (memory-mapped arrays, dask arrays,
    or functions returning iterables of chunks aligned with the points').

Not streamed: grids, ``knots="averaging"`` (it sorts every parameter) and
model selection.  A fit to a tolerance reads the points once a refinement
round (:mod:`funcnets.surface.tolerance_streamed`).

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

import contextlib
import functools
import os
import tempfile
from dataclasses import dataclass, replace

import numpy as np

from .._progress import progress
from .._validation import check_int
from ..errors import DataError, ParameterError
from ..learn.chunked import (CHUNK_ROWS, WEIGHTS, ArraySource, ChunkSource, IterableSource, Range, Sums,
                             is_dask)
from ..learn.sources import DaskSource  # (imports dask only when a dask array is fitted)
from ..learn.sources.protocol import chunk_weights
from ..learn.tensor._block import mean_sums
from .fit_check import Box, check_fit
from .learner import fit_data, fit_in_memory
from .parameterize import (Moments, PlaneFrame, choose_scattered, foot_points, hull_vertices, plane_axes,
                           thinned)
from .problem import (check_finite, check_pair, check_roughness, check_shape, check_smoothing,
                      check_unit_interval, knot_specs, xy_frame)

__all__ = ["fit_surface_streamed", "is_streamed_points", "point_chunks", "StreamedPoints", "streamed_points",
           "check_streamed_fit"]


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
    # the options first, before a pass over the data (fit_data checks them alike)
    smoothing, roughness = check_smoothing(smoothing), check_roughness(roughness)
    check_shape(size, degree)
    rounds = check_int(iterations, "iterations", "fit_surface", minimum=0)
    _refuse_averaging(knots)
    data, scan, source = streamed_points(points, params, weights, chunk_rows, client)
    foot_point = data.method == "plane" and rounds > 0
    with _Parameters(source, data.source, scan["n"]) if foot_point else contextlib.nullcontext() as stored:
        if stored is not None:
            data = replace(data, source=stored.source, stored=stored)
        surf, _ = fit_data(data, size, degree, knots, rounds, smoothing, curves, roughness)
    check_streamed_fit(surf, scan)
    return surf


def streamed_points(points, params, weights=None, chunk_rows=None, client=None):
    """``(StreamedPoints, scan, source)``: the points as a chunk source, checked by one pass (the scan),
    at their first parameters (``params`` None, "xy", "plane" or a pair; see the module docstring).

    ``scan`` holds the sums of that pass (``"n"``, ``"moments"``, ``"box"``,
    ``"weight_sum"`` ...); :func:`check_streamed_fit` checks a fit against them.
    """
    source = _source(points, params, weights, chunk_rows, client)
    scan = source.reduce(_scan, desc="points: scan")  # the one check of the points
    return _streamed_points(source, params, scan), scan, source


def check_streamed_fit(surf, scan):
    """:func:`~funcnets.surface.fit_check.check_fit` of a surface fitted to the scanned points."""
    moments = scan["moments"]
    check_fit(surf, scan["box"], float(np.sqrt(np.trace(moments.scatter) / moments.n)))


@dataclass
class StreamedPoints:
    """Points read chunk by chunk, with their parameters: the :class:`~funcnets.surface.problem.SurfaceData`
    of a chunk source.

    ``source`` yields chunks ``{"X", "s", "t"}`` (and weights) at the current
    parameters; ``mean`` is the points' (weighted) mean, from the scan, which
    a penalized solve takes out.  :func:`~funcnets.surface.learner.fit_data`
    fits it as it fits points in memory: :meth:`foot_pointed` moves the
    parameters one foot-point round (a pass); the learner measures the final
    surface against the points (:meth:`~funcnets.surface.learner.SurfaceLearner.errors`, a pass).
    """

    source: object
    n_points: int
    dim: int
    mean: np.ndarray
    method: str
    frame: tuple = None
    reason: str = None
    stored: object = None  # the _Parameters the foot-point rounds write to

    layout = "scattered"
    s = t = None  # not held: knots placed by the parameters ("averaging") are not streamed

    def foot_pointed(self, surface):
        """These points with every parameter moved to its foot point on ``surface``."""
        self.stored.advance(functools.partial(_foot_step, surface))
        return replace(self, source=self.stored.source)


def _needs_memory(points, params, knots):
    """A memory-mapped input that only the in-memory fit handles (a grid, averaging knots)."""
    return points.ndim == 3 or _averaging(knots) or (isinstance(params, str) and params not in ("xy", "plane"))


def _averaging(knots):
    return any(isinstance(spec, str) and spec == "averaging" for spec in knot_specs(knots))


def _loaded(value):
    if isinstance(value, (tuple, list)):
        return type(value)(_loaded(v) for v in value)
    return np.asarray(value) if isinstance(value, np.memmap) else value


def _refuse_averaging(knots):
    if _averaging(knots):
        raise ParameterError(
            "The 'knots' parameter of fit_surface must be 'uniform' or knot arrays for streamed "
            "points ('averaging' sorts every parameter value). Got 'averaging' instead.")


def _keep(source):
    """Dask sources keep each stage's parameters in the workers' memory; local ones recompute."""
    return {"persist": True} if isinstance(source, DaskSource) else {}


# ----------------------------------------------------------------------- sources
def _source(points, params, weights, chunk_rows, client):
    columns = {"X": points}
    if isinstance(params, (tuple, list)):
        columns.update(zip("st", check_pair(params)))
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
    out["moments"], out["box"] = Moments.of(X), Box.of(X)
    if WEIGHTS in chunk:
        out["weights"] = chunk_weights(chunk, len(X), "fit_surface", "point")
    # the sums of the (weighted) mean, as fn.fit's streamed scan and the in-memory solve's centring sum them
    out["weighted_sum"], out["weight_sum"] = mean_sums(X, chunk.get(WEIGHTS))
    return out


def _streamed_points(source, params, scan):
    """The scanned points as :class:`StreamedPoints` at their first parameters (the scan checked)."""
    check_finite(scan["nonfinite"])
    if len(scan["d"]) != 1:
        raise DataError(f"Every chunk of points must have the same number of coordinates. Got "
                        f"chunks with {sorted(scan['d'])}.")
    if "weights" in scan:
        scan["weights"].check("fit_surface", "point")
    d, n, moments = next(iter(scan["d"])), scan["n"], scan["moments"]
    mean = scan["weighted_sum"] / scan["weight_sum"]  # (the weights' check refuses an all-zero sum)
    method, frame, reason = _method(params, scan, d)
    if method == "given":
        step = _given
    elif method == "xy":
        step = _Affine(frame)
        frame = ([float(v) for v in frame.lo], [float(v) for v in frame.span])
    else:
        step = _plane_frame(source, moments)
    return StreamedPoints(source.mapped(step, **_keep(source)), n, d, mean, method, frame, reason)


def _method(params, scan, d):
    """``(method, PlaneFrame of "xy" or None, reason)``, the parameters checked as in memory."""
    if isinstance(params, (tuple, list)):
        for name in ("s", "t"):
            check_unit_interval(name, scan[f"outside_{name}"])
        return "given", None, None
    if d == 1:
        raise DataError("Scattered heights (d = 1) need params=(s, t).")
    reason = None
    if params is None:
        params, reason = choose_scattered(scan["sample"].points)
    if params == "xy":
        x, y = scan["x"], scan["y"]
        return "xy", xy_frame((scan["n"], d), [x.lo, y.lo], [x.hi, y.hi]), reason
    return "plane", None, reason


# -------------------------------------------------------------------- parameters
def _given(chunk):
    return {**chunk, "s": chunk["s"].ravel(), "t": chunk["t"].ravel()}


class _Affine:
    """Each chunk's parameters by a :class:`~funcnets.surface.parameterize.PlaneFrame`."""

    def __init__(self, frame):
        self.frame = frame

    def __call__(self, chunk):
        st = self.frame(chunk["X"])
        return {**chunk, "s": st[:, 0], "t": st[:, 1]}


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
        hull = hull_vertices(uv)
        self.uv = uv if hull is None else hull

    def __add__(self, other):
        return _Hull(np.vstack([self.uv, other.uv]))


def _plane_frame(source, moments):
    """The ``_Affine`` map of the plane parameterization: the in-memory fit's
    :class:`~funcnets.surface.parameterize.PlaneFrame`, from the summed moments
    and the hull of the chunks' projections."""
    axes, _ = plane_axes(moments)
    hull = source.reduce(functools.partial(_hull_of, moments.mean, axes), desc="points: plane")
    return _Affine(PlaneFrame.fitted(moments.mean, axes, hull.uv, moments.scatter))


def _hull_of(origin, axes, chunk):
    """The hull of a chunk's projections onto the plane through ``origin`` along ``axes``."""
    return _Hull((chunk["X"] - origin) @ axes.T)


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


def _foot_step(surface, chunk):
    """One round of foot-point correction of a chunk's parameters against ``surface``."""
    s, t = foot_points(surface, chunk["X"], chunk["s"], chunk["t"])
    return {**chunk, "s": s, "t": t}
