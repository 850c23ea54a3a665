"""The arguments of ``funcnets fit-surface``: its parser, which imports no stage.

``funcnets --help`` and a usage error need only the parsers; the command itself
(:mod:`funcnets.cli.surface_cmd`) is imported once the arguments parse.
"""

from . import command

__all__ = ["register"]


def register(subparsers):
    """Add the ``fit-surface`` command."""
    p = subparsers.add_parser(
        "fit-surface", help="fit a B-spline surface to a file of points",
        description="Fit a B-spline surface to x y z points (CSV/TXT, .xyz, .npy, .ply, .las/.laz, "
                    "a GeoTIFF DEM) "
                    "through the functional network of Iglesias et al. (2004).",
    )
    p.add_argument("input", metavar="INPUT",
                   help="points file: .csv/.txt (x y z columns), .xyz, .npy (memory-mapped and "
                        "streamed), .ply (its vertices; pip install 'funcnets[ply]'), .las/.laz "
                        "(pip install 'funcnets[las]') or a GeoTIFF DEM .tif (its valid cells in map "
                        "coordinates; pip install 'funcnets[gis]'); or a folder or glob of .npy chunks")
    size = p.add_mutually_exclusive_group(required=True)
    size.add_argument("--size", metavar="MxN", help="numbers of control points, e.g. 8x8")
    size.add_argument("--select", metavar="LO:HI", help="choose M and N in LO..HI by cross-validation")
    size.add_argument("--tolerance", metavar="T", type=float,
                      help="insert knots where the residual is until the error is at most T (see --norm; "
                           "docs/tolerance.md)")
    p.add_argument("--norm", choices=("rms", "max", "sse"), default="rms",
                   help="the error --tolerance bounds: RMS or largest distance, or the sum of squared "
                        "distances (FITPACK's s) (default rms)")
    p.add_argument("--degree", type=int, default=3, help="polynomial degree (default 3, cubic)")
    p.add_argument("--rational", action="store_true",
                   help="fit a NURBS surface (weights learned; exact for circles, cylinders, spheres, "
                        "tori at degree 2): with --size, points in memory, no --smoothing; docs/nurbs.md")
    p.add_argument("--params", choices=("auto", "plane", "xy"), default="auto",
                   help="parameters of the points: 'plane' (projection on the best-fit plane with "
                        "foot-point correction), 'xy' (x and y scaled to [0, 1]: for height fields "
                        "z = f(x, y)) or 'auto' (the default: 'plane', unless the points fold over "
                        "their best-fit plane and not over x, y; see docs/surface.md)")
    p.add_argument("--cv", type=int, default=5, help="cross-validation folds for --select (default 5)")
    p.add_argument("--smoothing", metavar="gcv|VALUE",
                   help="thin-plate smoothing: 'gcv' chooses the weight by generalized cross-validation, "
                        "a number fixes it (default: none, exact least squares); see docs/smoothing.md")
    p.add_argument("--roughness", choices=("auto", "thin-plate", "thin-plate-3"), default="auto",
                   help="the energy --smoothing weighs: 'thin-plate' (bending energy, planes kept), "
                        "'thin-plate-3' (third derivatives, quadratics kept: closer on smooth surfaces, "
                        "wilder beyond the data), or 'auto' (the default: with --smoothing gcv the one "
                        "with the lower GCV score, else 'thin-plate')")
    p.add_argument("-o", "--output", metavar="surface.json",
                   help="write the surface: .json (funcnets' file), .3dm (Rhino), .step/.stp or "
                        ".iges/.igs (exact B-spline surface, pip install 'funcnets[step]')")
    p.add_argument("--plot", metavar="surface.png", help="picture of the surface over the data")
    p.add_argument("--3dm", dest="rhino", metavar="surface.3dm", help="write a Rhino .3dm NURBS surface")
    p.add_argument("--obj", metavar="mesh.obj", help="write a triangulated OBJ mesh")
    cluster = p.add_mutually_exclusive_group()
    cluster.add_argument("--scheduler", metavar="ADDRESS",
                         help="fit on the Dask cluster at ADDRESS (tcp://host:8786); the workers read "
                              "the .npy files, which must lie on storage they share")
    cluster.add_argument("--workers", metavar="N", type=int,
                         help="fit on a local Dask cluster of N worker processes")
    p.set_defaults(run=command("surface_cmd", "_fit_surface"))
