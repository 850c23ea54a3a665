"""``funcnets reproduce iglesias2004``: the paper's experiment, tables and figures."""

import json
import os

from ..errors import ParameterError

__all__ = ["register"]

PAPERS = ("iglesias2004",)


def _reproduce(args):
    from ..surface.reproduce import format_table3, format_tables, reproduce

    if args.paper not in PAPERS:
        raise ParameterError(
            f"The 'paper' argument of reproduce must be one of {', '.join(PAPERS)}. Got {args.paper!r} instead."
        )
    result = reproduce(seed=args.seed)
    print(format_tables(result))
    print()
    print(format_table3(result))
    if args.json:
        from ..files import atomic_write

        atomic_write(args.json, json.dumps(result.to_dict(), indent=1) + "\n")
        print(f"wrote {args.json}")
    if args.figures:
        for path in write_figures(result, args.figures):
            print(f"wrote {path}")
    return 0


def write_figures(result, directory):
    """Fig. 1, Fig. 2 (the networks) and Fig. 3 (the four fitted surfaces) as PNG."""
    from ..draw import draw
    from ..models import tensor_product_surface
    from ..simplify import simplify
    from ..surface.paper import SURFACES
    from ..surface_plots import plot_surfaces

    if os.path.exists(directory) and not os.path.isdir(directory):
        raise ParameterError(f"The '--figures' path {directory!r} is a file; give a directory.")
    os.makedirs(directory, exist_ok=True)
    net = tensor_product_surface(2, 2)
    paths = [os.path.join(directory, f"fig{k}.png") for k in (1, 2, 3)]
    draw(net, paths[0])
    draw(simplify(net).network, paths[1])
    titles = [f"Surface {name}: {result.best[name][0]} x {result.best[name][1]} control points"
              for name in SURFACES]
    plot_surfaces([result.surfaces[name] for name in SURFACES], titles, path=paths[2])
    return paths


def register(subparsers):
    """Add the ``reproduce`` command."""
    p = subparsers.add_parser(
        "reproduce", help="reproduce a paper's experiment (iglesias2004)",
        description="Run the experiment of Iglesias, Echevarria & Galvez (2004): Tables 2-10, the best "
                    "(M, N) of each surface, Table 3 and Figs. 1-3.",
    )
    p.add_argument("paper", choices=PAPERS, help="which paper")
    p.add_argument("--seed", type=int, default=0, help="seed of the eq. (9) noise (default 0)")
    p.add_argument("--json", metavar="FILE", help="write the tables as JSON")
    p.add_argument("--figures", metavar="DIR", help="write fig1.png, fig2.png, fig3.png into DIR")
    p.set_defaults(run=_reproduce)
