"""The low-level files of funcnets: atomic writes and the JSON of its files.

What :mod:`funcnets.files` documents as "Writing" (:func:`atomic_write`,
:func:`atomic_open`) and the one JSON parser of funcnets files
(:func:`parse_json`).  Every stage imports them from here; the public module
is :mod:`funcnets.files`, which also has the point readers.
"""

import contextlib
import errno
import io
import os

from ._validation import check_choice
from .errors import FileFormatError, ParameterError
from ._fields import check_file
from ._schemas import spline_file

__all__ = ["atomic_write", "atomic_open", "parse_json"]

#: Random names tried for the temporary file before giving up (a clash is already unlikely).
_TEMPORARY_ATTEMPTS = 100


def atomic_write(path, data):
    """Write ``data`` to ``path`` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The file to create or replace.  Its directory must exist.  When
        ``path`` is a symbolic link, the file it points to is replaced.
    data : str or bytes
        A ``str`` is written as UTF-8 text, exactly (no newline translation);
        ``bytes`` (or ``bytearray``, ``memoryview``) are written as they are.

    Raises
    ------
    ParameterError
        If ``data`` is neither text nor bytes.
    OSError
        If the directory does not exist or is not writable (the error names
        ``path``); the target is then untouched.

    Examples
    --------
    >>> import os, tempfile
    >>> tmp = tempfile.TemporaryDirectory()
    >>> path = os.path.join(tmp.name, "table.txt")
    >>> atomic_write(path, "x y\\n1 2\\n")
    >>> atomic_write(path, b"\\x00\\x01")
    >>> open(path, "rb").read()
    b'\\x00\\x01'
    >>> tmp.cleanup()
    """
    if isinstance(data, str):
        data = data.encode("utf-8")
    elif not isinstance(data, (bytes, bytearray, memoryview)):
        raise ParameterError(
            "The 'data' parameter of atomic_write must be a str or bytes. "
            f"Got {type(data).__name__} instead."
        )
    with atomic_open(path, "wb") as handle:
        handle.write(data)


@contextlib.contextmanager
def atomic_open(path, mode="w", encoding="utf-8"):
    """Open a temporary file that replaces ``path`` when the block ends cleanly.

    Use it for writers that stream into a file object, such as
    ``figure.savefig(handle)`` or ``numpy.save(handle, array)``.  When the
    ``with`` block raises (any exception, ``KeyboardInterrupt`` included), the
    temporary file is removed and ``path`` keeps its previous content.  A
    ``path`` that is not a regular file (``/dev/null``, a FIFO) is written
    through, never replaced.

    Parameters
    ----------
    path : str or os.PathLike
        The file to create or replace.
    mode : {"w", "wt", "wb"}
        Text (UTF-8 by default) or binary.
    encoding : str
        The text encoding (ignored in binary mode).

    Examples
    --------
    >>> import os, tempfile, numpy as np
    >>> tmp = tempfile.TemporaryDirectory()
    >>> path = os.path.join(tmp.name, "points.npy")
    >>> with atomic_open(path, "wb") as handle:
    ...     np.save(handle, np.zeros((2, 3)))
    >>> np.load(path).shape
    (2, 3)
    >>> tmp.cleanup()
    """
    check_choice(mode, "mode", "atomic_open", ("w", "wt", "wb"))
    target = os.path.realpath(os.fspath(path))
    if _is_special(target):  # /dev/null, a FIFO, a terminal: written through, never replaced
        with open(target, "wb" if mode == "wb" else "w",
                  **({} if mode == "wb" else {"encoding": encoding, "newline": ""})) as handle:
            yield handle
        return
    directory = os.path.dirname(target)
    try:
        fd, temporary = _create_temporary(target)
    except OSError as err:  # name the file the caller asked for, not the temporary one
        raise type(err)(err.errno, err.strerror, os.fspath(path)) from None
    binary = None
    try:
        binary = os.fdopen(fd, "wb")  # from here on the file object owns (and closes) the descriptor
        handle = binary if mode == "wb" else io.TextIOWrapper(binary, encoding=encoding, newline="")
        with handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, target)
    except BaseException:
        with contextlib.suppress(OSError):  # once the file object has it, never os.close(fd): closed,
            binary.close() if binary else os.close(fd)  # the number may be a file another thread opened since
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise
    _fsync_directory(directory)


def _is_special(target):
    """Whether ``target`` exists and is not a regular file (a device, a FIFO, a socket)."""
    import stat

    try:
        mode = os.stat(target).st_mode
    except OSError:
        return False
    return not stat.S_ISREG(mode) and not stat.S_ISDIR(mode)


def _create_temporary(target):
    """Create the hidden temporary file ``.<name>.<random>.tmp`` beside ``target``.

    Returns ``(fd, path)``.  The file gets the permissions ``target`` must
    end up with, without reading or changing the process umask (changing it
    would race with other threads): when ``target`` exists, its mode (created
    as that mode less the umask, then set exactly with ``fchmod``, so never
    wider than the target's); else ``0o666``, less the umask as the kernel
    applies it, which is what ``open()`` gives a new file.
    """
    directory, name = os.path.split(target)
    try:
        keep = os.stat(target).st_mode & 0o7777
    except FileNotFoundError:
        keep = None
    flags = (os.O_WRONLY | os.O_CREAT | os.O_EXCL
             | getattr(os, "O_BINARY", 0) | getattr(os, "O_NOFOLLOW", 0))
    for _ in range(_TEMPORARY_ATTEMPTS):
        temporary = os.path.join(directory, f".{name}.{os.urandom(6).hex()}.tmp")
        try:
            fd = os.open(temporary, flags, 0o666 if keep is None else keep & 0o777)
        except FileExistsError:
            continue
        if keep is not None and hasattr(os, "fchmod"):
            try:
                os.fchmod(fd, keep)
            except BaseException:
                os.close(fd)
                with contextlib.suppress(OSError):
                    os.unlink(temporary)
                raise
        return fd, temporary
    raise FileExistsError(errno.EEXIST, "No free name for a temporary file", target)


