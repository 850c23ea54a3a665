"""Point-cloud files: read a cloud of points into an ``(n, d)`` float array.

:func:`read_points` reads delimited text (``.csv``, ``.txt``), ``.xyz`` files
and NumPy ``.npy`` files; with the optional extras, PLY (``.ply``, extra
``ply``), LAS/LAZ (``.las``, ``.laz``, extra ``las``) and GeoTIFF DEM
(``.tif``, ``.tiff``, extra ``gis``) files.  Malformed
files raise :class:`~funcnets.errors.FileFormatError` naming the file and the
line (or the field).  :func:`open_points` memory-maps a ``.npy`` file for the
streamed fits, :func:`point_files` lists the files of a folder or pattern.
The public module is :mod:`funcnets.files` (with the atomic writes).

Examples
--------
>>> import os, tempfile
>>> from funcnets.files import atomic_write
>>> tmp = tempfile.TemporaryDirectory()
>>> path = os.path.join(tmp.name, "points.csv")
>>> atomic_write(path, "x,y,z\\n0,0,1\\n1,0,2\\n")
>>> read_points(path).shape
(2, 3)
>>> tmp.cleanup()
"""

import contextlib
import importlib
import io
import math
import os
import re
import struct
import warnings

import numpy as np

from .._io import atomic_write  # noqa: F401  (the examples write their files with it)
from .._validation import MAX_PLY_HEADER, is_number as _is_number
from ..errors import DataError, FileFormatError, FuncNetError

__all__ = ["read_points", "open_points", "point_files", "POINT_FORMATS"]

_NPY_MAGIC = b"\x93NUMPY"

# ---------------------------------------------------------------- reading

#: Commas or semicolons (with any spaces around them), or runs of whitespace.
_SEPARATOR = re.compile(r"\s*[,;]\s*|\s+")
_SHOWN = 60


def read_points(path, dim=None):
    """Read a cloud of points from a file into an ``(n, d)`` float array.

    Formats, chosen by the extension (see :data:`POINT_FORMATS`):

    ``.csv``, ``.txt``
        One point a line, the coordinates separated by commas, semicolons or
        whitespace.  A first line of column names (``x,y,z``) is skipped;
        ``#`` starts a comment; blank lines are ignored; numbers may be
        quoted (``"1.5"``).
    ``.xyz``
        Whitespace-separated columns.  As in the XYZ format, the first line
        may hold the number of points; the line after it is then a free-text
        title unless it holds only numbers.  The count is checked.
    ``.npy``
        A 2-D numeric NumPy array saved with :func:`numpy.save` (no pickles).
    ``.ply``
        The ``x``, ``y``, ``z`` properties of the ``vertex`` element, ASCII or
        binary; other elements (faces) and properties (normals, colours) are
        ignored.  Needs plyfile: ``pip install 'funcnets[ply]'``.
    ``.las``, ``.laz``
        The x, y, z of every point record, scaled as laspy reports them (the
        stored integers times the header's scale plus its offset); other
        dimensions (intensity, classification) are ignored.  Needs laspy,
        and for LAZ a decompressor (lazrs): ``pip install 'funcnets[las]'``.
    ``.tif``, ``.tiff``
        A one-band raster of heights (a GeoTIFF DEM): one point per cell, its
        centre in the raster's map coordinates (its affine transform) and its
        value as z; no-data cells (the band's nodata value, its mask, NaN)
        are left out.  Needs rasterio: ``pip install 'funcnets[gis]'``
        (:mod:`funcnets.surface.geotiff` writes a fitted surface back).

    Parameters
    ----------
    path : str or os.PathLike
        The file to read.
    dim : int, optional
        The number of columns the caller needs (3 for x y z).  ``None``
        accepts any number of columns.

    Returns
    -------
    ndarray of shape (n, d), dtype float64

    Raises
    ------
    FileFormatError
        If the file cannot be read, has no points, has a row with another
        number of columns than the others, a token that is not a number, or a
        NaN or infinite value (the message names the file and the line); if a
        PLY file has no ``vertex`` element or no x, y or z, a PLY or LAS file
        is truncated or corrupt, or the library that reads it is missing (the
        message says which extra to install).
    DataError
        If the array has the wrong shape: not 2-D in a ``.npy`` file, or not
        ``dim`` columns.

    Examples
    --------
    >>> import os, tempfile
    >>> tmp = tempfile.TemporaryDirectory()
    >>> path = os.path.join(tmp.name, "cloud.xyz")
    >>> atomic_write(path, "2\\nscanned part\\n0 0 1\\n1 0.5 2\\n")
    >>> read_points(path, dim=3)
    array([[0. , 0. , 1. ],
           [1. , 0.5, 2. ]])
    >>> tmp.cleanup()
    """
    name = os.fspath(path)
    extension = os.path.splitext(name)[1].lower()
    reader = POINT_FORMATS.get(extension)
    if reader is None:
        known = ", ".join(sorted(POINT_FORMATS))
        raise FileFormatError(
            f"Cannot read points from {name}: unknown extension {extension or '(none)'!r}. "
            f"Use one of {known}."
        )
    try:
        with open(name, "rb") as handle:
            content = handle.read()
    except OSError as err:
        raise FileFormatError(f"Cannot read points from {name}: {err.strerror}.") from err
    points = reader(content, name)
    if dim is not None and points.shape[1] != dim:
        raise DataError(
            f"{name} has {points.shape[1]} columns per point; {dim} are needed. "
            f"Got points of shape {points.shape}."
        )
    return points


