"""``funcnets fit-surface``: a B-spline surface from a file of points.

Reads x y z points (CSV/TXT with an optional header, ``.xyz``, ``.npy``, and
with the ``ply``, ``las`` and ``gis`` extras ``.ply``, ``.las``, ``.laz`` and
GeoTIFF DEMs ``.tif``: heights over map coordinates, fitted with ``--params xy``),
parameterizes them on their best-fit plane with foot-point correction, or
by x and y where that plane folds a height field
(:mod:`funcnets.surface.parameterize`), fits a fixed size (``--size MxN``)
or chooses it by 5-fold cross-validation (``--select 4:12``), prints the
errors (and the selection table) and writes the requested files.

``.npy`` input is memory-mapped and fitted chunk by chunk
(:mod:`funcnets.surface.stream`): memory holds one chunk and the normal
equations, whatever the file size.  A folder or glob of ``.npy`` files is
one cloud in chunks; ``--workers N`` fits it on a local Dask cluster and
``--scheduler ADDRESS`` on a running one (:mod:`funcnets.learn.distributed`).
"""

import contextlib
import functools
import os
import re

import numpy as np

from ..errors import ParameterError
from . import check_writable, derived_path, gcv_or_weight
from ..files import point_files, read_points
from ..surface import fit_surface, select_surface
from ..files import open_points
from ..surface.cad_occt import CAD_FORMATS, write_cad
from ..surface.geotiff import RASTER_SUFFIXES

#: Rows per Dask block of a single .npy file fitted on a cluster.
_CLUSTER_CHUNK = 1 << 20


def _size(text):
    match = re.fullmatch(r"\s*(\d+)\s*[xX,]\s*(\d+)\s*", text)
    if not match:
        raise ParameterError(f"The '--size' option of fit-surface must read MxN, e.g. 8x6. Got {text!r} instead.")
    return int(match.group(1)), int(match.group(2))


def _range(text):
    match = re.fullmatch(r"\s*(\d+)\s*:\s*(\d+)\s*", text)
    if not match or int(match.group(1)) > int(match.group(2)):
        raise ParameterError(
            f"The '--select' option of fit-surface must read LO:HI with LO <= HI, e.g. 4:12. Got {text!r} instead."
        )
    return range(int(match.group(1)), int(match.group(2)) + 1)


def _params(points, method):
    """``None`` (the library's choice), ``"plane"`` or ``"xy"`` (x and y scaled to [0, 1])."""
    if method in ("auto", "plane"):
        return None if method == "auto" else method
    if points.shape[1] != 3:
        raise ParameterError("--params xy needs x y z points (3 columns): it treats z as a height over (x, y).")
    if np.any(np.ptp(points[:, :2], axis=0) == 0):
        raise ParameterError("--params xy needs points that vary in both x and y.")
    return "xy"


