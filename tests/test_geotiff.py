"""GeoTIFF DEMs (the optional extra ``gis``, rasterio): read, fit in map coordinates, write back.

The test writes its own small DEM of a known height function, with a real
CRS (UTM 33N), a 30 m north-up transform and a no-data hole; the oracle is
that function at the cell centres rasterio's transform gives.
"""

import numpy as np
import pytest

rasterio = pytest.importorskip("rasterio", reason="GeoTIFF tests need the optional extra gis (rasterio)")

from rasterio.transform import from_origin  # noqa: E402

from funcnets.errors import FileFormatError, ParameterError  # noqa: E402
from funcnets.files import read_points  # noqa: E402
from funcnets.surface import BSplineSurface, fit_surface  # noqa: E402

ROWS, COLS, CELL = 30, 40, 30.0
TRANSFORM = from_origin(500_000.0, 5_200_000.0, CELL, CELL)
NODATA = -9999.0


def truth(x, y):
    return 300.0 + 0.01 * (x - 500_000.0) + 40.0 * np.sin((y - 5_200_000.0) / 300.0)


def centres(transform, rows, cols):
    """Cell centres through rasterio's own xy (the independent oracle of the reader's coordinates)."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    x, y = rasterio.transform.xy(transform, r.ravel(), c.ravel(), offset="center")
    return np.reshape(x, (rows, cols)), np.reshape(y, (rows, cols))


@pytest.fixture
def dem(tmp_path):
    x, y = centres(TRANSFORM, ROWS, COLS)
    z = truth(x, y).astype("float32")
    z[10:14, 15:21] = NODATA  # a hole of 24 cells
    path = tmp_path / "dem.tif"
    with rasterio.open(path, "w", driver="GTiff", height=ROWS, width=COLS, count=1, dtype="float32",
                       crs="EPSG:32633", transform=TRANSFORM, nodata=NODATA) as target:
        target.write(z, 1)
    return path


def test_read_points_gives_the_valid_cells_in_map_coordinates(dem):
    points = read_points(dem)
    assert points.shape == (ROWS * COLS - 24, 3)
    assert not np.any(points[:, 2] == NODATA)
    x, y = centres(TRANSFORM, ROWS, COLS)
    keep = np.ones((ROWS, COLS), bool)
    keep[10:14, 15:21] = False
    np.testing.assert_allclose(points[:, 0], x[keep], rtol=0, atol=1e-6)
    np.testing.assert_allclose(points[:, 1], y[keep], rtol=0, atol=1e-6)
    np.testing.assert_allclose(points[:, 2], truth(x, y)[keep], rtol=1e-6)  # float32 heights


def test_fit_in_map_coordinates_and_write_back_at_twice_the_resolution(dem, tmp_path):
    surf = fit_surface(read_points(dem), params="xy", size=(10, 10))
    # at_xy takes map coordinates, in the hole too
    x, y = 500_000.0 + 16 * CELL, 5_200_000.0 - 11.5 * CELL
    assert abs(surf.at_xy([x], [y])[0, 2] - truth(x, y)) < 0.5
    heights = surf.to_geotiff(tmp_path / "fine.tif", like=dem, shape=(2 * ROWS, 2 * COLS))
    with rasterio.open(tmp_path / "fine.tif") as out, rasterio.open(dem) as source:
        assert out.crs == source.crs and out.crs.to_epsg() == 32633
        assert out.bounds == source.bounds  # the same extent
        assert out.transform.almost_equals(from_origin(500_000.0, 5_200_000.0, CELL / 2, CELL / 2))
        assert (out.height, out.width) == (2 * ROWS, 2 * COLS)
        written = out.read(1)
    np.testing.assert_array_equal(np.isnan(written), np.isnan(heights))
    fx, fy = centres(out.transform, 2 * ROWS, 2 * COLS)
    inside = ((fx >= 500_000.0 + CELL / 2) & (fx <= 500_000.0 + (COLS - 0.5) * CELL)
              & (fy <= 5_200_000.0 - CELL / 2) & (fy >= 5_200_000.0 - (ROWS - 0.5) * CELL))
    assert np.array_equal(np.isfinite(written), inside)  # no-data exactly outside the fitted rectangle
    np.testing.assert_allclose(written[inside], truth(fx, fy)[inside], atol=0.5)


def test_cli_fits_a_dem_and_predicts_on_its_grid(dem, tmp_path, capsys):
    from funcnets.cli import main

    surface_json = tmp_path / "surface.json"
    assert main(["fit-surface", str(dem), "--size", "10x10", "-o", str(surface_json)]) == 0
    out = capsys.readouterr().out
    assert "is a raster: fitting its heights over its map coordinates" in out
    assert f"{ROWS * COLS - 24} points" in out
    surf = BSplineSurface.from_json(surface_json)
    assert surf.metadata["xy_frame"]["origin"] == pytest.approx([500_000.0 + CELL / 2,
                                                                 5_200_000.0 - (ROWS - 0.5) * CELL])
    assert main(["predict", str(surface_json), str(dem), "-o", str(tmp_path / "fit.tif")]) == 0
    out = capsys.readouterr().out
    assert f"against the {ROWS * COLS - 24} cells of {dem}" in out and "0 no-data" in out
    with rasterio.open(tmp_path / "fit.tif") as fitted:
        assert fitted.transform == TRANSFORM and fitted.crs.to_epsg() == 32633
        values = fitted.read(1)
    x, y = centres(TRANSFORM, ROWS, COLS)
    np.testing.assert_allclose(values, truth(x, y), atol=0.5)  # the hole filled by the surface


def test_refusals(dem, tmp_path, capsys):
    from funcnets.cli import main

    with rasterio.open(tmp_path / "rgb.tif", "w", driver="GTiff", height=4, width=4, count=3,
                       dtype="uint8", crs="EPSG:4326", transform=TRANSFORM) as target:
        target.write(np.zeros((3, 4, 4), "uint8"))
    with pytest.raises(FileFormatError, match="has 3 bands; a DEM is one band of heights"):
        read_points(tmp_path / "rgb.tif")
    (tmp_path / "bad.tif").write_bytes(b"II*\x00 not really a tiff")
    with pytest.raises(FileFormatError, match="is not a readable GeoTIFF file"):
        read_points(tmp_path / "bad.tif")
    xy = np.random.default_rng(0).random((200, 2))
    plane = fit_surface(np.c_[xy, xy.sum(axis=1)], size=4, params="plane")
    with pytest.raises(ParameterError, match="needs a height field fitted with params='xy'"):
        plane.to_geotiff(tmp_path / "x.tif", like=dem)
    plane.to_json(tmp_path / "s.json")
    assert main(["predict", str(tmp_path / "s.json"), str(dem), "-o", str(tmp_path / "x.csv")]) == 2
    assert "writes a GeoTIFF: give -o out.tif" in capsys.readouterr().err
    assert main(["predict", str(tmp_path / "s.json"), str(dem), "-o", str(tmp_path / "x.tif"),
                 "--shape", "0x5"]) == 2
    assert "must read ROWSxCOLS" in capsys.readouterr().err
