"""The arguments of ``funcnets reproduce``: its parser, which imports no stage.

``funcnets --help`` and a usage error need only the parsers; the command itself
(:mod:`funcnets.cli.reproduce_cmd`) is imported once the arguments parse.
"""

from . import command

__all__ = ["register", "PAPERS"]

#: The papers whose experiment ``reproduce`` runs.
PAPERS = ("iglesias2004",)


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
    p.add_argument("--html", metavar="FILE",
                   help="write one self-contained HTML page: the tables beside the paper's, "
                        "Table 3, the figures and the settled ambiguities")
    p.set_defaults(run=command("reproduce_cmd", "_reproduce"))