def _fit_surface(args):
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"The '--workers' option of fit-surface must be a positive integer. "
                             f"Got {args.workers} instead.")
    paths = point_files(args.input)
    streamed = len(paths) > 1 or paths[0].lower().endswith(".npy")
    if (args.scheduler or args.workers) and not streamed:
        raise ParameterError("--scheduler and --workers need .npy input (one file, a folder or a glob "
                             f"of .npy chunks) that the workers can read. Got {args.input}.")
    smoothing = gcv_or_weight(args.smoothing, "--smoothing", "fit-surface")
    if smoothing is None and args.roughness != "auto":
        raise ParameterError(f"--roughness {args.roughness} chooses the energy that --smoothing weighs; "
                             "without --smoothing (gcv or a weight) the fit has no penalty. Add "
                             "--smoothing gcv, or drop --roughness.")
    for path in filter(None, (args.output, args.plot, args.rhino, args.obj)):
        check_writable(path)  # before the fit, not after it
    table_png = derived_path(args.plot, "_selection") if args.plot and args.select else None
    if args.rational and (args.select or args.tolerance is not None or streamed):
        what = "--select" if args.select else "--tolerance" if args.tolerance is not None else ".npy (streamed) input"
        raise ParameterError(f"--rational fits a NURBS surface of one --size to points in memory; it is not "
                             f"done with {what}. Use --rational --size MxN on a .csv/.xyz/.ply file.")
    if streamed and not args.select:
        return _report(args, _fit_streamed(args, paths, smoothing), None)
    points = read_points(paths[0]) if len(paths) == 1 else np.vstack([read_points(p) for p in paths])
    _check_columns(points.shape[1], args.input)
    params = _params(points, args.params)
    if args.params == "auto" and paths[0].lower().endswith(RASTER_SUFFIXES):
        params = "xy"  # a raster is a height field: at_xy then takes its map coordinates
        print(f"{args.input} is a raster: fitting its heights over its map coordinates (--params xy)")
    if args.select:
        selection = select_surface(points, params=params, sizes=_range(args.select), degrees=args.degree,
                                   cv=args.cv, smoothing=smoothing, roughness=args.roughness)
        print(selection.table("cv_rms"))
        print(f"best (M, N) = {selection.best[:2]} (degree {selection.best[2]}, "
              f"{args.cv}-fold cross-validated RMS, 5 % parsimony rule)")
        surface = selection.surface
        if args.plot:
            from ..surface.plots import plot_selection

            plot_selection(selection, table_png)
            print(f"wrote {table_png}")
    elif args.tolerance is not None:
        surface = fit_surface(points, params=params, tolerance=args.tolerance, norm=args.norm,
                              degree=args.degree, smoothing=smoothing, roughness=args.roughness)
    else:
        surface = fit_surface(points, params=params, size=_size(args.size), degree=args.degree,
                              smoothing=smoothing, roughness=args.roughness, rational=args.rational)
    return _report(args, surface, points)


def _check_columns(d, name):
    if d not in (2, 3):
        raise ParameterError(f"fit-surface needs points with 2 or 3 coordinates (x y [z]); {name} has {d} columns.")


def _fit_streamed(args, paths, smoothing=None):
    """Memory-mapped .npy input, chunked over files; on a Dask cluster with --scheduler/--workers."""
    from ..surface import stream, tolerance_streamed

    arrays = [open_points(p) for p in paths]
    columns = {a.shape[1] for a in arrays}
    if len(columns) != 1:
        raise ParameterError(f"The .npy chunks of {args.input} must have the same number of columns. "
                             f"Got {sorted(columns)}.")
    d = columns.pop()
    _check_columns(d, args.input)
    if args.params == "xy" and d != 3:
        raise ParameterError("--params xy needs x y z points (3 columns): it treats z as a height over (x, y).")
    params = None if args.params == "auto" else args.params
    options = {"params": params, "size": _size(args.size) if args.size else None, "degree": args.degree,
               "smoothing": smoothing, "roughness": args.roughness}
    fit = stream.fit_surface_streamed
    if args.tolerance is not None:  # (the size, where given, is the largest net allowed)
        fit = functools.partial(tolerance_streamed.fit_streamed_to_tolerance, knots="uniform", weights=None,
                                tolerance=args.tolerance, norm=args.norm)
    if not (args.scheduler or args.workers):
        points = arrays[0] if len(arrays) == 1 else stream.point_chunks(arrays)
        return fit(points, **options)
    from ..learn.sources.blocks import npy_array

    with _client(args) as client:
        points = npy_array([os.path.abspath(p) for p in paths], chunk_rows=_CLUSTER_CHUNK)
        return fit(points, client=client, **options)


@contextlib.contextmanager
def _client(args):
    """A dask.distributed client of the scheduler at ``--scheduler``, or of a local cluster."""
    from ..learn.sources.blocks import require_dask

    require_dask()
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ParameterError("--scheduler and --workers need dask.distributed: "
                             "pip install 'funcnets[distributed]'.") from None
    if args.scheduler:
        with Client(args.scheduler) as client:
            yield client
        return
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        yield client