def _fsync_directory(directory):
    """Make the rename durable (POSIX); a no-op where directories cannot be opened."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def decode_text(data, what):
    """``data`` (bytes) as UTF-8 text; FileFormatError naming ``what`` and the line if it is not UTF-8.

    >>> decode_text(b'{"name": "caf\\xc3\\xa9"}', "Network file")
    '{"name": "café"}'
    >>> decode_text(b'{"name":\\n "caf\\xe9"}', "Network file")
    Traceback (most recent call last):
    ...
    funcnets.errors.FileFormatError: Network file is not UTF-8 text (line 2, byte 14: 0xe9). Save it as UTF-8.
    """
    if isinstance(data, str):
        return data
    try:
        return bytes(data).decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        raise FileFormatError(
            f"{what} is not UTF-8 text (line {line}, byte {err.start}: 0x{data[err.start]:02x}). "
            "Save it as UTF-8.") from None


def read_text_file(path, what):
    """The UTF-8 text of the file ``path``; FileFormatError naming ``what`` if unreadable or not UTF-8."""
    try:
        with open(path, "rb") as handle:
            data = handle.read()
    except (OSError, ValueError) as err:  # ValueError: a NUL in the path
        reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        raise FileFormatError(f"Cannot read {what[0].lower() + what[1:]} '{os.fspath(path)}': {reason}.") from err
    return decode_text(data, f"{what} '{os.fspath(path)}'")


def parse_json(text, what):
    """Parse JSON ``text`` of a funcnets file; FileFormatError (naming ``what``) if it is not JSON.

    Bytes must be UTF-8 (:func:`decode_text`); an integer too long for Python
    to convert (more than 4300 digits) is refused as the JSON it is not.

    >>> parse_json('{"a": 1}', "Network file")
    {'a': 1}
    >>> parse_json('{"a": ', "Network file")
    Traceback (most recent call last):
    ...
    funcnets.errors.FileFormatError: Network file is not valid JSON (line 1, column 7: Expecting value); it may be truncated.
    """
    import json

    if isinstance(text, (bytes, bytearray, memoryview)):
        text = decode_text(text, what)
    if not isinstance(text, str):
        raise FileFormatError(f"{what} must be JSON text (str or bytes). Got {type(text).__name__}.")
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise FileFormatError(
            f"{what} is not valid JSON (line {err.lineno}, column {err.colno}: {err.msg}); "
            f"it may be truncated."
        ) from None
    except RecursionError:
        raise FileFormatError(f"{what} is not valid: its JSON is nested too deeply.") from None
    except ValueError:  # Python's int-string limit: a number of thousands of digits
        raise FileFormatError(
            f"{what} is not valid: it holds a number of more than 4300 digits, which no field "
            "of a funcnets file may hold.") from None


def jsonable(value):
    """``value`` with numpy scalars and arrays as plain Python, non-finite floats as text.

    >>> import numpy as np
    >>> jsonable({"a": np.float64(1.5), "b": np.arange(2), "c": float("inf")})
    {'a': 1.5, 'b': [0, 1], 'c': 'inf'}
    """
    import numpy as np

    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None if np.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def write_json(data, path=None):
    """JSON text of the dict ``data``; with ``path``, also written there (atomically)."""
    import json

    text = json.dumps(data)
    if path is not None:
        atomic_write(path, text + "\n")
    return text


def read_json_file(text_or_path, what):
    """The parsed JSON of ``text_or_path``: JSON text, or the path of a file holding it.

    ``what`` names the file in errors ("The B-spline surface file").
    """
    text = os.fspath(text_or_path) if isinstance(text_or_path, os.PathLike) else text_or_path
    if isinstance(text, (bytes, bytearray)):
        text = decode_text(text, what)
    if not isinstance(text, str):
        raise FileFormatError(f"{what} must be JSON text or a path. Got {type(text).__name__}.")
    if not text.lstrip().startswith("{"):
        if "\x00" in text:
            raise FileFormatError(f"{what}: {text[:40]!r} is neither JSON text (it does not start "
                                  "with '{') nor a path (it holds a NUL character).")
        text = read_text_file(text, what)
    return parse_json(text, what)


def check_spline_file(data, fmt, kind):
    """``data`` checked against the declared fields of a B-spline ``kind`` ("surface", "curve")
    file of format ``fmt``, version 1 (:data:`funcnets._fields` types, see docs/files.md);
    FileFormatError naming the field that is wrong."""
    if not isinstance(data, dict) or data.get("format") != fmt:
        raise FileFormatError(
            f"Not a funcnets B-spline {kind}: expected a JSON object with \"format\": \"{fmt}\".")
    what = f"The B-spline {kind} file"
    data = check_file(data, spline_file(kind), what)
    if data.get("version", 1) != 1:
        raise FileFormatError(
            f"{what} has version {data.get('version')!r}; this funcnets reads "
            "version 1. Upgrade funcnets to read it.")
    return data
