"""Declared fields of funcnets files: every field has a type and a range, checked after parsing.

In the spirit of scikit-learn's parameter constraints (``sklearn.utils._param_validation``):
a file kind declares its fields once, as a :class:`Record` of fields, and
:func:`check_file` checks the parsed JSON against it before anything is built
from it, so nothing in a file reaches ``int()``, ``float()`` or numpy unchecked.
A refusal is a FileFormatError that names the file, the field's path and what
the field may hold:

>>> SIGNS = Record({"output_signs": Map(Choice(1, -1))})
>>> check_file({"output_signs": {"z": 1}}, SIGNS, "The fitted-network JSON")
{'output_signs': {'z': 1}}
>>> check_file({"output_signs": {"z": 7}}, SIGNS, "The fitted-network JSON")
Traceback (most recent call last):
...
funcnets.errors.FileFormatError: The fitted-network JSON's field 'output_signs.z' must be one of 1, -1. Got 7.

The fixed limits (:data:`LIMITS` of :mod:`funcnets._validation`) are listed in
docs/files.md, "What a file's fields may hold".
"""

import abc
import math

from ._validation import MAX_NAME, MAX_TEXT
from .errors import FileFormatError

__all__ = ["Field", "Int", "Number", "Text", "Flag", "Choice", "Seq", "Map", "Record", "AnyOf",
           "Numbers", "check_file", "REAL"]

_SHOWN = 40
_NOTHING = object()


class _Refused(Exception):
    """A field failed its declaration: ``path`` and what it must hold."""

    def __init__(self, path, wanted, value):
        super().__init__(path)
        self.path, self.wanted, self.value = path, wanted, value


class Field(abc.ABC):
    """A declared field: ``check(value, path)`` returns ``value`` or refuses it.

    ``null=True`` also accepts JSON ``null``.
    """

    def __init__(self, null=False):
        self.null = null

    def check(self, value, path):
        if value is None and self.null:
            return None
        if not self.accepts(value):
            raise _Refused(path, self.describe() + (" (or null)" if self.null else ""), value)
        return self.inner(value, path)

    @abc.abstractmethod
    def accepts(self, value):
        """Whether ``value`` has the declared type and range (containers: the container itself)."""

    def inner(self, value, path):
        """Check what a container holds; ``value`` itself for a scalar."""
        return value

    @abc.abstractmethod
    def describe(self):
        """What the field must be, for the message ("an integer in [1, 100000]")."""


def _is_int(value):
    return isinstance(value, int) and not isinstance(value, bool)


