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

A B-spline surface file (``funcnets fit-surface dem.tif -o surface.json``)
predicts on a raster instead: ``funcnets predict surface.json dem.tif -o
fitted.tif [--shape ROWSxCOLS]`` writes the surface's heights as a GeoTIFF
with the georeference of ``dem.tif``, on its grid or on ``ROWS x COLS`` cells
of the same extent (:mod:`funcnets.surface.geotiff`, extra ``gis``).
"""

import re

import sys

import numpy as np

from ..errors import FileFormatError, ParameterError
from ..files import read_points
from ..surface import BSplineSurface
from ..surface.geotiff import RASTER_SUFFIXES, write_geotiff
from . import check_writable
from .fit_cmd import check_columns, error_line, read_columns
from ..learn import FittedNetwork
from ..files import atomic_write
from ..learn.fitted import error_summary

__all__ = ["load_fitted"]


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
    if args.output is not None:
        check_writable(args.output)
    if args.data.lower().endswith(RASTER_SUFFIXES):
        return _predict_raster(args)
    if args.shape is not None:
        raise ParameterError("--shape sets the cells of a raster prediction; "
                             f"{args.data} is not a raster (.tif, .tiff).")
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


def _predict_raster(args):
    """A surface's heights on the grid of the raster ``args.data``, written as a GeoTIFF."""
    if args.output is None or not args.output.lower().endswith(RASTER_SUFFIXES):
        raise ParameterError(f"predict on the raster {args.data} writes a GeoTIFF: give -o out.tif.")
    try:
        surface = BSplineSurface.from_json(args.fitted)
    except FileFormatError as err:
        raise FileFormatError(f"{args.fitted}: predict on a raster needs a B-spline surface file "
                              f"(funcnets fit-surface dem.tif -o surface.json): {err}") from err
    shape = None if args.shape is None else _shape(args.shape)
    heights = write_geotiff(surface, args.output, args.data, shape)
    if shape is None:  # the raster's own cells: the errors against its heights
        data = read_points(args.data)
        err = error_summary(surface.at_xy(data[:, 0], data[:, 1])[:, 2] - data[:, 2])
        print(f"{error_line('height', err)} against the {len(data)} cells of {args.data}")
    rows, cols = heights.shape
    print(f"wrote {args.output} ({rows} x {cols} cells, {int(np.isnan(heights).sum())} no-data "
          "outside the fitted rectangle)")
    return 0


def _shape(text):
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not match or min(int(match.group(1)), int(match.group(2))) < 1:
        raise ParameterError(f"The '--shape' option of predict must read ROWSxCOLS, e.g. 400x600. "
                             f"Got {text!r} instead.")
    return int(match.group(1)), int(match.group(2))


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
