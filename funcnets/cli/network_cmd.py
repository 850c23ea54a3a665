"""``funcnets equations`` and ``funcnets draw``: Stage 2 of the method on the command line."""

import sympy

from . import load_network
from ..draw import draw

__all__ = ["register"]


def _equations(args):
    net = load_network(args.model)
    eqs = net.equations()
    print(f"# {net.name}: {len(eqs)} functional equation(s)")
    for eq in eqs:
        print(sympy.latex(eq) if args.latex else sympy.sstr(eq))
    if not eqs:
        for out, exprs in net.expressions().items():
            print(f"{out} = {exprs[0]}")
    return 0


def _draw(args):
    net = load_network(args.model)
    draw(net, args.output)
    print(f"wrote {args.output}")
    return 0


def register(subparsers):
    """Add the ``equations`` and ``draw`` commands."""
    p = subparsers.add_parser(
        "equations", help="print the functional equations of a network",
        description="Print the functional equations that a network's coincident outputs impose.",
    )
    p.add_argument("model", metavar="MODEL|FILE.json",
                   help="a prebuilt model with its parameters (tensor_product_surface:5,5) or a network file")
    p.add_argument("--latex", action="store_true", help="print LaTeX")
    p.set_defaults(run=_equations)
    p = subparsers.add_parser("draw", help="draw a network as a PNG (or PDF, SVG)",
                              description="Draw a network the way Castillo's papers do.")
    p.add_argument("model", metavar="MODEL|FILE.json")
    p.add_argument("-o", "--output", required=True, help="the picture to write (.png, .pdf, .svg)")
    p.set_defaults(run=_draw)
