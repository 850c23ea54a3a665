"""Small helpers that validate parameters with messages in one format."""

import numbers

from .errors import ParameterError
from .errors import FileFormatError
from .errors import DataError

__all__ = ["is_number", "check_int", "check_choice", "check_json_fields", "is_complex", "check_weights", "WeightTally",
           "LIMITS"]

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


def is_number(text):
    """Whether ``text`` reads as a number (``float``): a data field, or a negative number among options.

    >>> is_number("-1.5e3"), is_number("x")
    (True, False)
    """
    try:
        float(text)
    except ValueError:
        return False
    return True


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


class WeightTally(dict):
    """What is wrong with weights, counted so that chunks add up: the one check of every learner.

    ``WeightTally.of(w)`` counts the entries of one array (or chunk) that are
    not finite or negative (``bad``), those that are 0 (``zero``) and all of
    them (``n``), and remembers the first bad entry; tallies of consecutive
    chunks add with ``+`` (the first bad entry's index counts from the start of
    the first), so a streamed fit checks chunk by chunk what
    :func:`check_weights` checks at once.  :meth:`check` raises the error that
    names the defect.

    >>> import numpy as np
    >>> tally = WeightTally.of(np.array([1.0, 0.0])) + WeightTally.of(np.array([1.0, -2.0]))
    >>> tally["bad"], tally["zero"], tally["n"], tally["first"]
    (1, 1, 4, (3, -2.0))
    >>> tally.check("fit", "sample")
    Traceback (most recent call last):
    ...
    funcnets.errors.DataError: The 'weights' parameter of fit must be finite and nonnegative: 1 of the 4 are not (the first at index 3: -2). Give each sample a weight >= 0 (0 leaves it out).
    """

    @classmethod
    def of(cls, w):
        """The tally of one float array ``w``."""
        import numpy as np

        bad = ~(np.isfinite(w) & (w >= 0))
        first = None
        if np.any(bad):
            index = tuple(int(k) for k in np.argwhere(bad)[0])
            first = (index[0] if len(index) == 1 else index, float(w[index]))
        return cls(bad=int(bad.sum()), zero=int(np.sum(w == 0)), n=int(w.size), first=first)

    def __add__(self, other):
        first = self["first"]
        if first is None and other["first"] is not None:
            where, value = other["first"]
            first = (where + self["n"] if isinstance(where, int) else where, value)
        return WeightTally(bad=self["bad"] + other["bad"], zero=self["zero"] + other["zero"],
                           n=self["n"] + other["n"], first=first)

    def check(self, owner, per, whole=True):
        """Raise DataError if a weight is not finite or negative, or (``whole`` data) if every one is 0."""
        if self["bad"]:
            where, value = self["first"]
            raise DataError(
                f"The 'weights' parameter of {owner} must be finite and nonnegative: {self['bad']} of "
                f"the {self['n']} are not (the first at index {where}: {value:g}). Give each {per} a "
                "weight >= 0 (0 leaves it out).")
        if whole and self["n"] and self["zero"] == self["n"]:
            raise DataError(
                f"The 'weights' parameter of {owner} is all zero: no {per} enters the fit. Give the "
                f"{self['n']} {per}s positive weights (0 leaves a {per} out).")


def check_weights(weights, shape, owner, per="sample", whole=True):
    """``weights`` as a float array of ``shape``: finite, nonnegative, not all zero (None stays None).

    The one check of per-sample weights for every learner (``fn.fit``, the
    streamed fit, ``fit_surface``, ``fit_curve``, the tensor solvers); the
    error is a :class:`~funcnets.errors.DataError` that names ``owner``, the
    expected shape and the first offending entry.  ``whole=False`` checks one
    chunk of the data, which may weigh all its samples 0.

    >>> check_weights([1, 2], (2,), "fit")
    array([1., 2.])
    >>> check_weights([1, 2], (3,), "fit_surface", per="point")
    Traceback (most recent call last):
    ...
    funcnets.errors.DataError: The 'weights' parameter of fit_surface must be one number per point, shape (3,). Got shape (2,) instead.
    """
    if weights is None:
        return None
    import numpy as np

    shape = tuple(int(k) for k in shape)
    if isinstance(weights, (dict, str, bytes)) or is_complex(weights):
        raise DataError(
            f"The 'weights' parameter of {owner} must be numbers, one per {per} (shape {shape}). Got "
            f"{type(weights).__name__} {str(weights)[:40]!r} instead.")
    try:
        w = np.asarray(weights, dtype=float)
    except (TypeError, ValueError):
        raise DataError(
            f"The 'weights' parameter of {owner} must be numbers, one per {per} (shape {shape}). Got "
            f"{type(weights).__name__} {str(weights)[:40]!r} instead.") from None
    if w.shape != shape:
        raise DataError(
            f"The 'weights' parameter of {owner} must be one number per {per}, shape {shape}. Got "
            f"shape {w.shape} instead.")
    WeightTally.of(w).check(owner, per, whole)
    return w
