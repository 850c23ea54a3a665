"""``funcnets fit``: Steps 3 to 6 of the method on the command line.

Reads a network file and a CSV file whose header names the network's inputs
and outputs, simplifies the network (:func:`funcnets.simplify`, which also
supplies the Step 4 uniqueness constraints), learns its functions with
:func:`funcnets.fit` and prints the learned functions, the constants, the
training errors and the solver's diagnostics; ``-o`` writes the fitted
network (read it back with ``funcnets predict`` or
:meth:`funcnets.FittedNetwork.from_json`).

The ``--bases`` grammar
-----------------------
Entries separated by commas, each ``[NAME=]KIND:ARGS``:

``poly:DEGREE``
    Monomials ``1, x, ..., x**DEGREE`` (:class:`~funcnets.bases.Polynomial`).
``fourier:N``
    A constant and N cosine/sine pairs (:class:`~funcnets.bases.Fourier`).
``bspline:N[:DEGREE]``
    N clamped B-splines of DEGREE (default 3) on uniform knots
    (:class:`~funcnets.bases.BSpline`).
``exp:RATE;RATE;...``
    ``exp(RATE * x)`` for each rate (:class:`~funcnets.bases.Exponential`).
``custom:EXPR;EXPR;...``
    Formulas in one variable, ``custom:1;x;x*log(x)`` (:class:`~funcnets.bases.Custom`;
    read by :func:`funcnets.network.formula.as_sympy`, never evaluated as code).

An entry with ``NAME=`` gives the basis of that learned function or given
family; the entry without a name (at most one) serves every learned function
not named.  Defaults: ``bspline:8`` for the learned functions, and for a given
family of M members (the ``f_i`` of a tensor-product surface) M B-splines of
degree ``min(3, M - 1)``, so that the family has one function per member as
the library requires.

Examples
--------
>>> bases = parse_bases("f=poly:3,bspline:10:2")
>>> bases
{'f': Polynomial(degree=3, constant=True), None: BSpline(n_basis=10, degree=2, knots='uniform')}
>>> parse_bases("f=poly:three")
Traceback (most recent call last):
...
funcnets.errors.ParameterError: The '--bases' option cannot read 'f=poly:three': DEGREE must be an integer, as in poly:3. Entries read [NAME=]KIND:ARGS, separated by commas, KIND:ARGS one of poly:DEGREE, fourier:N, bspline:N[:DEGREE], exp:RATE;RATE..., custom:EXPR;EXPR...
"""

import os
import re
from collections import Counter

import numpy as np

from .._validation import MAX_COLUMNS
from ..errors import DataError, FileFormatError, ParameterError
from ..files import atomic_write, read_points
from ..surface.pointfiles import _data_lines, _is_header
from . import check_writable, gcv_or_weight
from .fit_args import DEFAULT_BASIS
from ..bases import Polynomial
from ..bases import Fourier
from ..bases import BSpline
from ..bases import Exponential
from ..bases import Custom
from ..network.formula import as_sympy
from ..learn import METHODS
from ..learn import ModelSpec, fit
from ..network import Network
from ..simplify import simplify

__all__ = ["parse_bases", "resolve_bases", "read_columns", "check_columns", "summary",
           "error_line",
           "DEFAULT_BASIS"]

#: Largest degree of the default basis of a given family.
FAMILY_DEGREE = 3
#: A function shown by its formula when that is at most this long, else by its basis.
SHOWN_FORMULA = 100
#: At most this many constants are listed one by one.
SHOWN_CONSTANTS = 12

_GRAMMAR = ("Entries read [NAME=]KIND:ARGS, separated by commas, KIND:ARGS one of poly:DEGREE, "
            "fourier:N, bspline:N[:DEGREE], exp:RATE;RATE..., custom:EXPR;EXPR...")
_NAMED = re.compile(r"\s*([^\s,()\[\]#=:]+)\s*=(?!=)(.*)", re.S)


