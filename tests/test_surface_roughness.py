"""fit_surface(roughness=...): the third-order thin-plate energy through every surface entry point.

The oracle of each fit is the dense penalized solve with the energy matrix of
:func:`funcnets.learn.roughness.thin_plate_penalty` (itself checked against
quadrature in tests/test_roughness.py) at the weight the fit reports.
"""

import json

import numpy as np
import pytest

import funcnets as fn
from funcnets.bases import BSpline
from funcnets.cli import main
from funcnets.errors import ParameterError
from funcnets.learn.roughness import thin_plate_penalty
from funcnets.surface import BSplineSurface, fit_surface, select_surface
from funcnets.surface.stream import fit_surface_streamed


def cloud(n=900, seed=12, noise=0.05):
    rng = np.random.default_rng(seed)
    s, t = rng.random((2, n))
    return s, t, np.sin(3 * s) * np.cos(2 * t) + 0.5 * s * t + noise * rng.standard_normal(n)


def dense_oracle(s, t, z, size, weight, order):
    b = BSpline(size, domain=(0, 1))
    Bs, Bt = b.design_matrix(s).toarray(), b.design_matrix(t).toarray()
    A = (Bs[:, :, None] * Bt[:, None, :]).reshape(len(s), -1)
    P = thin_plate_penalty(b, b, order=order).toarray()
    return np.linalg.solve(A.T @ A + weight * P, A.T @ z).reshape(size, size)


@pytest.mark.parametrize("roughness, order", [("thin-plate", 2), ("thin-plate-3", 3)])
def test_the_surface_is_the_dense_penalized_solve_of_its_energy(roughness, order):
    s, t, z = cloud()
    surf = fit_surface(z, params=(s, t), size=9, smoothing="gcv", roughness=roughness)
    meta = surf.metadata
    assert meta["roughness"] == roughness
    ref = dense_oracle(s, t, z, 9, meta["smoothing"], order)
    np.testing.assert_allclose(surf.control_points[:, :, 0], ref, atol=1e-9)
    again = BSplineSurface.from_json(json.dumps(surf.to_dict()))
    assert again.metadata["roughness"] == roughness and again == surf


def test_the_orders_differ_and_a_fixed_weight_is_kept():
    s, t, z = cloud()
    two = fit_surface(z, params=(s, t), size=9, smoothing=1e-4)
    three = fit_surface(z, params=(s, t), size=9, smoothing=1e-4, roughness="thin-plate-3")
    assert three.metadata["smoothing"] == 1e-4 and three.metadata["roughness"] == "thin-plate-3"
    np.testing.assert_allclose(three.control_points[:, :, 0], dense_oracle(s, t, z, 9, 1e-4, 3), atol=1e-9)
    assert np.max(np.abs(two.control_points - three.control_points)) > 1e-4
    assert "roughness" not in fit_surface(z, params=(s, t), size=9).metadata  # no penalty, nothing to say


def test_a_quadratic_height_field_comes_back_from_fewer_points_than_control_points():
    rng = np.random.default_rng(13)
    x, y = rng.random((2, 40))
    z = 2 - x + 3 * y + x * y - 2 * y**2
    surf = fit_surface(np.c_[x, y, z], params="xy", size=8, smoothing="gcv", roughness="thin-plate-3")
    g = np.linspace(0.05, 0.95, 7)
    (x0, y0), (sx, sy) = surf.metadata["xy_frame"]["origin"], surf.metadata["xy_frame"]["span"]
    X, Y = (a.ravel() for a in np.meshgrid(x0 + sx * g, y0 + sy * g, indexing="ij"))
    np.testing.assert_allclose(surf.at_xy(X, Y)[:, 2], 2 - X + 3 * Y + X * Y - 2 * Y**2, atol=1e-8)


def test_select_and_the_streamed_fit_take_the_roughness(tmp_path):
    s, t, z = cloud(600)
    sel = select_surface(z, params=(s, t), sizes=[6, 8], cv=3, smoothing="gcv", roughness="thin-plate-3")
    best = fit_surface(z, params=(s, t), size=sel.best[:2], smoothing="gcv", roughness="thin-plate-3")
    assert sel.surface.metadata["roughness"] == "thin-plate-3"
    np.testing.assert_allclose(sel.surface.control_points, best.control_points, atol=1e-10)
    path = tmp_path / "pts.npy"
    np.save(path, np.c_[s, t, z])
    mapped = np.load(path, mmap_mode="r")
    streamed = fit_surface_streamed(mapped, params="xy", size=8, smoothing="gcv", roughness="thin-plate-3",
                                    chunk_rows=250)
    memory = fit_surface(np.c_[s, t, z], params="xy", size=8, smoothing="gcv", roughness="thin-plate-3")
    assert streamed.metadata["roughness"] == "thin-plate-3"
    assert streamed.metadata["smoothing"] == pytest.approx(memory.metadata["smoothing"], rel=1e-6)
    np.testing.assert_allclose(streamed.control_points, memory.control_points, atol=1e-8)


def test_bad_roughness_is_refused_by_name():
    s, t, z = cloud(100)
    with pytest.raises(ParameterError, match="'roughness' parameter of fit_surface"):
        fit_surface(z, params=(s, t), size=5, smoothing="gcv", roughness="tensor")
    with pytest.raises(ParameterError, match="'roughness' parameter of select_surface"):
        select_surface(z, params=(s, t), sizes=[5], smoothing="gcv", roughness=3)
    with pytest.raises(ParameterError, match="degree >= 3"):
        fit_surface(z, params=(s, t), size=5, degree=2, smoothing="gcv", roughness="thin-plate-3")
    x = np.linspace(0, 1, 50)
    with pytest.raises(ParameterError, match="tensor-product models"):
        fn.fit(fn.models.additive(2), {"x_1": x, "x_2": x[::-1], "z": x + x[::-1] ** 2},
               bases=fn.bases.Polynomial(3), penalty=1.0, roughness="thin-plate-3")
    with pytest.raises(ParameterError, match="'roughness' parameter of fit must be one of"):
        fn.fit(fn.models.additive(2), {"x_1": x, "x_2": x[::-1], "z": x}, bases=fn.bases.Polynomial(3),
               penalty=1.0, roughness="tensor")


def test_the_cli_roughness_flag(tmp_path, capsys):
    s, t, z = cloud(600)
    path = tmp_path / "pts.csv"
    np.savetxt(path, np.c_[s, t, z], delimiter=",")
    out = tmp_path / "s.json"
    assert main(["fit-surface", str(path), "--size", "8x8", "--params", "xy", "--smoothing", "gcv",
                 "--roughness", "thin-plate-3", "-o", str(out)]) == 0
    assert "smoothing: thin-plate-3 weight" in capsys.readouterr().out
    assert BSplineSurface.from_json(out.read_text()).metadata["roughness"] == "thin-plate-3"
    assert main(["fit-surface", str(path), "--size", "8x8", "--smoothing", "gcv", "--roughness", "bumpy"]) == 2
    assert "--roughness" in capsys.readouterr().err  # argparse's refusal, as one line
