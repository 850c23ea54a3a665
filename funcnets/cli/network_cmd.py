"""``funcnets equations`` and ``funcnets draw``: Stage 2 of the method on the command line."""

import sympy

from . import load_network
from ..draw import draw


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