# ------------------------------------------------------------------ --bases
def _integer(text, what, example):
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"{what} must be an integer, as in {example}") from None


def _polynomial(args):
    (degree,) = _arguments(args, 1, "poly:DEGREE")
    return Polynomial(_integer(degree, "DEGREE", "poly:3"))


def _fourier(args):
    (n,) = _arguments(args, 1, "fourier:N")
    return Fourier(_integer(n, "N", "fourier:5"))


def _bspline(args):
    parts = _arguments(args, (1, 2), "bspline:N[:DEGREE]")
    n = _integer(parts[0], "N", "bspline:12")
    degree = _integer(parts[1], "DEGREE", "bspline:12:3") if len(parts) > 1 else 3
    return BSpline(n, degree=degree)


def _exponential(args):
    rates = []
    for rate in _split(args, ";"):
        try:
            rates.append(float(rate))
        except ValueError:
            raise ValueError(f"{rate.strip()!r} is not a number; write exp:-1;0;1") from None
    return Exponential(rates)


def _custom(args):
    exprs = []
    for term in _split(args, ";"):
        if not term.strip():
            raise ValueError("a formula is empty")
        try:
            exprs.append(as_sympy(term))
        except ValueError as err:
            raise ValueError(f"{term.strip()!r} is not a formula ({err})") from None
    return Custom(exprs)


#: ``KIND`` -> the function of its ``ARGS`` text that builds the basis.
KINDS = {"poly": _polynomial, "fourier": _fourier, "bspline": _bspline, "exp": _exponential,
         "custom": _custom}


def _arguments(args, counts, form):
    parts = args.split(":")
    counts = (counts,) if isinstance(counts, int) else counts
    if len(parts) not in counts or not all(p.strip() for p in parts):
        raise ValueError(f"write {form}")
    return parts


def _split(text, separator):
    """``text`` split at ``separator`` outside parentheses (``atan2(x, 1)`` stays whole)."""
    parts, depth, start = [], 0, 0
    for i, char in enumerate(text):
        depth += (char == "(") - (char == ")")
        if char == separator and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    return parts + [text[start:]]


def _basis(entry):
    kind, _, args = entry.strip().partition(":")
    if kind not in KINDS:
        raise ValueError(f"unknown basis kind {kind!r}")
    return KINDS[kind](args)


def parse_bases(text):
    """Read a ``--bases`` option: name (``None`` for the unnamed entry) -> Basis.

    Raises ParameterError naming the entry it cannot read.
    """
    out, entries = {}, {}
    for entry in _split(text, ","):
        match = _NAMED.fullmatch(entry)
        name, spec = (match.group(1), match.group(2)) if match else (None, entry)
        if name in out:
            which = f"the function {name!r}" if name else "the functions not named (entries without NAME=)"
            raise ParameterError(f"The '--bases' option gives two bases for {which}: "
                                 f"{entries[name]!r} and {entry.strip()!r}.")
        entries[name] = entry.strip()
        try:
            out[name] = _basis(spec)
        except (ValueError, ParameterError) as err:  # ParameterError: the basis' own checks
            raise ParameterError(f"The '--bases' option cannot read {entry.strip()!r}: "
                                 f"{str(err).rstrip('.')}. {_GRAMMAR}") from None
    return out