def open_points(path, chunk_rows=1 << 20):
    """Memory-map the ``(n, d)`` points of a ``.npy`` file, checked without loading them.

    The header is checked as :func:`read_points` checks it (a numeric 2-D
    array, no pickles); the values are checked for NaN and infinities
    ``chunk_rows`` rows at a time, so memory holds one chunk.  The returned
    read-only :class:`numpy.memmap` is what the streamed fits read
    (:mod:`funcnets.surface.stream`).

    Raises
    ------
    FileFormatError
        Not a readable ``.npy`` file, no points, or a NaN or infinite
        coordinate (the message names the row).
    DataError
        Not a 2-D array of real numbers.

    Examples
    --------
    >>> import os, tempfile, numpy as np
    >>> tmp = tempfile.TemporaryDirectory()
    >>> path = os.path.join(tmp.name, "cloud.npy")
    >>> np.save(path, np.arange(12.0).reshape(4, 3))
    >>> points = open_points(path)
    >>> type(points).__name__, points.shape
    ('memmap', (4, 3))
    >>> del points
    >>> tmp.cleanup()
    """
    name = os.fspath(path)
    try:
        with open(name, "rb") as handle:
            magic = handle.read(len(_NPY_MAGIC))
    except OSError as err:
        raise FileFormatError(f"Cannot read points from {name}: {err.strerror}.") from err
    if magic != _NPY_MAGIC:
        raise FileFormatError(f"{name} is not a NumPy .npy file (no .npy header).")
    try:
        array = np.load(name, mmap_mode="r", allow_pickle=False)
    except (ValueError, EOFError, OSError) as err:
        raise FileFormatError(f"{name} is not a readable .npy file ({err}). It may be truncated.") from err
    _check_npy_array(array, name)
    for lo in range(0, array.shape[0], chunk_rows):
        chunk = np.asarray(array[lo:lo + chunk_rows], dtype=np.float64)
        if not np.all(np.isfinite(chunk)):
            bad = np.argwhere(~np.isfinite(chunk))[0]
            raise FileFormatError(f"{name}, row {lo + bad[0]}: column {bad[1]} is {chunk[tuple(bad)]}; "
                                  f"all coordinates must be finite.")
    return array


