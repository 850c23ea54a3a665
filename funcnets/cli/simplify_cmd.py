"""``funcnets simplify``: Steps 3 and 4 of the method on the command line.

Prints the derivation (theorems applied, equations, general solutions,
conditions, references) and the uniqueness constraints of a network, or of
a functional equation given as text (an argument with ``=``, read as
:func:`funcnets.simplify` reads one); optionally writes
the simplified network (``-o``), its picture (``--draw``), LaTeX
(``--latex``), and checks the result (``--verify``).

Examples
--------
>>> from funcnets.cli import main
>>> main(["simplify", "associative"])  # doctest: +ELLIPSIS
Simplification of the network 'associative'
...
0
>>> main(["simplify", "f(x + y) + f(x - y) = 2*f(x) + 2*f(y)"])  # doctest: +ELLIPSIS
Simplification of the network 'equation'
<BLANKLINE>
Step 3.1 (simplification): quadratic_equation at 'z'
...
0
"""

from . import check_writable, load_network
from ..simplify import simplify
from ..draw import draw


def _simplify(args):
    # an equation ('f(x + y) = f(x) + f(y)') has '=', a model spec or a file name has not
    net = args.model if "=" in args.model else load_network(args.model)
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
