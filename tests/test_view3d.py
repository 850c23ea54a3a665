"""to_pyvista (the optional extra ``view``): the mesh, the control net and the data as pyvista blocks."""

import numpy as np
import pytest

pv = pytest.importorskip("pyvista", reason="to_pyvista tests need the optional extra view (pyvista)")

from funcnets.surface import fit_surface  # noqa: E402


@pytest.fixture(scope="module")
def fitted():
    rng = np.random.default_rng(0)
    xy = rng.random((400, 2))
    points = np.c_[xy, np.sin(2 * xy[:, 0]) + xy[:, 1] ** 2 + 0.01 * rng.normal(size=400)]
    return points, fit_surface(points, params="xy", size=(6, 5))


def test_the_mesh_samples_the_surface(fitted):
    points, surf = fitted
    blocks = surf.to_pyvista(resolution=9)
    sheet = blocks["surface"]
    assert sheet.n_points == 81 and sheet.n_cells == 2 * 8 * 8 and sheet.is_all_triangles
    grid = np.linspace(0, 1, 9)
    np.testing.assert_allclose(sheet.points, surf(grid, grid, grid=True).reshape(-1, 3), atol=1e-6)  # VTK: float32
    np.testing.assert_allclose(sheet.point_data["height"], sheet.points[:, 2], atol=1e-6)
    s, t = sheet.point_data["s"], sheet.point_data["t"]
    np.testing.assert_allclose(sheet.points, surf(s, t), atol=1e-6)  # each vertex at its (s, t)
    assert surf.to_pyvista(resolution=64)["surface"].area == pytest.approx(_area(surf), rel=1e-3)


def _area(surf, n=400):
    """The surface's area by the midpoint rule on |S_s x S_t| (independent of the mesh)."""
    u = (np.arange(n) + 0.5) / n
    s, t = np.meshgrid(u, u, indexing="ij")
    cross = np.cross(surf.derivative(1, 0)(s.ravel(), t.ravel()), surf.derivative(0, 1)(s.ravel(), t.ravel()))
    return np.linalg.norm(cross, axis=1).mean()


def test_the_control_net_joins_rows_and_columns(fitted):
    _, surf = fitted
    net = surf.to_pyvista(resolution=4)["control_net"]
    np.testing.assert_allclose(net.points, surf.control_points.reshape(-1, 3), atol=1e-6)
    assert net.n_lines == 6 + 5
    segments = net.extract_all_edges().n_cells
    assert segments == 6 * 4 + 5 * 5  # (M rows of N-1 segments) + (N columns of M-1)


def test_the_data_block_holds_the_points_and_their_distances(fitted):
    points, surf = fitted
    data = surf.to_pyvista(resolution=4)["data"]
    np.testing.assert_allclose(data.points, points, atol=1e-5)
    s, t = surf.parameters
    np.testing.assert_allclose(data.point_data["distance"],
                               np.linalg.norm(points - surf(s, t), axis=1), atol=1e-12)
    given = surf.to_pyvista(resolution=4, points=points[:10, :2])["data"]
    np.testing.assert_allclose(given.points, np.c_[points[:10, :2], np.zeros(10)], atol=1e-6)
    assert "distance" not in given.point_data


def test_a_surface_read_from_a_file_has_no_data_block(fitted, tmp_path):
    from funcnets.surface import BSplineSurface

    _, surf = fitted
    blocks = BSplineSurface.from_json(surf.to_json()).to_pyvista(resolution=4)
    assert list(blocks.keys()) == ["surface", "control_net"]