def point_files(pattern):
    """The ``.npy`` files a folder holds or a glob pattern matches, sorted; else ``[pattern]``.

    A chunked point cloud is a folder (or a pattern such as
    ``"tiles/part-*.npy"``) of ``.npy`` files of equal column counts.

    >>> import os, tempfile, numpy as np
    >>> tmp = tempfile.TemporaryDirectory()
    >>> for k in (1, 0):
    ...     np.save(os.path.join(tmp.name, f"part{k}.npy"), np.zeros((2, 3)))
    >>> [os.path.basename(p) for p in point_files(tmp.name)]
    ['part0.npy', 'part1.npy']
    >>> tmp.cleanup()
    """
    import glob

    name = os.fspath(pattern)
    if os.path.isdir(name):
        found = sorted(glob.glob(os.path.join(glob.escape(name), "*.npy")))
        where = f"the folder {name}"
    elif glob.has_magic(name):
        found = sorted(glob.glob(name))
        where = f"the pattern {name!r}"
    else:
        return [name]
    if not found:
        raise FileFormatError(f"No .npy files in {where}. A chunked point cloud is a folder (or a "
                              "glob pattern) of .npy files of (n, d) points.")
    wrong = [f for f in found if not f.lower().endswith(".npy")]
    if wrong:
        raise FileFormatError(f"{wrong[0]} (matched by {where}) is not a .npy file; chunked point "
                              "clouds are read from .npy files only.")
    return found


def _read_delimited(content, name):
    """Parse ``.csv`` / ``.txt`` content: any of , ; or whitespace, optional header."""
    lines = _decode(content, name).splitlines()
    points = _fast_array(lines, separators=True)
    if points is not None:
        return points
    rows = _data_lines(lines)
    if rows and _is_header(rows[0][1]):
        rows = rows[1:]
    return _to_array(rows, name)


def _read_xyz(content, name):
    """Parse ``.xyz`` content: whitespace columns, optional count and title lines."""
    lines = _decode(content, name).splitlines()
    count = None
    start = 0
    tokens = lines[0].split() if lines else []
    if len(tokens) == 1 and re.fullmatch(r"\d+", tokens[0]):
        count = int(tokens[0])
        start = 1
        title = lines[1].split() if len(lines) > 1 else []
        if title and not all(_is_number(field) for field in title):
            start = 2
    points = _fast_array(lines[start:], separators=False)
    if points is None:
        rows = []
        for number, line in enumerate(lines[start:], start=start + 1):
            fields = line.split("#", 1)[0].split()
            if fields:
                rows.append((number, fields, line))
        points = _to_array(rows, name)
    if count is not None and count != len(points):
        raise FileFormatError(
            f"{name}, line 1: the file declares {count} points but holds {len(points)}. "
            "The file may be truncated; fix the count or the data."
        )
    return points


def _read_npy(content, name):
    """Load a ``.npy`` array without pickles and check it is 2-D, numeric and finite."""
    if not content.startswith(_NPY_MAGIC):
        raise FileFormatError(f"{name} is not a NumPy .npy file (no .npy header).")
    _check_npy_size(content, name)
    try:
        array = np.load(io.BytesIO(content), allow_pickle=False)
    except (ValueError, EOFError, OSError) as err:
        raise FileFormatError(
            f"{name} is not a readable .npy file ({err}). It may be truncated."
        ) from err
    _check_npy_array(array, name)
    return _require_finite(array.astype(np.float64), name, "row")


