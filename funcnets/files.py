"""Files funcnets writes and reads: atomic writes and point-cloud readers.

The public module of both: the atomic writes and the JSON parser live in
``funcnets._io`` (every stage imports them from there), the point readers in
:mod:`funcnets.surface.pointfiles` (the surface stage reads point clouds).

Writing
-------
Every file funcnets saves (networks, fitted models, surfaces, tables,
pictures) goes through :func:`atomic_write` or :func:`atomic_open`.  The data
go to a temporary file in the target's directory, which is flushed and
``fsync``-ed and then moved over the target with :func:`os.replace` (an atomic
rename on POSIX and Windows).  So a run that is interrupted, by an exception,
Ctrl-C or a ``kill -9``, leaves either the previous file or the new one, never
a truncated mix; on an exception the temporary file is removed.  The
temporary file is created with the permissions the target will have (those
of the file it replaces, or those ``open()`` gives a new file under the
current umask), so they are never wider than the target's.

>>> import os, tempfile
>>> tmp = tempfile.TemporaryDirectory()
>>> folder = tmp.name
>>> path = os.path.join(folder, "net.json")
>>> atomic_write(path, '{"name": "demo"}')
>>> open(path, encoding="utf-8").read()
'{"name": "demo"}'
>>> try:
...     with atomic_open(path) as handle:
...         _ = handle.write("half a fi")
...         raise RuntimeError("interrupted")
... except RuntimeError:
...     pass
>>> open(path, encoding="utf-8").read()          # the previous file is intact
'{"name": "demo"}'
>>> sorted(os.listdir(folder))                   # and no temporary file is left
['net.json']

Reading
-------
:func:`read_points` reads a cloud of points into an ``(n, d)`` float array
from delimited text (``.csv``, ``.txt``), from ``.xyz`` files and from NumPy
``.npy`` files; with the optional extras, from PLY (``.ply``, extra ``ply``)
and LAS/LAZ (``.las``, ``.laz``, extra ``las``) files.  Malformed files raise
:class:`~funcnets.errors.FileFormatError` naming the file and the line (or
the field):

>>> path = os.path.join(folder, "points.csv")
>>> atomic_write(path, "x,y,z\\n0,0,1\\n1,0,2\\n0,1,abc\\n")
>>> try:
...     read_points(path)
... except FileFormatError as err:
...     print(str(err).replace(folder + os.sep, ""))
points.csv, line 4: 'abc' is not a number. Fix or remove the line.
>>> tmp.cleanup()
"""

from ._io import atomic_open, atomic_write, parse_json
from .errors import FileFormatError  # noqa: F401  (the examples above use it)
from .surface.pointfiles import POINT_FORMATS, open_points, point_files, read_points

__all__ = ["atomic_write", "atomic_open", "read_points", "open_points", "point_files", "parse_json",
           "POINT_FORMATS"]
