"""Small helpers that validate parameters with messages in one format."""

import numbers

from .errors import ParameterError

__all__ = ["check_int", "check_choice", "check_json_fields", "is_complex", "LIMITS"]

#: Functions of one basis (B-splines, polynomial terms, Fourier terms) and control points of a
#: B-spline per direction: a knot vector of this length is 800 kB.
MAX_BASIS = 100_000
#: Polynomial degree of a B-spline (basis, curve, surface); CAD systems stop far below.
MAX_DEGREE = 32
#: Characters of a name (unit, function, output, key of a file's object).
MAX_NAME = 1000
#: Characters of any other string field of a file.
MAX_TEXT = 1_000_000
#: Highest file version any funcnets file may declare (versions are small integers).
MAX_VERSION = 1000
#: Columns a CSV/TXT header may name, and bytes of a PLY header.
MAX_COLUMNS = 10_000
MAX_PLY_HEADER = 1 << 20
#: The fixed limits, by name (docs/files.md lists them).
LIMITS = {"MAX_BASIS": MAX_BASIS, "MAX_DEGREE": MAX_DEGREE, "MAX_NAME": MAX_NAME, "MAX_TEXT": MAX_TEXT,
          "MAX_VERSION": MAX_VERSION, "MAX_COLUMNS": MAX_COLUMNS, "MAX_PLY_HEADER": MAX_PLY_HEADER}

_JSON_KIND = {dict: "object", list: "array", str: "string"}


def check_int(value, name, owner, minimum=None, maximum=None, limit=None):
    """Return ``value`` as an int, or raise ParameterError in the standard format.

    ``limit`` is a safety bound (one of :data:`LIMITS`) rather than part of the
    parameter's meaning: a value above it is refused with a message that says so.

    >>> check_int(3, "degree", "BSpline", minimum=0)
    3
    >>> check_int(-1, "degree", "BSpline", minimum=0)
    Traceback (most recent call last):
    ...
    funcnets.errors.ParameterError: The 'degree' parameter of BSpline must be an int >= 0. Got -1 instead.
    >>> check_int(100000, "degree", "BSpline", minimum=0, limit=MAX_DEGREE)
    Traceback (most recent call last):
    ...
    funcnets.errors.ParameterError: The 'degree' parameter of BSpline must be an int <= 32 (a limit of funcnets, see docs/files.md). Got 100000 instead.
    """
    bound = ""
    if minimum is not None and maximum is not None:
        bound = f" in [{minimum}, {maximum}]"
    elif minimum is not None:
        bound = f" >= {minimum}"
    elif maximum is not None:
        bound = f" <= {maximum}"
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if ok and minimum is not None and value < minimum:
        ok = False
    if ok and maximum is not None and value > maximum:
        ok = False
    if not ok:
        raise ParameterError(
            f"The '{name}' parameter of {owner} must be an int{bound}. Got {value!r:.60} instead."
        )
    if limit is not None and value > limit:
        raise ParameterError(
            f"The '{name}' parameter of {owner} must be an int <= {limit} (a limit of funcnets, see "
            f"docs/files.md). Got {value!r:.60} instead."
        )
    return int(value)


def check_choice(value, name, owner, choices):
    """Return ``value`` if it is one of ``choices``, else raise ParameterError."""
    if value not in choices:
        listed = ", ".join(repr(c) for c in choices)
        raise ParameterError(
            f"The '{name}' parameter of {owner} must be one of {listed}. Got {value!r} instead."
        )
    return value


def check_json_fields(data, fields, what):
    """Raise FileFormatError unless ``data`` has every field of ``fields`` with its JSON type.

    >>> check_json_fields({"a": []}, {"a": list}, "The file")
    >>> check_json_fields({"a": 3}, {"a": list}, "The file")
    Traceback (most recent call last):
    ...
    funcnets.errors.FileFormatError: The file's field 'a' must be a JSON array. Got int.
    """
    from .errors import FileFormatError

    if not isinstance(data, dict):
        raise FileFormatError(f"{what} must be a JSON object. Got {type(data).__name__}.")
    for key, kind in fields.items():
        if key not in data:
            raise FileFormatError(f"{what} lacks the field {key!r}.")
        if not isinstance(data[key], kind):
            raise FileFormatError(
                f"{what}'s field {key!r} must be a JSON {_JSON_KIND[kind]}. Got {type(data[key]).__name__}."
            )


def is_complex(values):
    """Whether ``values`` is a complex array (or holds complex numbers); False if numpy cannot read it.

    >>> is_complex([1.0, 2j]), is_complex([1.0, 2.0]), is_complex([[1.0], [1.0, 2.0]])
    (True, False, False)
    """
    import numpy as np

    try:
        return bool(np.iscomplexobj(values))
    except (TypeError, ValueError):  # ragged: refused with its own message
        return False
