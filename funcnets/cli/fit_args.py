"""The arguments of ``funcnets fit``: its parser, which imports no stage.

``funcnets --help`` and a usage error need only the parsers; the command itself
(:mod:`funcnets.cli.fit_cmd`) is imported once the arguments parse.
"""

from . import command

__all__ = ["register", "DEFAULT_BASIS"]

#: The basis of every learned function that ``--bases`` does not name.
DEFAULT_BASIS = "bspline:8"


def register(subparsers):
    """Add the ``fit`` command."""
    p = subparsers.add_parser(
        "fit", help="learn a network's functions from a CSV file",
        description=(
            "Simplify a network (Steps 3-4: theorems and uniqueness constraints), learn its "
            "functions from a CSV file whose header names the network's inputs and outputs "
            "(Steps 5-6), and print the learned functions, constants, training errors and solver "
            "diagnostics."),
    )
    p.add_argument("network", metavar="NETWORK.json", help="a network file (written by Network.save)")
    p.add_argument("data", metavar="DATA.csv",
                   help="a .csv/.txt file: a header line naming the inputs and outputs, one sample a line")
    p.add_argument("--bases", metavar="SPEC",
                   help=f"the bases, e.g. 'poly:3' for all, 'f=bspline:10,g=poly:3', "
                        f"'bspline:12:2', 'fourier:5', 'exp:-1;0;1', 'custom:1;x;x*log(x)'. Default "
                        f"{DEFAULT_BASIS} (cubic B-splines: local, well conditioned and flexible "
                        f"enough for smooth functions with few data); a given family of M members "
                        f"gets M B-splines")
    p.add_argument("--method", default="lstsq", metavar="lstsq|minimax|l1",
                   help="least squares (default), minimax or least absolute deviations")
    p.add_argument("--penalty", metavar="gcv|VALUE",
                   help="smoothness penalty (least squares only): a weight >= 0, or gcv to choose it")
    p.add_argument("-o", "--output", metavar="fitted.json", help="write the fitted network")
    p.set_defaults(run=command("fit_cmd", "_fit"))
