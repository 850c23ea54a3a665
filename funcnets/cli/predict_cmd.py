"""``funcnets predict``: use a fitted network (Step 7 of the method) on a CSV file.

Reads a fitted network written by ``funcnets fit -o`` (or
:meth:`funcnets.FittedNetwork.to_json`) and a CSV file whose header names its
inputs, predicts the outputs, and writes a CSV file of the input columns and
one column per output (a vector output ``z`` of ``d`` components gives
``z_0 .. z_{d-1}``), to ``-o FILE`` or, without ``-o``, to standard output (the
messages then go to standard error, so that the output is the CSV alone).
Every number is written in its shortest form that reads back exactly (Python's
``repr``): an input read as ``1.041111`` is written as ``1.041111``.  Columns
named after outputs may be present (a held-out test set): they are not copied,
and the errors of the prediction against them are printed.
"""

import sys

import numpy as np

from ..errors import FileFormatError
from .fit_cmd import check_columns, error_line, read_columns
from ..learn import FittedNetwork
from ..files import atomic_write
from ..learn.fitted import error_summary

__all__ = ["register", "load_fitted"]


def load_fitted(path):
    """The :class:`~funcnets.FittedNetwork` saved in ``path``; FileFormatError naming the file."""
    try:
        with open(path, "rb") as handle:
            content = handle.read()
    except OSError as err:
        raise FileFormatError(f"Cannot read fitted-network file '{path}': {err.strerror}.") from err
    try:
        return FittedNetwork.from_json(content)
    except FileFormatError as err:
        raise FileFormatError(f"{path}: {err}") from err


def _predict(args):
    from . import check_writable

    if args.output is not None:
        check_writable(args.output)
    messages = sys.stdout if args.output is not None else sys.stderr  # stdout: the CSV alone
    fitted = load_fitted(args.fitted)
    columns = read_columns(args.data)
    inputs, outputs = list(fitted.input_names), list(fitted.output_names)
    check_columns(columns, args.data, inputs, inputs + outputs, fitted.spec.name)
    prediction = fitted.predict(**{name: columns[name] for name in inputs})
    prediction = prediction if isinstance(prediction, dict) else {outputs[0]: prediction}
    for name in (n for n in outputs if n in columns and np.ndim(prediction[n]) == 1):
        err = error_summary(columns[name] - prediction[name])
        print(f"{error_line(name, err)} against the column of {args.data}", file=messages)
    table = {name: values for name, values in columns.items() if name in inputs}
    for name in outputs:
        table.update(_output_columns(name, prediction[name]))
    if args.output is None:
        sys.stdout.write(_csv(table))
        return 0
    atomic_write(args.output, _csv(table))
    print(f"wrote {args.output} ({len(columns[inputs[0]])} rows)")
    return 0


def _output_columns(name, values):
    """``{name: values}``, or ``{name_0: ..., name_1: ...}`` for a vector output."""
    values = np.asarray(values, dtype=float)
    if values.ndim == 1:
        return {name: values}
    return {f"{name}_{j}": values[:, j] for j in range(values.shape[1])}


def _csv(table):
    """CSV text of ``table`` (name -> column), each number the shortest text that reads back exactly.

    >>> print(_csv({"x": np.array([1.041111, 3.0]), "z": np.array([0.1 + 0.2, -1e-300])}), end="")
    x,z
    1.041111,0.30000000000000004
    3.0,-1e-300
    """
    rows = np.column_stack([np.asarray(v, dtype=float) for v in table.values()]).tolist()
    return ",".join(table) + "\n" + "".join(",".join(map(repr, row)) + "\n" for row in rows)


def register(subparsers):
    """Add the ``predict`` command."""
    p = subparsers.add_parser(
        "predict", help="predict a fitted network's outputs on a CSV file",
        description=(
            "Read a fitted network (funcnets fit -o) and a CSV file whose header names its inputs; "
            "write a CSV file of the inputs and the predicted outputs (to -o FILE, or to standard "
            "output)."),
    )
    p.add_argument("fitted", metavar="fitted.json", help="a fitted-network file (funcnets fit -o)")
    p.add_argument("data", metavar="DATA.csv",
                   help="a .csv/.txt file: a header line naming the inputs, one sample a line")
    p.add_argument("-o", "--output", metavar="out.csv",
                   help="the CSV file to write: the input columns, then one column per output "
                        "(default: standard output)")
    p.set_defaults(run=_predict)
