"""A fitted height field back to a GeoTIFF, on the grid of a raster, at any resolution (extra ``gis``).

:func:`funcnets.files.read_points` reads a GeoTIFF DEM as one point per
valid cell, in the raster's map coordinates; fitted with ``params="xy"``
(what ``funcnets fit-surface dem.tif`` does), the surface's
:meth:`~funcnets.surface.BSplineSurface.at_xy` takes map coordinates.
:func:`write_geotiff` evaluates it at the cell centres of a raster with the
georeference of a template raster (its CRS, its extent) and ``shape`` cells:
the template's own grid by default, finer or coarser on request (the
transform is scaled so that the extent stays the same).

Cells whose centre lies outside the rectangle the surface was fitted on (the
bounding box of the data's cell centres) are no-data (NaN): a B-spline
surface is not extrapolated.  No-data cells inside it (holes) get the
surface's height.  The file is written atomically.

Examples
--------
See docs/gis.md (a DEM with a hole, fitted and written back at twice its resolution).
"""

import os

import numpy as np

from .._io import atomic_write
from .._validation import check_int
from ..errors import FileFormatError, ParameterError
from .pointfiles import _optional_module, _parsing, open_raster, raster_centres

__all__ = ["write_geotiff", "raster_grid", "RASTER_SUFFIXES"]

#: The suffixes of raster files (GeoTIFF) that :func:`funcnets.files.read_points` reads as DEMs.
RASTER_SUFFIXES = (".tif", ".tiff")


def raster_grid(path):
    """The georeference of the raster ``path``: ``{"crs", "transform", "shape", "dtype"}``."""
    name = os.fspath(path)
    rasterio = _optional_module("rasterio", "gis", name)
    try:
        with open(name, "rb") as handle:
            content = handle.read()
    except OSError as err:
        raise FileFormatError(f"Cannot read the raster {name}: {err.strerror}.") from err
    with _parsing(name, "GeoTIFF", (rasterio.errors.RasterioError,)), open_raster(rasterio, content) as source:
        return {"crs": source.crs, "transform": source.transform, "shape": (source.height, source.width),
                "dtype": source.dtypes[0]}


def write_geotiff(surface, path, like, shape=None):
    """Write the heights of ``surface`` to the GeoTIFF ``path`` on the grid of the raster ``like``.

    Parameters
    ----------
    surface : BSplineSurface
        A height field fitted with ``params="xy"`` in the map coordinates of
        ``like`` (for example from ``read_points(like)``).
    path : str or os.PathLike
        The GeoTIFF to write (one float band, NaN for no-data).
    like : str or os.PathLike
        The raster whose CRS and extent the output takes.
    shape : (rows, cols), optional
        The output's cells; default: those of ``like``.

    Returns
    -------
    ndarray of shape (rows, cols)
        The heights written (NaN outside the fitted rectangle).
    """
    rasterio = _optional_module("rasterio", "gis", os.fspath(path))
    grid = raster_grid(like)
    rows, cols = grid["shape"] if shape is None else _shape(shape)
    transform = _resampled(grid["transform"], grid["shape"][1] / cols, grid["shape"][0] / rows)
    heights = _heights(surface, *raster_centres(transform, rows, cols))
    dtype = "float32" if grid["dtype"] == "float32" else "float64"
    with rasterio.io.MemoryFile() as memory:
        with memory.open(driver="GTiff", height=rows, width=cols, count=1, dtype=dtype, crs=grid["crs"],
                         transform=transform, nodata=np.nan) as target:
            target.write(heights.astype(dtype), 1)
        atomic_write(path, memory.read())
    return heights


def _resampled(transform, fx, fy):
    """``transform`` with cells ``fx`` times as wide and ``fy`` times as tall (the same origin)."""
    a, b, c, d, e, f = tuple(transform)[:6]
    return type(transform)(a * fx, b * fy, c, d * fx, e * fy, f)


def _shape(shape):
    if not (isinstance(shape, (tuple, list)) and len(shape) == 2):
        raise ParameterError(f"The 'shape' parameter of write_geotiff must be a pair (rows, cols). "
                             f"Got {shape!r} instead.")
    return tuple(check_int(n, "shape", "write_geotiff", minimum=1, limit=100_000) for n in shape)


def _heights(surface, x, y):
    """``surface.at_xy`` on the cell centres inside the fitted rectangle, NaN elsewhere."""
    frame = surface.metadata.get("xy_frame")
    if frame is None or surface.dim != 3:
        raise ParameterError("write_geotiff needs a height field fitted with params='xy' in map "
                             "coordinates (funcnets fit-surface dem.tif does that).")
    (x0, y0), (sx, sy) = frame["origin"], frame["span"]
    tol = 1e-9
    inside = ((x >= x0 - tol * sx) & (x <= x0 + sx + tol * sx)
              & (y >= y0 - tol * sy) & (y <= y0 + sy + tol * sy))
    heights = np.full(x.shape, np.nan)
    if inside.any():
        heights[inside] = surface.at_xy(np.clip(x[inside], x0, x0 + sx), np.clip(y[inside], y0, y0 + sy))[:, 2]
    return heights