#: What ``-o`` writes for each suffix (any other suffix: the surface's JSON file, as before).
_OUTPUT_KINDS = {".3dm": "3dm", **CAD_FORMATS}


def output_kind(path):
    """``"json"``, ``"3dm"``, ``"step"`` or ``"iges"`` from the suffix of ``path`` (any other: JSON).

    >>> output_kind("surf.STP"), output_kind("surf.igs"), output_kind("out/surface.txt")
    ('step', 'iges', 'json')
    """
    return _OUTPUT_KINDS.get(os.path.splitext(path)[1].lower(), "json")


def write_surface(surface, path):
    """Write ``surface`` in the format the suffix of ``path`` names (:func:`output_kind`)."""
    kind = output_kind(path)
    if kind == "json":
        surface.to_json(path)
    elif kind == "3dm":
        surface.to_3dm(path)
    else:
        write_cad(surface, path, kind)


def _report(args, surface, points):
    meta = surface.metadata
    print(f"{meta['n_points']} points, {surface.size[0]} x {surface.size[1]} control points, degree "
          f"{surface.degree[0]}, parameters: {meta['parameterization']}")
    weights = getattr(surface, "weights", None)
    if weights is not None:  # --rational: a NURBS surface
        print(f"NURBS weights from {np.min(weights):.6g} to {np.max(weights):.6g}")
    if meta.get("parameterization_reason"):  # --params auto: which rule chose them
        print(f"parameters chosen: {meta['parameterization_reason']}")
    print(f"distance to the data: rms {meta['rms_error']:.6g}  mean {meta['mean_error']:.6g}  "
          f"max {meta['max_error']:.6g}")
    if meta.get("tolerance"):
        tol = meta["tolerance"]
        print(f"tolerance {tol['value']:g} ({tol['norm']}): {'met' if tol['met'] else 'not met'} after "
              f"{len(tol['rounds'])} fits, {len(tol['knots'][0]) - 2 * surface.degree[0] - 2} interior knots "
              f"in s, {len(tol['knots'][1]) - 2 * surface.degree[1] - 2} in t")
    if meta.get("smoothing") is not None:
        how = "chosen by GCV" if "gcv_curve" in meta else "given"
        if meta.get("gcv_weight") is not None:
            how += f", raised from GCV's {meta['gcv_weight']:.3g} so that the system solves"
        gcv = f", GCV {meta['gcv']:.6g}" if meta.get("gcv") is not None else ""
        edf = f", effective degrees of freedom {meta['edf']:.1f}" if meta.get("edf") is not None else ""
        print(f"smoothing: {meta.get('roughness', 'thin-plate')} weight {meta['smoothing']:.6g} "
              f"({how}){edf}{gcv}")
        candidates = meta.get("roughness_gcv") or {}
        if len(candidates) > 1:  # roughness "auto": which energies GCV compared
            scores = ", ".join(f"{name} {'undetermined' if v is None else f'{v:.6g}'}"
                               for name, v in candidates.items())
            print(f"energy chosen by GCV score: {scores}")
    if args.output:
        write_surface(surface, args.output)
        print(f"wrote {args.output}")
    if args.plot:
        from ..surface.plots import plot_surface

        plot_surface(surface, points=points if points is not None else _preview(args), path=args.plot)
        print(f"wrote {args.plot}")
    if args.rhino:
        surface.to_3dm(args.rhino)
        print(f"wrote {args.rhino}")
    if args.obj:
        surface.to_obj(args.obj)
        print(f"wrote {args.obj}")
    return 0


def _preview(args):
    """About 1e5 of the points of streamed input, evenly from every file, for the picture."""
    arrays = [np.load(p, mmap_mode="r") for p in point_files(args.input)]
    step = max(1, sum(len(a) for a in arrays) // 100_000)
    return np.vstack([np.asarray(a[::step], dtype=float) for a in arrays])
