"""The arguments of ``funcnets equations`` and ``funcnets draw``: its parser, which imports no stage.

``funcnets --help`` and a usage error need only the parsers; the command itself
(:mod:`funcnets.cli.network_cmd`) is imported once the arguments parse.
"""

from . import command

__all__ = ["register"]


def register(subparsers):
    """Add the ``equations`` and ``draw`` commands."""
    p = subparsers.add_parser(
        "equations", help="print the functional equations of a network",
        description="Print the functional equations that a network's coincident outputs impose.",
    )
    p.add_argument("model", metavar="MODEL|FILE.json",
                   help="a prebuilt model with its parameters (tensor_product_surface:5,5) or a network file")
    p.add_argument("--latex", action="store_true", help="print LaTeX")
    p.set_defaults(run=command("network_cmd", "_equations"))
    p = subparsers.add_parser("draw", help="draw a network as a PNG (or PDF, SVG)",
                              description="Draw a network the way Castillo's papers do.")
    p.add_argument("model", metavar="MODEL|FILE.json")
    p.add_argument("-o", "--output", required=True, help="the picture to write (.png, .pdf, .svg)")
    p.set_defaults(run=command("network_cmd", "_draw"))
