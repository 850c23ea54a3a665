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
    assert "parameters: xy" in capsys.readouterr().out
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


def test_smoothing_option_prints_what_was_chosen(tmp_path, capsys):
    rng = np.random.default_rng(3)
    x, y = rng.random((2, 600))
    path = tmp_path / "pts.csv"
    np.savetxt(path, np.c_[x, y, np.sin(3 * x) * y + 0.05 * rng.standard_normal(600)], delimiter=",")
    out = tmp_path / "s.json"
    assert main(["fit-surface", str(path), "--size", "10x10", "--params", "xy", "--smoothing", "gcv",
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "chosen by GCV" in text and "effective degrees of freedom" in text
    from funcnets.surface import BSplineSurface

    saved = BSplineSurface.from_json(out.read_text())
    assert saved.metadata["smoothing"] > 0 and "xy_frame" in saved.metadata
    assert main(["fit-surface", str(path), "--size", "10x10", "--smoothing", "0.5"]) == 0
    assert "weight 0.5 (given)" in capsys.readouterr().out


@pytest.mark.parametrize("bad", ["-1", "abc", "nan"])
def test_bad_smoothing_option(tmp_path, capsys, bad):
    path = tmp_path / "pts.csv"
    np.savetxt(path, np.random.default_rng(0).random((50, 3)), delimiter=",")
    assert main(["fit-surface", str(path), "--size", "4x4", "--smoothing", bad]) == 2
    assert "--smoothing" in capsys.readouterr().err


def test_tolerance_option_fits_to_an_error_and_says_so(height_field, tmp_path, capsys):
    out = tmp_path / "surface.json"
    assert main(["fit-surface", str(height_field), "--params", "xy", "--tolerance", "0.002",
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "tolerance 0.002 (rms): met after" in text and "interior knots in s" in text
    from funcnets.surface import BSplineSurface

    saved = BSplineSurface.from_json(out.read_text())
    assert saved.metadata["rms_error"] <= 0.002 and saved.metadata["tolerance"]["met"]
    z = np.loadtxt(height_field, delimiter=",", skiprows=1)
    assert np.sqrt(np.mean((saved.at_xy(z[:, 0], z[:, 1])[:, 2] - z[:, 2]) ** 2)) <= 0.002 * 1.001


def test_rational_option_fits_a_quarter_cylinder_exactly(tmp_path, capsys):
    """--rational: the NURBS fit of docs/nurbs.md from the command line; the oracle is the cylinder itself."""
    u, v = np.meshgrid(np.linspace(0, np.pi / 2, 30), np.linspace(0, 1, 8), indexing="ij")
    path = tmp_path / "cylinder.csv"
    np.savetxt(path, np.c_[np.cos(u).ravel(), np.sin(u).ravel(), v.ravel()], delimiter=",",
               header="x,y,z", comments="")
    out = tmp_path / "cylinder.json"
    assert main(["fit-surface", str(path), "--size", "3x3", "--degree", "2", "--rational", "--params",
                 "plane", "-o", str(out)]) == 0
    assert "NURBS weights from" in capsys.readouterr().out
    from funcnets.surface.nurbs import NURBSSurface

    surface = NURBSSurface.from_json(out.read_text())
    s, t = np.random.default_rng(0).random((2, 500))
    P = surface(s, t)  # anywhere on the patch, not only at the data: on the unit cylinder
    np.testing.assert_allclose(np.hypot(P[:, 0], P[:, 1]), 1.0, atol=1e-10)
    assert np.ptp(surface.weights) > 0.1  # rational: a polynomial net of this size cannot be a circle


@pytest.mark.parametrize("option", [["--select", "3:4"], ["--tolerance", "0.1"]])
def test_rational_option_refuses_what_it_does_not_do(tmp_path, capsys, option):
    path = tmp_path / "pts.csv"
    np.savetxt(path, np.random.default_rng(0).random((50, 3)), delimiter=",")
    args = ["fit-surface", str(path), "--rational"] + option
    assert main(args) == 2
    assert f"it is not done with {option[0]}" in capsys.readouterr().err
