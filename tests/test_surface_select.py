"""select_surface (tables, cross-validation, parsimony) and the fit-surface command."""

import json

import numpy as np
import pytest

from funcnets.cli import main
from funcnets.surface import BSplineSurface, select_surface
from funcnets.surface.select import _parsimonious


def test_parsimony_rule_prefers_fewer_control_points():
    table = np.array([[[1.00, 1.03], [1.02, 0.99]]])  # sizes (4, 5) x (4, 5)
    assert _parsimonious(table, (4, 5), (4, 5), (3,), 0.05) == (4, 4, 3)
    assert _parsimonious(table, (4, 5), (4, 5), (3,), 0.0) == (5, 5, 3)


def test_cross_validation_equals_a_manual_split():
    rng = np.random.default_rng(3)
    s, t = rng.random(200), rng.random(200)
    z = np.sin(3 * s) + t**2 + 0.01 * rng.standard_normal(200)
    sel = select_surface(z, params=(s, t), sizes=(4, 5), cv=4, seed=1)
    assert set(sel.tables) == {"train_mean", "train_rms", "cv_rms"} and sel.criterion == "cv_rms"
    folds = np.random.default_rng(1).permutation(200) % 4
    from funcnets.surface import fit_surface

    err = []
    for f in range(4):
        keep = folds != f
        surf = fit_surface(z[keep], params=(s[keep], t[keep]), size=(5, 4))
        err.append(surf(s[~keep], t[~keep])[:, 0] - z[~keep])
    ref = np.sqrt(np.mean(np.concatenate(err) ** 2))
    assert sel.tables["cv_rms"][0, 1, 0] == pytest.approx(ref, rel=1e-9)


def test_fit_surface_command(tmp_path, capsys):
    rng = np.random.default_rng(4)
    xy = rng.uniform(0, 1, (400, 2))
    pts = np.c_[xy, np.sin(2 * xy[:, 0]) * xy[:, 1]]
    src = tmp_path / "pts.csv"
    src.write_text("x,y,z\n" + "\n".join(",".join(f"{v:.12g}" for v in p) for p in pts))
    out = tmp_path / "s.json"
    assert main(["fit-surface", str(src), "--size", "5x5", "-o", str(out), "--obj", str(tmp_path / "m.obj")]) == 0
    surf = BSplineSurface.from_json(str(out))
    assert surf.size == (5, 5) and json.loads(out.read_text())["metadata"]["n_points"] == 400
    assert "distance to the data" in capsys.readouterr().out
    assert main(["fit-surface", str(src), "--size", "5by5"]) == 2
    assert "MxN" in capsys.readouterr().err