def _is_real(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class Int(Field):
    """A JSON integer in ``[lo, hi]`` (never a bool, never a float)."""

    def __init__(self, lo, hi, null=False):
        super().__init__(null)
        self.lo, self.hi = lo, hi

    def accepts(self, value):
        return _is_int(value) and self.lo <= value <= self.hi

    def describe(self):
        return f"an integer in [{self.lo}, {self.hi}]"


class Number(Field):
    """A finite JSON number, optionally ``>= lo`` (``> 0`` with ``positive=True``)."""

    def __init__(self, lo=None, positive=False, null=False):
        super().__init__(null)
        self.lo, self.positive = lo, positive

    def accepts(self, value):
        if not _is_real(value) or not math.isfinite(value):
            return False
        return (self.lo is None or value >= self.lo) and (not self.positive or value > 0)

    def describe(self):
        bound = " > 0" if self.positive else f" >= {self.lo}" if self.lo is not None else ""
        return f"a finite number{bound}"


class Text(Field):
    """A string of at most ``max_len`` characters, with no NUL character."""

    def __init__(self, max_len=MAX_TEXT, null=False):
        super().__init__(null)
        self.max_len = max_len

    def accepts(self, value):
        return isinstance(value, str) and len(value) <= self.max_len and "\x00" not in value

    def describe(self):
        return f"a string of at most {self.max_len} characters without NUL"


class Flag(Field):
    """``true`` or ``false``."""

    def accepts(self, value):
        return isinstance(value, bool)

    def describe(self):
        return "true or false"


class Choice(Field):
    """One of ``values``; numbers compare by value but a bool is never a number."""

    def __init__(self, *values, null=False):
        super().__init__(null)
        self.values = values

    def accepts(self, value):
        if isinstance(value, bool) or isinstance(value, (list, dict)):
            return False
        return any(type(value) is type(v) or (_is_real(value) and _is_real(v)) for v in self.values
                   if value == v)

    def describe(self):
        return "one of " + ", ".join(map(repr, self.values))


class AnyOf(Field):
    """A value that one of ``fields`` accepts (the first that does checks it)."""

    def __init__(self, *fields, null=False):
        super().__init__(null)
        self.fields = fields

    def accepts(self, value):
        return any(f.accepts(value) or (value is None and f.null) for f in self.fields)

    def inner(self, value, path):
        field = next(f for f in self.fields if f.accepts(value) or (value is None and f.null))
        return field.check(value, path)

    def describe(self):
        return " or ".join(f.describe() for f in self.fields)


class Seq(Field):
    """A JSON array of ``item`` fields: exactly ``length`` of them, or at most ``max_len``.

    A tuple of fields as ``item`` declares the array position by position (its length).
    """

    def __init__(self, item, length=None, max_len=None, null=False):
        super().__init__(null)
        length = len(item) if isinstance(item, tuple) else length
        self.item, self.length, self.max_len = item, length, max_len

    def accepts(self, value):
        return isinstance(value, list) and (self.length is None or len(value) == self.length) and (
            self.max_len is None or len(value) <= self.max_len)

    def inner(self, value, path):
        items = self.item if isinstance(self.item, tuple) else (self.item,) * len(value)
        return [item.check(v, f"{path}[{i}]") for i, (item, v) in enumerate(zip(items, value))]

    def describe(self):
        if isinstance(self.item, tuple):
            return f"an array of {self.length} items: " + ", then ".join(
                f.describe() + (" (or null)" if f.null else "") for f in self.item)
        count = f"{self.length} " if self.length is not None else ""
        most = f" (at most {self.max_len})" if self.max_len is not None else ""
        return f"an array of {count}items{most}, each {self.item.describe()}"


class Map(Field):
    """A JSON object from names (at most :data:`MAX_NAME` characters) to ``value`` fields."""

    def __init__(self, value, null=False):
        super().__init__(null)
        self.value, self.key = value, Text(MAX_NAME)

    def accepts(self, value):
        return isinstance(value, dict)

    def inner(self, value, path):
        for key in value:
            self.key.check(key, f"{path} (a key)")
        return {k: self.value.check(v, _join(path, k)) for k, v in value.items()}

    def describe(self):
        return f"a JSON object mapping names to {self.value.describe()}"


class Record(Field):
    """A JSON object with declared ``fields`` (name -> Field); ``required`` must be present.

    Fields it does not declare are kept as they are (a later release may add
    some); nothing funcnets reads is undeclared.
    """

    def __init__(self, fields, required=(), null=False):
        super().__init__(null)
        self.fields, self.required = fields, tuple(required)

    def accepts(self, value):
        return isinstance(value, dict)

    def inner(self, value, path):
        missing = [k for k in self.required if k not in value]
        if missing:
            raise _Refused(_join(path, missing[0]), "present", _MISSING)
        out = dict(value)
        for key, field in self.fields.items():
            if key in value:
                out[key] = field.check(value[key], _join(path, key))
        return out

    def describe(self):
        return "a JSON object"


class Numbers(Field):
    """A rectangular array of finite JSON numbers, nested ``ndim`` deep (one of ``ndim`` if a tuple).

    Checked by walking the lists, linear in their size, before numpy sees them;
    ``max_side`` bounds each dimension.
    """

    def __init__(self, ndim, max_side=None, null=False):
        super().__init__(null)
        self.ndims = ndim if isinstance(ndim, tuple) else (ndim,)
        self.max_side = max_side

    def accepts(self, value):
        return isinstance(value, list)

    def inner(self, value, path):
        shape = _shape(value)
        if len(shape) not in self.ndims:
            raise _Refused(path, self.describe(), _Shape(shape))
        if self.max_side is not None and max(shape) > self.max_side:
            raise _Refused(path, self.describe(), _Shape(shape))
        level = [value]
        for depth, side in enumerate(shape):
            last = depth == len(shape) - 1
            for row in level:
                if not isinstance(row, list) or len(row) != side:
                    raise _Refused(path, f"{self.describe()} (rectangular)", _Shape(shape, ragged=True))
                if last and not all(_is_real(v) and math.isfinite(v) for v in row):
                    bad = next(v for v in row if not (_is_real(v) and math.isfinite(v)))
                    raise _Refused(path, self.describe(), _Shape(shape, holding=bad))
            if not last:
                level = [item for row in level for item in row]
        return value

    def describe(self):
        dims = " or ".join(map(str, self.ndims))
        side = f", at most {self.max_side} a side" if self.max_side is not None else ""
        return f"a {dims}-dimensional array of finite numbers{side}"


def _shape(value):
    """The shape a nested list claims along its first items (checked row by row after)."""
    shape = []
    while isinstance(value, list):
        shape.append(len(value))
        if not value:
            break
        value = value[0]
    return tuple(shape)


class _Shape:
    """How an array field is shown in a message: its shape, or the entry that is not a finite number."""

    def __init__(self, shape, ragged=False, holding=_NOTHING):
        self.text = "a ragged array" if ragged else f"an array of shape {shape}"
        if holding is not _NOTHING:
            self.text += f" holding {holding!r:.40}"

    def __repr__(self):
        return self.text


class _Missing:
    def __repr__(self):
        return "nothing (the field is missing)"


_MISSING = _Missing()

class _Elsewhere(Field):
    """Any value: a field whose reader checks it and names it better (a network file's records)."""

    def accepts(self, value):
        return True

    def describe(self):
        return "anything"


ELSEWHERE = _Elsewhere()

#: A number as :func:`funcnets._io.jsonable` writes it: finite, ``"inf"``, ``"-inf"`` or null (NaN).
REAL = AnyOf(Number(), Choice("inf", "-inf"), null=True)


def _join(path, key):
    return f"{path}.{key}" if path else str(key)


def _shown(value):
    if isinstance(value, (_Shape, _Missing)):
        return repr(value)
    if isinstance(value, (list, dict)):
        return f"a JSON {'array' if isinstance(value, list) else 'object'} of {len(value)} items"
    text = repr(value)
    return text if len(text) <= _SHOWN else text[:_SHOWN - 3] + "..."


def check_file(data, record, what):
    """``data`` checked against ``record``; FileFormatError naming ``what`` and the field if not.

    ``what`` is the file as messages name it ("The B-spline surface file").
    """
    try:
        if not isinstance(data, dict):
            raise _Refused("", "a JSON object", data)
        return record.check(data, "")
    except _Refused as refused:
        if not refused.path:
            raise FileFormatError(f"{what} must be a JSON object. Got {type(data).__name__}.") from None
        got = "Got " + _shown(refused.value) if refused.value is not _MISSING else "It is missing"
        raise FileFormatError(
            f"{what}'s field {refused.path!r} must be {refused.wanted}. {got}.") from None
