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
