"""`funcnets fit-surface --params xy`: height fields parameterized by their x and y."""

import json

import numpy as np
import pytest

from funcnets.cli import main


@pytest.fixture
def height_field(tmp_path):
    rng = np.random.default_rng(3)
    x, y = rng.uniform(2, 5, 1500), rng.uniform(-1, 1, 1500)
    z = np.sin(x) * y**2
    path = tmp_path / "pts.csv"
    np.savetxt(path, np.c_[x, y, z], delimiter=",", header="x,y,z", comments="")
    return path


def test_xy_parameters_fit_a_height_field(height_field, tmp_path, capsys):
    out = tmp_path / "surface.json"
    assert main(["fit-surface", str(height_field), "--size", "8x8", "--params", "xy", "-o", str(out)]) == 0
    assert "parameters: given" in capsys.readouterr().out
    surface = json.loads(out.read_text())
    P = np.array(surface["control_points"])
    # x and y are linear in (s, t), so their control points are exact; z stays within the data range
    x = np.loadtxt(height_field, delimiter=",", skiprows=1)[:, 0]
    assert P[..., 0].min() == pytest.approx(x.min(), abs=1e-9)
    assert P[..., 0].max() == pytest.approx(x.max(), abs=1e-9)
    assert np.abs(P[..., 2]).max() < 1.5


def test_xy_parameters_need_three_columns(tmp_path, capsys):
    path = tmp_path / "flat.csv"
    np.savetxt(path, np.random.default_rng(0).random((50, 2)), delimiter=",")
    assert main(["fit-surface", str(path), "--size", "4x4", "--params", "xy"]) == 2
    assert "needs x y z points" in capsys.readouterr().err