def _check_npy_size(content, name):
    """Refuse a ``.npy`` header that declares more data than the file holds, before numpy allocates it.

    Reading from memory, numpy allocates the declared shape first and fills it
    after; a 64-byte file can declare a (1e12, 3) array.  (The memory-mapped
    path, :func:`open_points`, has numpy check the file's size.)
    """
    from numpy.lib import format as npy_format

    stream = io.BytesIO(content)
    try:
        version = npy_format.read_magic(stream)
        read_header = npy_format.read_array_header_1_0 if version == (1, 0) else npy_format.read_array_header_2_0
        shape, _, dtype = read_header(stream)
    except (ValueError, EOFError, OSError, SyntaxError) as err:
        raise FileFormatError(f"{name} is not a readable .npy file ({err}). It may be truncated.") from err
    declared = math.prod(shape) * dtype.itemsize
    held = len(content) - stream.tell()
    if declared > held:
        raise FileFormatError(
            f"{name} is not a readable .npy file (its .npy header declares an array of shape {shape} "
            f"({declared} bytes), but the file holds {held} bytes of data). It may be truncated, or "
            "its header is corrupt.")


def _check_npy_array(array, name):
    if not (np.issubdtype(array.dtype, np.integer) or np.issubdtype(array.dtype, np.floating)):
        raise DataError(f"{name} holds an array of dtype {array.dtype}; real numbers are needed.")
    if array.ndim != 2:
        raise DataError(
            f"{name} holds an array of shape {array.shape}; points must be 2-D, (n, d)."
        )
    if array.shape[0] == 0 or array.shape[1] == 0:
        raise FileFormatError(f"{name} holds no points (shape {array.shape}).")


def _read_ply(content, name):
    """Read x, y, z of the ``vertex`` element of an ASCII or binary PLY file (plyfile)."""
    plyfile = _optional_module("plyfile", "ply", name)
    _check_signature(content, b"ply", "a PLY file", name)
    _check_ply_header(content, name)
    # from the file, not from `content`: plyfile memory-maps binary elements of a file, but
    # reads those of a byte stream a row at a time (15 s instead of 0.04 s for 3e6 vertices)
    failures = (plyfile.PlyParseError, UnicodeDecodeError, ValueError, OverflowError, OSError)
    with _parsing(name, "PLY", failures):
        data = plyfile.PlyData.read(name)
    if "vertex" not in data:
        found = ", ".join(repr(element.name) for element in data.elements) or "none"
        raise FileFormatError(
            f"{name} has no 'vertex' element (elements: {found}); "
            "the points of a PLY file are its vertices."
        )
    vertex = data["vertex"]
    columns = [_ply_coordinate(plyfile, vertex, axis, name) for axis in "xyz"]
    if vertex.count == 0:
        raise FileFormatError(f"{name} holds no points (its 'vertex' element is empty).")
    return _require_finite(np.column_stack(columns).astype(np.float64), name, "vertex", "xyz")


def _check_ply_header(content, name):
    """Refuse a PLY header (up to ``end_header``) longer than :data:`MAX_PLY_HEADER` bytes."""
    end = content.find(b"end_header", 0, MAX_PLY_HEADER + len(b"end_header"))
    if end < 0:
        raise FileFormatError(
            f"{name}: no 'end_header' line in its first {MAX_PLY_HEADER} bytes; a PLY header "
            f"(elements, properties, comments) may be at most {MAX_PLY_HEADER} bytes long.")


def _ply_coordinate(plyfile, vertex, axis, name):
    """The scalar property ``axis`` of the PLY ``vertex`` element, or FileFormatError."""
    properties = {prop.name: prop for prop in vertex.properties}
    if axis not in properties:
        found = ", ".join(map(repr, properties)) or "none"
        raise FileFormatError(
            f"{name}, element 'vertex': no property {axis!r} (properties: {found}); "
            "x, y and z are needed."
        )
    if isinstance(properties[axis], plyfile.PlyListProperty):  # a list per vertex
        raise FileFormatError(
            f"{name}, element 'vertex': property {axis!r} is a list; "
            "x, y and z must be scalar properties."
        )
    return vertex[axis]


