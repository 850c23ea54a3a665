"""The arguments of ``funcnets kernels``: its parser, which imports no stage.

``funcnets --help`` and a usage error need only the parsers; the command itself
(:mod:`funcnets.cli.kernels_cmd`) is imported once the arguments parse.
"""

from . import command

__all__ = ["register"]


def register(subparsers):
    """Add the ``kernels`` command."""
    p = subparsers.add_parser(
        "kernels", help="show whether the compiled B-spline kernels are used; --compile them",
        description="Show the FUNCNETS_KERNELS mode and whether numba is installed. With --compile, "
                    "compile the kernels now (about ten seconds once after an install) instead of in "
                    "the first large fit.",
    )
    p.add_argument("--compile", action="store_true", help="compile the kernels now (needs numba)")
    p.set_defaults(run=command("kernels_cmd", "_run"))
