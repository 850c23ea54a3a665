"""The arguments of ``funcnets simplify``: its parser, which imports no stage.

``funcnets --help`` and a usage error need only the parsers; the command itself
(:mod:`funcnets.cli.simplify_cmd`) is imported once the arguments parse.
"""

from . import command

__all__ = ["register"]


def register(subparsers):
    """Add the ``simplify`` command."""
    p = subparsers.add_parser(
        "simplify",
        help="simplify a network with functional-equation theorems",
        description=(
            "Solve the functional equations a network's coincident outputs state, replace it by "
            "the equivalent simplified network, and print the derivation and the uniqueness "
            "constraints (Steps 3 and 4 of the method)."
        ),
    )
    p.add_argument("model", metavar="MODEL|FILE.json|EQUATION",
                   help="a prebuilt model with its parameters (tensor_product_surface:5,5), a network file, "
                        "or a functional equation in quotes ('f(x + y) = f(x) + f(y)'): what it says, "
                        "its general solution and the network it implies")
    p.add_argument("-o", "--output", metavar="simplified.json", help="write the simplified network")
    p.add_argument("--draw", metavar="fig2.png", help="draw the simplified network (.png, .pdf, .svg)")
    p.add_argument("--latex", action="store_true", help="print the derivation as LaTeX")
    p.add_argument("--verify", action="store_true",
                   help="check the result symbolically and on random admissible functions")
    p.set_defaults(run=command("simplify_cmd", "_simplify"))