#: Points of a LAS/LAZ file decompressed and scaled at a time (bounds the memory a
#: header with a wrong point count can claim).
_LAS_CHUNK = 1_000_000
#: Bytes before the data of each variable-length record (VLR) of a LAS file.
_VLR_HEADER = 54


def _read_las(content, name):
    """Read the scaled x, y, z of the point records of a LAS or LAZ file (laspy).

    The counts that laspy and lazrs trust (records, points, chunks) are first
    checked against the file's size; the extended records at the end of a
    LAS 1.4 file (EVLRs) are not read: they hold no coordinates.
    """
    laspy = _optional_module("laspy", "las", name)
    _check_signature(content, b"LASF", "a LAS file", name)
    # struct.error: a header field cut short; RuntimeError: the LAZ backends (lazrs, laszip)
    failures = (laspy.errors.LaspyException, ValueError, RuntimeError, EOFError, struct.error)
    with _parsing(name, "LAS", failures):
        _check_vlr_count(content, name)
        header = laspy.LasHeader.read_from(io.BytesIO(content), read_evlrs=False)
        backends = _laz_backends(laspy, header, name)
        _check_las_counts(content, header, name)
        with laspy.open(io.BytesIO(content), laz_backend=backends, read_evlrs=False) as reader:
            chunks = [np.column_stack((chunk.x, chunk.y, chunk.z))
                      for chunk in reader.chunk_iterator(_LAS_CHUNK)]
    if header.point_count == 0:
        raise FileFormatError(f"{name} holds no points (its header declares 0).")
    points = np.concatenate(chunks) if chunks else np.empty((0, 3))
    if len(points) != header.point_count:
        raise _declared_more(name, header.point_count, len(points))
    _check_las_bounds(points, header, name)
    return _require_finite(points, name, "point", "xyz",
                           hint=" LAS stores integers times the header's scale plus its offset: "
                                "check them.")


def _check_las_bounds(points, header, name):
    """Refuse a point outside the bounding box its LAS header declares (``mins``, ``maxs``).

    The box is a required field of every LAS header; a point outside it means
    a corrupt header or corrupt records.  Half a unit of the header's scale is
    allowed for the rounding of the stored integers.
    """
    lo, hi = np.asarray(header.mins, dtype=float), np.asarray(header.maxs, dtype=float)
    slack = np.abs(np.asarray(header.scales, dtype=float)) / 2 + 1e-9 * np.maximum(np.abs(lo), np.abs(hi))
    with np.errstate(invalid="ignore"):
        outside = (points < lo - slack) | (points > hi + slack)
    if np.any(outside):
        row, column = np.argwhere(outside)[0]
        axis = "xyz"[column]
        raise FileFormatError(
            f"{name}, point {row}: {axis} = {points[row, column]:.10g} lies outside the bounding box "
            f"its header declares ({axis} in [{lo[column]:.10g}, {hi[column]:.10g}]; "
            f"{int(outside.any(axis=1).sum())} points lie outside). The header or the points are "
            "corrupt; rewrite the file's header (laspy's update_header, lasinfo -repair_bb).")


def _laz_backends(laspy, header, name):
    """The LAZ decompressors for laspy to try, or FileFormatError when a LAZ file has none.

    laspy's first choice, ``LazrsParallel``, is left out: it allocates the
    file's LASzip chunk size times the record size up front, and a corrupt
    chunk size aborts the interpreter (a Rust allocation failure, which no
    ``except`` catches).  The sequential ``Lazrs`` reads the same files,
    about 1.5 times slower on two cores.
    """
    available = laspy.LazBackend.detect_available()
    backends = tuple(backend for backend in (laspy.LazBackend.Lazrs, laspy.LazBackend.Laszip)
                     if backend in available)
    if header.are_points_compressed and not backends:
        raise FileFormatError(
            f"Cannot read points from {name}: it is compressed (LAZ), and laspy has no LAZ "
            "backend; pip install 'funcnets[las]' (which installs lazrs)."
        )
    return backends


