"""The ``funcnets`` command: a thin layer over the library.

Each command has two modules: ``NAME_args`` (listed in :data:`COMMAND_MODULES`)
defines ``register(subparsers)``, which adds its subparser and sets ``run``
(:func:`command`: a function of the parsed arguments returning an exit status),
and ``NAME_cmd`` does the work.  The parsers import no stage of the library, so
``funcnets --help`` and a usage error answer at once (tests/test_package.py
times it); the command's module, with the stages it needs, is imported after
its arguments parse.  User
errors (:class:`funcnets.FuncNetError`) end the command with a one-line
message and exit status 2, as do files that cannot be read or written; ``--debug``
shows the traceback instead.
"""

import argparse
import contextlib
import difflib
import importlib
import os
import sys
import warnings
from pathlib import Path

from .._progress import ENV_VARIABLE
from .._validation import is_number
from ..errors import FuncNetError, FuncNetWarning, ParameterError

__all__ = ["main", "command", "load_network", "COMMAND_MODULES", "gcv_or_weight", "check_writable",
           "derived_path"]


def check_writable(path):
    """Refuse, as writing would, a file whose folder is missing or that is a folder.

    The commands call it before their work, so that a long fit is not lost to a
    mistyped output path.
    """
    import errno

    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(errno.ENOENT, os.strerror(errno.ENOENT), path)
    if os.path.isdir(path):
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), path)


def derived_path(path, tag, suffix=".png"):
    """The path of a file written beside ``path``: its stem, then ``tag`` and ``suffix``, in its folder.

    Computed by pathlib, which cuts only the last suffix (``a.d/pic`` gives
    ``a.d/pic_selection.png``, never ``./a_selection.png``), and checked as
    :func:`check_writable` checks ``path``, so that a command can call it
    before its work.

    >>> import os, tempfile
    >>> folder = tempfile.mkdtemp()
    >>> os.mkdir(os.path.join(folder, "a.d"))
    >>> [derived_path(os.path.join(folder, name), "_selection").relative_to(folder).as_posix()
    ...  for name in ("a.d/pic", "a.d/s.v2.svg")]
    ['a.d/pic_selection.png', 'a.d/s.v2_selection.png']
    """
    path = Path(path)
    derived = path.with_name(f"{path.stem}{tag}{suffix}")
    check_writable(derived)
    return derived


def gcv_or_weight(text, option, command):
    """The value of a ``--penalty`` / ``--smoothing`` option: None, ``"gcv"`` or a weight >= 0.

    >>> gcv_or_weight("0.5", "--smoothing", "fit-surface"), gcv_or_weight("gcv", "--penalty", "fit")
    (0.5, 'gcv')
    """
    if text is None or text == "gcv":
        return text
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value >= 0 or value == float("inf"):
        raise ParameterError(
            f"The '{option}' option of {command} must be 'gcv' or a number >= 0. Got {text!r} instead.")
    return value

COMMAND_MODULES = ("network_args", "simplify_args", "fit_args", "predict_args", "surface_args",
                   "reproduce_args", "kernels_args")
"""The modules that register the commands' parsers, in the order ``funcnets --help`` lists them."""


def command(module, function):
    """A command's ``run``: ``function`` of ``funcnets.cli.<module>``, imported when the command runs.

    The parsers name the work this way, not by importing it, so that parsing
    loads no stage (sympy, scipy, networkx: start-up time).

    >>> run = command("simplify_cmd", "_simplify")
    >>> run.__qualname__
    'simplify_cmd._simplify'
    """
    def run(args):
        return getattr(importlib.import_module(f"{__name__}.{module}"), function)(args)

    run.__qualname__ = f"{module}.{function}"
    return run


def _parse_model_args(text, spec):
    args = []
    for token in filter(None, (t.strip() for t in text.split(","))):
        try:
            args.append(int(token))
        except ValueError as err:
            raise ParameterError(
                f"Model arguments must be integers, as in 'tensor_product_surface:5,5'. "
                f"Got {token!r} in {spec!r}."
            ) from err
    return args


