"""``funcnets simplify``: Steps 3 and 4 of the method on the command line.

Prints the derivation (theorems applied, equations, general solutions,
conditions, references) and the uniqueness constraints; optionally writes
the simplified network (``-o``), its picture (``--draw``), LaTeX
(``--latex``), and checks the result (``--verify``).

Examples
--------
>>> from funcnets.cli import main
>>> main(["simplify", "associative"])  # doctest: +ELLIPSIS
Simplification of the network 'associative'
...
0
"""

from . import check_writable, load_network
from ..simplify import simplify
from ..draw import draw

__all__ = ["register"]


def _simplify(args):
    net = load_network(args.model)
    for path in filter(None, (args.output, args.draw)):
        check_writable(path)  # before the work, not after it
    result = simplify(net)
    print(result.to_latex() if args.latex else str(result))
    if args.verify:
        report = result.verify()
        print("\nVerification:\n" + str(report))
    if args.output:
        result.network.save(args.output)
        print(f"wrote {args.output}")
    if args.draw:
        draw(result.network, args.draw)
        print(f"wrote {args.draw}")
    return 0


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
    p.add_argument("model", metavar="MODEL|FILE.json",
                   help="a prebuilt model with its parameters (tensor_product_surface:5,5) or a network file")
    p.add_argument("-o", "--output", metavar="simplified.json", help="write the simplified network")
    p.add_argument("--draw", metavar="fig2.png", help="draw the simplified network (.png, .pdf, .svg)")
    p.add_argument("--latex", action="store_true", help="print the derivation as LaTeX")
    p.add_argument("--verify", action="store_true",
                   help="check the result symbolically and on random admissible functions")
    p.set_defaults(run=_simplify)