def resolve_bases(parsed, spec):
    """The ``bases`` dict for :func:`funcnets.fit`: every learned function and given family of ``spec``."""
    families = spec.families()
    lone = [name for name, (family, _) in spec.given.items() if family is None]
    known = list(spec.unknown) + list(families) + lone
    unknown = [name for name in parsed if name is not None and name not in known]
    if unknown:
        raise ParameterError(
            f"The '--bases' option names {', '.join(map(repr, unknown))}, which is not a learned "
            f"function or given family of '{spec.name}' (those are {', '.join(known) or 'none'}; "
            "'funcnets simplify' shows how the network's functions were replaced).")
    missing = [name for name in lone if name not in parsed]
    if missing:
        raise ParameterError(
            f"The '--bases' option must give the given function {missing[0]!r} its one basis "
            f"function, as in {missing[0]}=custom:sin(x).")
    default = parsed[None] if None in parsed else parse_bases(DEFAULT_BASIS)[None]
    bases = {name: parsed.get(name, default) for name in spec.unknown}
    for family, members in families.items():
        size = len(members)
        bases[family] = parsed[family] if family in parsed else BSpline(
            size, degree=min(FAMILY_DEGREE, size - 1))
    return {**bases, **{name: parsed[name] for name in lone}}


# ------------------------------------------------------------------ data files
def read_columns(path):
    """The columns of a CSV/TXT file whose first line names them: name -> values, in file order.

    The numbers are read by :func:`funcnets.files.read_points` (its messages
    name the file and the line); the header line by the same field splitting.
    """
    extension = os.path.splitext(os.fspath(path))[1].lower()
    if extension not in (".csv", ".txt"):
        raise FileFormatError(
            f"Cannot read columns from {path}: give a .csv or .txt file whose first line names the "
            f"columns. Got the extension {extension or '(none)'!r}.")
    values = read_points(path)
    number, names = _header(path)
    if len(names) > MAX_COLUMNS:
        raise FileFormatError(
            f"{path}, line {number}: the header names {len(names)} columns; funcnets reads at most "
            f"{MAX_COLUMNS} (a limit, see docs/files.md).")
    if not _is_header(names):
        raise FileFormatError(
            f"{path}, line {number}: the first line must name the columns (x,y,z), not hold numbers.")
    if len(names) != values.shape[1]:
        raise FileFormatError(
            f"{path}, line {number}: the header names {len(names)} columns, the rows hold "
            f"{values.shape[1]}. Fix the header.")
    repeated = sorted(n for n, count in Counter(names).items() if count > 1)  # linear in the header
    if repeated:
        raise FileFormatError(f"{path}, line {number}: the column {repeated[0]!r} is named twice.")
    return {name: values[:, j] for j, name in enumerate(names)}


def _header(path):
    """``(line number, fields)`` of the first line that is not blank or a comment."""
    with open(path, encoding="utf-8-sig") as handle:
        for number, line in enumerate(handle, start=1):
            rows = _data_lines([line.rstrip("\r\n")])
            if rows:
                return number, rows[0][1]
    raise FileFormatError(f"{path} holds no header line.")  # pragma: no cover - read_points refused it


def check_columns(columns, path, needed, allowed, spec_name):
    """Refuse a file whose columns miss one of ``needed`` or hold one not in ``allowed``."""
    missing = [n for n in needed if n not in columns]
    extra = [n for n in columns if n not in allowed]
    if missing:
        raise DataError(
            f"{path} lacks the column{'s' if len(missing) > 1 else ''} {', '.join(map(repr, missing))} "
            f"of '{spec_name}' (its header names {', '.join(columns)}; the network needs "
            f"{', '.join(needed)}).")
    if extra:
        raise DataError(
            f"{path} has the column{'s' if len(extra) > 1 else ''} {', '.join(map(repr, extra))}, "
            f"which '{spec_name}' does not know (its columns are {', '.join(allowed)}). Remove or "
            "rename it.")


# ------------------------------------------------------------------ the command
def _method(text):
    if text not in METHODS:
        raise ParameterError(
            f"The '--method' option of fit must be one of {', '.join(METHODS)}. Got {text!r} instead.")
    return text