def load_network(spec):
    """The network named by ``spec``: a prebuilt ``MODEL[:a,b,...]`` or a ``FILE.json``.

    >>> load_network("tensor_product_surface:1,2").name
    'tensor_product_surface(1, 2)'
    >>> load_network("tensor_prodct_surface:1,2")
    Traceback (most recent call last):
    ...
    funcnets.errors.ParameterError: Unknown model 'tensor_prodct_surface'. Did you mean 'tensor_product_surface'? Prebuilt models: additive, associative, generalized_associative, parametric_curve, rational_curve, rational_surface, separable, tensor_product_surface; or give a network file ending in .json.
    """
    from .. import models, network  # the network stage (sympy, networkx) loads when a command runs: start-up time

    if spec.endswith(".json") or Path(spec).is_file():
        return network.Network.load(spec)
    name, _, rest = spec.partition(":")
    if name not in models.MODELS:
        close = difflib.get_close_matches(name, list(models.MODELS), n=2)
        hint = f" Did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        raise ParameterError(
            f"Unknown model {name!r}.{hint} Prebuilt models: {', '.join(sorted(models.MODELS))}; "
            f"or give a network file ending in .json."
        )
    args = _parse_model_args(rest, spec)
    try:
        return models.MODELS[name](*args)
    except TypeError as err:
        raise ParameterError(f"Model {name!r} does not take the arguments {args}: {err}.") from err


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one-line ParameterErrors that name a mistyped option first.

    argparse itself checks required options before it looks at unknown ones, so
    ``fit-surface x.csv --szie 8x8`` would be told that ``--size`` or
    ``--select`` is required.  The top-level parser names the unknown options
    it is left with; a command's parser (:class:`_CommandParser`) also looks
    for them before any other error, since the unknown option is then the cause.
    """

    def parse_known_args(self, args=None, namespace=None):
        namespace, extras = super().parse_known_args(args, namespace)
        self._refuse_unknown(extras)
        return namespace, extras

    def error(self, message):
        """Raise the usage error as a :class:`ParameterError` (``main`` prints it as one line)."""
        command = self.prog.partition(" ")[2]
        hint = "" if "did you mean" in message else f" (see {self.prog} --help)"
        raise ParameterError(f"{command + ': ' if command else ''}{message}{hint}")

    def _refuse_unknown(self, tokens):
        """``self.error`` naming the first option among ``tokens`` that this parser does not know."""
        known = list(self._option_string_actions)
        for token in tokens:
            if token == "--":
                return
            name = token.partition("=")[0]
            if not name.startswith("-") or name == "-" or is_number(name) or _is_known(name, known):
                continue
            close = difflib.get_close_matches(name, [k for k in known if k.startswith("--")], n=1)
            self.error(f"unknown option {name}" + (f"; did you mean {close[0]}?" if close else ""))


class _CommandParser(_Parser):
    """A command's parser: an unknown option is named before a missing required one.

    It takes the command's global options too (:func:`_global_options`), so that
    ``funcnets fit-surface x.csv --size 8x8 --no-progress`` means what it says.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        _global_options(self, argparse.SUPPRESS)  # not given here: the value before the command stands

    def parse_known_args(self, args=None, namespace=None):
        self._tokens = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def error(self, message):
        tokens, self._tokens = getattr(self, "_tokens", ()), ()  # once: the refusal calls error too
        self._refuse_unknown(tokens)
        super().error(message)


def _is_known(name, known):
    """An option of ``known``, or what argparse accepts for one (a unique ``--`` prefix, ``-oVALUE``)."""
    if name.startswith("--"):
        return any(k.startswith(name) for k in known)
    return name[:2] in known


def _global_options(parser, default):
    """``--debug`` and ``--no-progress``, before the command (``default`` False) or after it (SUPPRESS)."""
    parser.add_argument("--debug", action="store_true", default=default, help="show tracebacks on errors")
    parser.add_argument("--no-progress", action="store_true", default=default,
                        help="no progress bars (shown on a terminal for runs that take more than a second; "
                             f"the environment variable {ENV_VARIABLE}=0 does the same)")


def build_parser():
    """The argument parser of the ``funcnets`` command, with every command registered."""
    parser = _Parser(
        prog="funcnets",
        description="Functional networks: state, simplify, learn and use them.",
    )
    _global_options(parser, False)
    sub = parser.add_subparsers(title="commands", metavar="COMMAND", parser_class=_CommandParser)
    for module in COMMAND_MODULES:
        importlib.import_module(f"{__name__}.{module}").register(sub)
    return parser


@contextlib.contextmanager
def _warnings_as_lines(debug):
    """funcnets' warnings as one ``funcnets: warning: ...`` line on stderr (as Python prints them with --debug).

    The advice a warning gives names the command's options, not Python arguments
    (:meth:`funcnets.FuncNetWarning.for_cli`).
    """
    if debug:
        yield
        return
    shown, more = warnings.showwarning, {}

    def show(message, category, filename, lineno, file=None, line=None):
        if not issubclass(category, FuncNetWarning):
            shown(message, category, filename, lineno, file, line)
        elif category in more:  # once per kind: a sweep or foot-point rounds repeat it
            more[category] += 1
        else:
            more[category] = 0
            text = message.for_cli() if isinstance(message, FuncNetWarning) else message
            print(f"funcnets: warning: {text}", file=sys.stderr)

    warnings.showwarning = show
    try:
        yield
    finally:
        warnings.showwarning = shown
        for category, count in more.items():
            if count:
                print(f"funcnets: warning: ({count} more {category.__name__} like it)", file=sys.stderr)


@contextlib.contextmanager
def _progress_bars(shown):
    """``--no-progress``: the library's switch (:data:`funcnets._progress.ENV_VARIABLE`) set while the command runs."""
    if shown:
        yield
        return
    before = os.environ.get(ENV_VARIABLE)
    os.environ[ENV_VARIABLE] = "0"
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(ENV_VARIABLE, None)
        else:
            os.environ[ENV_VARIABLE] = before


def main(argv=None):
    """Run the ``funcnets`` command; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except ParameterError as err:  # a usage error (_Parser.error)
        print(f"funcnets: error: {err}", file=sys.stderr)
        return 2
    if not hasattr(args, "run"):
        parser.print_help()
        return 2
    try:
        with _warnings_as_lines(args.debug), _progress_bars(not args.no_progress):
            return int(args.run(args) or 0)
    except FuncNetError as err:
        if args.debug:
            raise
        print(f"funcnets: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a file that cannot be read or written: the user's to fix
        if args.debug:
            raise
        where = f": {err.filename}" if err.filename else ""
        print(f"funcnets: error: {err.strerror or err}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("funcnets: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
