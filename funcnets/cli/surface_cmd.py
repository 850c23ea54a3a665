"""``funcnets fit-surface``: a B-spline surface from a file of points.

Reads x y z points (CSV/TXT with an optional header, ``.xyz``, ``.npy``, and
with the ``ply`` and ``las`` extras ``.ply``, ``.las``, ``.laz``),
parameterizes them on their best-fit plane with foot-point correction
(:mod:`funcnets.surface.parameterize`), fits a fixed size (``--size MxN``)
or chooses it by 5-fold cross-validation (``--select 4:12``), prints the
errors (and the selection table) and writes the requested files.
"""

import re

import numpy as np

from ..errors import ParameterError

__all__ = ["register"]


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
    """``None`` (the library's plane parameters) or (s, t) = x and y scaled to [0, 1]."""
    if method == "plane":
        return None
    if points.shape[1] != 3:
        raise ParameterError("--params xy needs x y z points (3 columns): it treats z as a height over (x, y).")
    lo, span = points[:, :2].min(axis=0), np.ptp(points[:, :2], axis=0)
    if np.any(span == 0):
        raise ParameterError("--params xy needs points that vary in both x and y.")
    st = (points[:, :2] - lo) / span
    return st[:, 0], st[:, 1]


def _fit_surface(args):
    from ..files import read_points
    from ..surface import fit_surface, select_surface

    points = read_points(args.input)
    if points.shape[1] not in (2, 3):
        raise ParameterError(
            f"fit-surface needs points with 2 or 3 coordinates (x y [z]); {args.input} has {points.shape[1]} columns."
        )
    params = _params(points, args.params)
    if args.select:
        selection = select_surface(points, params=params, sizes=_range(args.select), degrees=args.degree,
                                   cv=args.cv)
        print(selection.table("cv_rms"))
        print(f"best (M, N) = {selection.best[:2]} (degree {selection.best[2]}, "
              f"{args.cv}-fold cross-validated RMS, 5 % parsimony rule)")
        surface = selection.surface
        if args.plot:
            from ..surface_plots import plot_selection

            table_png = args.plot.rsplit(".", 1)[0] + "_selection.png"
            plot_selection(selection, table_png)
            print(f"wrote {table_png}")
    else:
        surface = fit_surface(points, params=params, size=_size(args.size), degree=args.degree)
    meta = surface.metadata
    print(f"{meta['n_points']} points, {surface.size[0]} x {surface.size[1]} control points, degree "
          f"{surface.degree[0]}, parameters: {meta['parameterization']}")
    print(f"distance to the data: rms {meta['rms_error']:.6g}  mean {meta['mean_error']:.6g}  "
          f"max {meta['max_error']:.6g}")
    if args.output:
        surface.to_json(args.output)
        print(f"wrote {args.output}")
    if args.plot:
        from ..surface_plots import plot_surface

        plot_surface(surface, points=points, path=args.plot)
        print(f"wrote {args.plot}")
    if args.rhino:
        surface.to_3dm(args.rhino)
        print(f"wrote {args.rhino}")
    if args.obj:
        surface.to_obj(args.obj)
        print(f"wrote {args.obj}")
    return 0


def register(subparsers):
    """Add the ``fit-surface`` command."""
    p = subparsers.add_parser(
        "fit-surface", help="fit a B-spline surface to a file of points",
        description="Fit a B-spline surface to x y z points (CSV/TXT, .xyz, .npy, .ply, .las/.laz) "
                    "through the functional network of Iglesias et al. (2004).",
    )
    p.add_argument("input", metavar="INPUT",
                   help="points file: .csv/.txt (x y z columns), .xyz, .npy, .ply (its vertices; "
                        "pip install 'funcnets[ply]') or .las/.laz (pip install 'funcnets[las]')")
    size = p.add_mutually_exclusive_group(required=True)
    size.add_argument("--size", metavar="MxN", help="numbers of control points, e.g. 8x8")
    size.add_argument("--select", metavar="LO:HI", help="choose M and N in LO..HI by cross-validation")
    p.add_argument("--degree", type=int, default=3, help="polynomial degree (default 3, cubic)")
    p.add_argument("--params", choices=("plane", "xy"), default="plane",
                   help="parameters of the points: 'plane' (projection on the best-fit plane with "
                        "foot-point correction, the default) or 'xy' (x and y scaled to [0, 1]: "
                        "for height fields z = f(x, y))")
    p.add_argument("--cv", type=int, default=5, help="cross-validation folds for --select (default 5)")
    p.add_argument("-o", "--output", metavar="surface.json", help="write the surface as JSON")
    p.add_argument("--plot", metavar="surface.png", help="picture of the surface over the data")
    p.add_argument("--3dm", dest="rhino", metavar="surface.3dm", help="write a Rhino .3dm NURBS surface")
    p.add_argument("--obj", metavar="mesh.obj", help="write a triangulated OBJ mesh")
    p.set_defaults(run=_fit_surface)
