"""``funcnets reproduce iglesias2004``: the paper's experiment, tables and figures."""

import json
import os

from ..errors import ParameterError
from . import check_writable
from ..files import atomic_write
from .._figures import save_figure
from ..surface.report_html import html_report, reproduction_figures
from ..surface.reproduce import format_table3, format_tables, reproduce
from .reproduce_args import PAPERS

def _reproduce(args):
    if args.paper not in PAPERS:
        raise ParameterError(
            f"The 'paper' argument of reproduce must be one of {', '.join(PAPERS)}. Got {args.paper!r} instead."
        )
    for path in filter(None, (args.json, args.html)):
        check_writable(path)  # before the run, not after it
    result = reproduce(seed=args.seed)
    print(format_tables(result))
    print()
    print(format_table3(result))
    if args.json:
        atomic_write(args.json, json.dumps(result.to_dict(), indent=1) + "\n")
        print(f"wrote {args.json}")
    figures = _figures(result) if args.figures or args.html else None
    if args.figures:
        for path in write_figures(figures, args.figures):
            print(f"wrote {path}")
    if args.html:
        atomic_write(args.html, html_report(result, figures))
        print(f"wrote {args.html}")
    return 0


def _figures(result):
    return reproduction_figures(result)


def write_figures(figures, directory):
    """Save Fig. 1, Fig. 2 and Fig. 3 (:func:`~funcnets.surface.report_html.reproduction_figures`) as PNG."""
    if os.path.exists(directory) and not os.path.isdir(directory):
        raise ParameterError(f"The '--figures' path {directory!r} is a file; give a directory.")
    os.makedirs(directory, exist_ok=True)
    paths = []
    for figure in figures:
        paths.append(os.path.join(directory, f"{figure.name}.png"))
        save_figure(figure.figure, paths[-1], figure.dpi)
    return paths
