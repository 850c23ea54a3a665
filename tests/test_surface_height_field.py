"""Height fields z = f(x, y) whose best-fit plane folds them (issue 24, item 1).

Oracles: the true function, and scipy's ``LSQBivariateSpline`` on the same
points with x, y parameters and the same knots.
"""

import warnings

import numpy as np
import pytest
from scipy.interpolate import LSQBivariateSpline

import funcnets as fn
from funcnets.cli import main
from funcnets.surface import fit_surface, select_surface
from funcnets.surface.parameterize import choose_scattered


def truth(x, y):
    return np.sin(3 * x) * np.cos(2 * y) + 0.5 * y**2


def holed_cloud(n=5000, seed=0, noise=0.02):
    """``n`` noisy points of ``truth`` on [-1, 1]^2 with a round hole; the points and the noise-free heights."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1, 1, (3 * n, 2))
    xy = xy[np.hypot(xy[:, 0] - 0.2, xy[:, 1] + 0.1) > 0.35][:n]
    z = truth(xy[:, 0], xy[:, 1])
    return np.c_[xy, z + noise * rng.standard_normal(n)], z


@pytest.fixture(scope="module")
def cloud():
    return holed_cloud()


def surface_warnings(call):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = call()
    return result, [w.message for w in caught if w.category is fn.SurfaceFitWarning]


def test_the_best_fit_plane_of_the_cloud_folds_it(cloud):
    X, _ = cloud
    normal = np.linalg.svd(X - X.mean(axis=0), full_matrices=False)[2][-1]
    assert np.degrees(np.arccos(abs(normal[2]))) > 25  # tilted: the case the default must handle
    method, reason = choose_scattered(X)
    assert method == "xy"
    assert "fold over their best-fit plane" in reason and "graph over x, y" in reason


def test_the_default_fit_of_a_holed_height_field_is_close_to_the_truth(cloud):
    X, z = cloud
    surf, caught = surface_warnings(lambda: fit_surface(X, size=(8, 8)))
    assert not caught
    meta = surf.metadata
    assert meta["parameterization"] == "xy"
    assert "fold" in meta["parameterization_reason"]
    # the true function, off the data too: on a grid over the square, outside the hole
    g = np.linspace(-0.95, 0.95, 40)
    gx, gy = (a.ravel() for a in np.meshgrid(g, g))
    assert np.max(np.abs(surf.at_xy(gx, gy)[:, 2] - truth(gx, gy))) < 0.1
    assert np.sqrt(np.mean((surf.at_xy(X[:, 0], X[:, 1])[:, 2] - z) ** 2)) < 0.02
    # the control net stays with the data
    P = surf.control_points.reshape(-1, 3)
    assert np.all(np.abs(P[:, :2]) <= 1 + 1e-9) and np.max(np.abs(P[:, 2])) < 2


def test_the_default_fit_is_scipys_least_squares_spline(cloud):
    X, _ = cloud
    surf = fit_surface(X, size=(8, 8))
    U, V = surf.knots
    lo, span = X[:, :2].min(axis=0), np.ptp(X[:, :2], axis=0)
    ref = LSQBivariateSpline(X[:, 0], X[:, 1], X[:, 2], lo[0] + span[0] * U[4:-4], lo[1] + span[1] * V[4:-4],
                             bbox=[lo[0], lo[0] + span[0], lo[1], lo[1] + span[1]], kx=3, ky=3)
    g = np.linspace(-0.95, 0.95, 25)
    gx, gy = (a.ravel() for a in np.meshgrid(g, g))
    np.testing.assert_allclose(surf.at_xy(gx, gy)[:, 2], ref.ev(gx, gy), atol=1e-8)


def test_smoothing_gcv_on_the_default_parameters_stays_with_the_data(cloud):
    X, _ = cloud
    surf, caught = surface_warnings(lambda: fit_surface(X, size=(10, 10), smoothing="gcv"))
    assert not caught and surf.metadata["parameterization"] == "xy"
    assert surf.metadata["edf"] < 90  # not the interpolation of a folded projection (edf 98 of 100)
    g = np.linspace(-0.95, 0.95, 30)
    gx, gy = (a.ravel() for a in np.meshgrid(g, g))
    assert np.max(np.abs(surf.at_xy(gx, gy)[:, 2] - truth(gx, gy))) < 0.1


def test_a_forced_folded_plane_warns_and_names_the_fix(cloud):
    X, _ = cloud
    surf, caught = surface_warnings(lambda: fit_surface(X, params="plane", size=(8, 8)))
    assert len(caught) == 1
    text = str(caught[0])
    assert "control net reaches" in text and "outside the data's bounding box" in text
    assert "params='xy'" in text and "smoothing='gcv'" in text and "--" not in text
    assert surf.metadata["parameterization"].startswith("plane")


def test_the_warning_follows_the_streamed_fit_and_the_selection(cloud, tmp_path):
    X, _ = cloud
    path = tmp_path / "cloud.npy"
    np.save(path, X)
    points = np.load(path, mmap_mode="r")
    surf, caught = surface_warnings(lambda: fit_surface(points, size=(8, 8)))
    assert not caught and surf.metadata["parameterization"] == "xy"  # chosen as in memory
    memory = fit_surface(X, size=(8, 8))
    np.testing.assert_allclose(surf.control_points, memory.control_points, atol=1e-8)
    _, caught = surface_warnings(lambda: fit_surface(points, params="plane", size=(8, 8)))
    assert len(caught) == 1 and "params='xy'" in str(caught[0])
    _, caught = surface_warnings(lambda: select_surface(X[:1500], params="plane", sizes=(8,), cv=None))
    assert caught and "control net reaches" in str(caught[0])


def test_surfaces_that_fold_both_ways_keep_the_plane():
    rng = np.random.default_rng(3)
    theta, y = rng.uniform(0, np.pi, 2000), rng.uniform(0, 2, 2000)
    half_cylinder = np.c_[np.cos(theta), y, np.sin(theta)]
    assert choose_scattered(half_cylinder)[0] == "plane"
    xy = rng.uniform(-1, 1, (2000, 2))
    tilted = np.c_[xy, 0.4 * xy[:, 0] + 0.2 * xy[:, 1] ** 2]  # a gentle graph over its own plane
    assert choose_scattered(tilted)[0] == "plane"
    steep_in_x = np.c_[np.sin(3 * xy[:, 0]) + 0.5 * xy[:, 1] ** 2, xy]  # a graph over y, z only
    assert choose_scattered(steep_in_x)[0] == "plane"


def test_an_error_of_the_order_of_the_spread_warns():
    rng = np.random.default_rng(1)
    xy = rng.uniform(-1, 1, (2000, 2))
    rough = np.c_[xy, 3 * np.sign(np.sin(9 * xy[:, 0]))]  # a square wave 3 high on a 2 x 2 patch
    surf, caught = surface_warnings(lambda: fit_surface(rough, params="xy", size=(4, 4)))
    assert surf.metadata["rms_error"] > 1
    assert len(caught) == 1 and "of their spread" in str(caught[0])
    assert "params='xy'" not in str(caught[0])  # xy was given: the advice is what applies


def test_the_cli_fits_the_height_field_and_warns_in_one_line_naming_flags(cloud, tmp_path, capsys):
    X, _ = cloud
    path = tmp_path / "hole.csv"
    np.savetxt(path, X, delimiter=",", header="x,y,z", comments="")
    assert main(["fit-surface", str(path), "--size", "8x8"]) == 0
    out, err = capsys.readouterr()
    assert "parameters: xy" in out and "parameters chosen: xy: the points fold" in out
    assert "warning" not in err
    rms = float(out.split("rms ")[1].split()[0])
    assert rms < 0.025  # the noise is 0.02
    assert main(["fit-surface", str(path), "--size", "8x8", "--params", "plane"]) == 0
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("funcnets: warning: The fitted surface strays")
    assert "--params xy" in lines[0] and "--smoothing gcv" in lines[0] and "--size" in lines[0]
    assert "params='xy'" not in lines[0] and "smoothing='gcv'" not in lines[0]
