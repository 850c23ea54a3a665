"""The arguments of ``funcnets predict``: its parser, which imports no stage.

``funcnets --help`` and a usage error need only the parsers; the command itself
(:mod:`funcnets.cli.predict_cmd`) is imported once the arguments parse.
"""

from . import command

__all__ = ["register"]


def register(subparsers):
    """Add the ``predict`` command."""
    p = subparsers.add_parser(
        "predict", help="predict a fitted network's outputs on a CSV file",
        description=(
            "Read a fitted network (funcnets fit -o) and a CSV file whose header names its inputs; "
            "write a CSV file of the inputs and the predicted outputs (to -o FILE, or to standard "
            "output)."),
    )
    p.add_argument("fitted", metavar="fitted.json",
                   help="a fitted-network file (funcnets fit -o), or a B-spline surface file "
                        "(funcnets fit-surface -o) to predict on a raster")
    p.add_argument("data", metavar="DATA.csv",
                   help="a .csv/.txt file: a header line naming the inputs, one sample a line; or a "
                        "GeoTIFF (.tif) whose grid and georeference a surface's heights are written on")
    p.add_argument("--shape", metavar="ROWSxCOLS",
                   help="raster prediction: the output's cells over the raster's extent "
                        "(default: the raster's own grid)")
    p.add_argument("-o", "--output", metavar="out.csv",
                   help="the CSV file to write: the input columns, then one column per output "
                        "(default: standard output)")
    p.set_defaults(run=command("predict_cmd", "_predict"))