def _fit(args):
    method, penalty = _method(args.method), gcv_or_weight(args.penalty, "--penalty", "fit")
    parsed = parse_bases(args.bases) if args.bases else {}
    if args.output:
        check_writable(args.output)
    simplification = simplify(Network.load(args.network))
    spec = ModelSpec.coerce(simplification)  # what fit(simplification) learns, also when nothing applied
    bases = resolve_bases(parsed, spec)
    columns = read_columns(args.data)
    names = list(spec.inputs) + list(spec.outputs)
    check_columns(columns, args.data, names, names, spec.name)
    fitted = fit(spec, columns, bases=bases, method=method, penalty=penalty)
    steps = ", ".join(step.theorem for step in simplification.steps) or "no theorem applies"
    print(f"fitted '{spec.name}' to {len(columns[names[0]])} rows of {args.data} (simplified: {steps})")
    print(summary(fitted))
    if args.output:
        atomic_write(args.output, fitted.to_json(indent=1) + "\n")
        print(f"wrote {args.output}")
    return 0


def summary(fitted):
    """A few lines on a fitted network: functions, constants, errors and the solver."""
    lines = ["learned functions:"] + [f"  {name}(x) = {_shown(fitted, name, expr)}"
                                      for name, expr in fitted.functions.items()]
    if len(lines) == 1:
        lines[0] += " none"
    constants = list(fitted.spec.constants)
    if constants:
        lines.append("constants:")
        values = [fitted.coefficients(c) for c in constants]
        if len(constants) <= SHOWN_CONSTANTS:
            lines += [f"  {c} = {_number(v)}" for c, v in zip(constants, values)]
        else:
            every = np.concatenate([np.ravel(v) for v in values])
            lines.append(f"  {len(constants)} ({constants[0]} .. {constants[-1]}) in "
                         f"[{_number(every.min())}, {_number(every.max())}]")
    lines.append("training errors:")
    for output, err in fitted.training_errors.items():
        lines.append(f"  {error_line(output, err)}" + (" (of the residual)" if err.get("residual") else ""))
    lines += _solver_lines(fitted)
    return "\n".join(lines)


def error_line(output, err):
    """``z: rmse .. mae .. max ..`` for an :func:`~funcnets.learn.fitted.error_summary`."""
    return f"{output}: rmse {err['rmse']:.3g}  mae {err['mae']:.3g}  max {err['max']:.3g}"


def _solver_lines(fitted):
    d = fitted.diagnostics
    extra = [f"{key} {d[key]:.3g}" for key in ("condition", "penalty", "gcv", "edf")
             if key in d and np.isfinite(d[key])]
    lines = [f"solver: {d['method']} ({d['solver']}), rank {d['rank']} of {d['n_coefficients']} "
             f"coefficients, {d['n_equations']} equations" + "".join(f", {e}" for e in extra)]
    constraints = [sympy_text(c) for c in fitted.spec.constraints]
    if constraints:
        gauge = [f"{k} = {_number(v)}" for k, v in d.get("gauge", {}).items()]
        lines.append(f"uniqueness constraints: {', '.join(constraints)}"
                     + (f" at {', '.join(gauge)}" if gauge else ""))
    return lines


def sympy_text(relation):
    """``lhs = rhs`` for a sympy equation (``expr = 0`` for an expression)."""
    import sympy

    lhs, rhs = (relation.lhs, relation.rhs) if isinstance(relation, sympy.Equality) else (relation, 0)
    return f"{sympy.sstr(lhs)} = {sympy.sstr(rhs)}"


def _shown(fitted, name, expr):
    import sympy

    text = sympy.sstr(sympy.N(expr, 6))
    if len(text) <= SHOWN_FORMULA:
        return text
    basis, coef = fitted.bases[name], fitted.coefficients(name)
    lo, hi = basis.domain
    return (f"{basis!r} on [{lo:.6g}, {hi:.6g}], coefficients in [{_number(coef.min())}, "
            f"{_number(coef.max())}] (fitted.coefficients({name!r}))")


def _number(value):
    value = np.asarray(value, dtype=float)
    return f"{float(value):.6g}" if value.ndim == 0 else np.array2string(value, precision=6)