def _check_vlr_count(content, name):
    """Refuse a VLR count that cannot fit between the header and the points.

    Such a header is corrupt (the records lie there), and laspy would read
    that many records, empty ones once the header's bytes run out: one
    corrupt byte of the count keeps it busy, and growing, for hours.
    """
    if len(content) < 104:
        return  # laspy refuses a header this short
    header_size, point_offset, records = struct.unpack_from("<HII", content, 94)
    if records * _VLR_HEADER > min(point_offset, len(content)) - header_size:
        raise FileFormatError(
            f"{name}: the header declares {records} variable-length records, more than fit "
            "before its points; the header is corrupt."
        )


def _check_las_counts(content, header, name):
    """Refuse point or chunk counts that the file is too short to hold."""
    if header.are_points_compressed:
        _check_chunk_table(content, header.offset_to_point_data, name)
        return
    start, record = header.offset_to_point_data, header.point_format.size
    if start + header.point_count * record > len(content):
        raise _declared_more(name, header.point_count, max(len(content) - start, 0) // record)


def _check_chunk_table(content, start, name):
    """Refuse a LAZ chunk table that declares more chunks than the file has bytes.

    The points of a LAZ file (from ``start``) begin with the offset of its
    chunk table, or, when the writer could not seek back, the file ends with
    it.  lazrs reserves memory for every chunk the table declares, and a
    failed reservation aborts the interpreter (no ``except`` catches it).
    """
    size = len(content)
    if size < start + 8:
        return  # the decompressor reports a file this short
    table = struct.unpack_from("<q", content, start)[0]
    if table <= start:
        table = struct.unpack_from("<q", content, size - 8)[0]
    chunks = struct.unpack_from("<I", content, table + 4)[0] if start < table <= size - 8 else 0
    if chunks > size:
        raise FileFormatError(
            f"{name}: its LAZ chunk table declares {chunks} chunks in a file of {size} "
            "bytes; the file is corrupt."
        )


def _read_geotiff(content, name):
    """The cell centres (map coordinates) and heights of a one-band raster, no-data cells left out."""
    rasterio = _optional_module("rasterio", "gis", name)
    with _parsing(name, "GeoTIFF", (rasterio.errors.RasterioError,)), open_raster(rasterio, content) as source:
        if source.count != 1:
            raise FileFormatError(f"{name} has {source.count} bands; a DEM is one band of heights. "
                                  "Save the height band alone (gdal_translate -b 1).")
        band = source.read(1, masked=True).astype(float)
        x, y = raster_centres(source.transform, source.height, source.width)
    keep = ~np.ma.getmaskarray(band) & np.isfinite(band.filled(np.nan))
    if not keep.any():
        raise FileFormatError(f"{name} holds no points: every one of its {band.size} cells is no-data.")
    return np.column_stack([x[keep], y[keep], band.data[keep]])


@contextlib.contextmanager
def open_raster(rasterio, content):
    """A rasterio dataset of the bytes ``content`` (not georeferenced: pixel coordinates, no warning)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
        with rasterio.io.MemoryFile(content) as memory, memory.open() as source:
            yield source


def raster_centres(transform, rows, cols):
    """The map coordinates ``(x, y)``, each ``(rows, cols)``, of the cell centres of a raster.

    ``transform`` is the affine ``(a, b, c, d, e, f)``: ``x = a col + b row + c``,
    ``y = d col + e row + f`` (rasterio's ``Affine``, GDAL's geotransform reordered).

    >>> x, y = raster_centres((10, 0, 500, 0, -10, 900), 2, 3)
    >>> x.tolist(), y.tolist()
    ([[505.0, 515.0, 525.0], [505.0, 515.0, 525.0]], [[895.0, 895.0, 895.0], [885.0, 885.0, 885.0]])
    """
    col, row = np.meshgrid(np.arange(cols) + 0.5, np.arange(rows) + 0.5)
    a, b, c, d, e, f = tuple(transform)[:6]
    return a * col + b * row + c, d * col + e * row + f


def _optional_module(module, extra, name):
    """Import the library that reads ``name``, or say which funcnets extra installs it."""
    try:
        return importlib.import_module(module)
    except ImportError as err:
        extension = os.path.splitext(name)[1].lower()
        raise FileFormatError(
            f"Cannot read points from {name}: {extension} files need the optional "
            f"dependency {module}; pip install 'funcnets[{extra}]'."
        ) from err


def _check_signature(content, signature, kind, name):
    """Refuse an empty file, or one that does not start as ``kind`` files do."""
    if not content:
        raise FileFormatError(f"{name} holds no points: the file is empty (0 bytes).")
    if not content.startswith(signature):
        raise FileFormatError(
            f"{name} is not {kind} (it does not start with {signature.decode()!r})."
        )


@contextlib.contextmanager
def _parsing(name, kind, failures):
    """Turn the errors (``failures``) of the library reading a ``kind`` file into FileFormatError.

    Our own errors pass through; the library's message is kept on one line.
    A panic of a Rust extension (lazrs) on corrupt bytes counts as a failure
    too: pyo3 raises it as a ``BaseException``, out of reach of ``except
    Exception``.
    """
    try:
        yield
    except FuncNetError:
        raise
    except MemoryError as err:
        raise FileFormatError(
            f"{name}: not enough memory for the points its header declares; "
            "the header may be corrupt."
        ) from err
    except BaseException as err:
        if not (isinstance(err, failures) or _is_rust_panic(err)):
            raise
        reason = " ".join(str(err).split()) or type(err).__name__
        raise FileFormatError(
            f"{name} is not a readable {kind} file ({reason}). It may be truncated or corrupt."
        ) from err


def _is_rust_panic(err):
    return (type(err).__module__, type(err).__name__) == ("pyo3_runtime", "PanicException")


def _declared_more(name, declared, held):
    return FileFormatError(
        f"{name}: the header declares {declared} points but the file holds {held}. "
        "The file may be truncated."
    )


def _require_finite(points, name, row_word, labels=None, hint=""):
    """Return ``points``, or FileFormatError naming the first NaN or infinite value.

    ``row_word`` names a row in the message ("row 3", "vertex 3"); ``labels``
    the columns ("x"), by default "column 0", "column 1", ...
    """
    bad = np.argwhere(~np.isfinite(points))
    if len(bad):
        row, column = bad[0]
        label = labels[column] if labels else f"column {column}"
        raise FileFormatError(
            f"{name}, {row_word} {row}: {label} is {points[row, column]}; "
            f"all coordinates must be finite.{hint}"
        )
    return points


#: The point-file readers, by extension: ``reader(content_bytes, name) -> ndarray``.
POINT_FORMATS = {
    ".csv": _read_delimited,
    ".txt": _read_delimited,
    ".xyz": _read_xyz,
    ".npy": _read_npy,
    ".ply": _read_ply,
    ".las": _read_las,
    ".laz": _read_las,
    ".tif": _read_geotiff,
    ".tiff": _read_geotiff,
}


def _decode(content, name):
    """Decode UTF-8 text (with or without BOM), refusing binary files."""
    if content.startswith(_NPY_MAGIC):
        raise FileFormatError(f"{name} is a NumPy .npy file; give it the .npy extension.")
    try:
        text = content.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = content.count(b"\n", 0, err.start) + 1
        raise FileFormatError(
            f"{name}, line {line}: the file is not UTF-8 text (a binary file?)."
        ) from err
    if "\x00" in text:
        line = text.count("\n", 0, text.index("\x00")) + 1
        raise FileFormatError(f"{name}, line {line}: NUL byte; the file is not text.")
    return text


def _fast_array(lines, separators):
    """Parse clean files with numpy's C parser; None when a line needs the careful reader.

    ``separators=True`` reads the delimited format (commas, semicolons or
    whitespace, a header line); ``False`` the .xyz rules (whitespace, no header).

    The careful reader (:func:`_to_array`) is the reference: this fast path
    returns only what it would return, and gives up (None) on anything it
    would have to report (empty fields, quotes, bad tokens, ragged rows,
    non-finite values) or that numpy reads differently (commas mixed with
    semicolons or with whitespace between fields), so that the careful
    reader names the line.  tests/test_properties.py checks the agreement.
    """
    text = "\n".join(lines)  # lines hold no line breaks, so "\n" alone separates them
    if '"' in text or "'" in text:
        return None
    if "#" in text:
        text = _COMMENT.sub("", text)
    delimiter = None  # runs of whitespace
    if separators:
        first = _FIRST_LINE.search(text)
        if first and _is_header(first.group().translate(_SEPARATORS_TO_SPACE).split()):
            text = text[first.end():]  # drop a header line of names
        if "," in text and ";" in text:
            return None
        # numpy refuses the empty fields of "1,,2" or "1,2," once told the delimiter
        delimiter = "," if "," in text else ";" if ";" in text else None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # numpy warns, rather than fails, on empty input
            points = np.loadtxt(io.StringIO(text), delimiter=delimiter, comments=None, ndmin=2,
                                dtype=np.float64)
    except (ValueError, UserWarning):
        return None
    if points.size == 0 or not np.isfinite(points).all():
        return None
    return points


_COMMENT = re.compile(r"#[^\n]*")
_FIRST_LINE = re.compile(r"\S[^\n]*")
_SEPARATORS_TO_SPACE = str.maketrans(",;", "  ")


def _data_lines(lines):
    """Return ``[(line_number, fields, line)]`` for the non-blank, non-comment lines."""
    rows = []
    for number, line in enumerate(lines, start=1):
        body = line.split("#", 1)[0].strip()
        if body:
            fields = [_unquote(field) for field in _SEPARATOR.split(body)]
            rows.append((number, fields, line))
    return rows


def _unquote(field):
    """Strip one pair of matching quotes, as spreadsheets write them."""
    if len(field) >= 2 and field[0] == field[-1] and field[0] in "\"'":
        return field[1:-1].strip()
    return field


def _is_header(fields):
    """A header is a line where no field is a number."""
    return not any(_is_number(field) for field in fields)


def _to_array(rows, name):
    """Convert parsed rows to an array, checking columns, numbers and finiteness."""
    if not rows:
        raise FileFormatError(
            f"{name} holds no points. Write one point a line, the coordinates "
            "separated by commas, semicolons or whitespace."
        )
    width = len(rows[0][1])
    reference = rows[0][0]
    values = []
    for number, fields, line in rows:
        if len(fields) != width:
            raise FileFormatError(
                f"{name}, line {number}: expected {width} columns (as on line {reference}), "
                f"got {len(fields)}: {_shown(line)!r}. Fix or remove the line."
            )
        row = []
        for field in fields:
            if field == "":
                raise FileFormatError(
                    f"{name}, line {number}: empty field in {_shown(line)!r}. "
                    "Fix or remove the line."
                )
            try:
                value = float(field)
            except ValueError:
                raise FileFormatError(
                    f"{name}, line {number}: {_shown(field)!r} is not a number. "
                    "Fix or remove the line."
                ) from None
            if not math.isfinite(value):
                raise FileFormatError(
                    f"{name}, line {number}: {field!r} is not finite; "
                    "all coordinates must be finite numbers."
                )
            row.append(value)
        values.append(row)
    return np.array(values, dtype=np.float64).reshape(len(values), width)


def _shown(text):
    """Shorten a line for a message."""
    text = text.strip()
    return text if len(text) <= _SHOWN else text[: _SHOWN - 3] + "..."
