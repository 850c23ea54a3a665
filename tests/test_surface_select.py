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


def _naive_parsimonious(table, sizes_s, sizes_t, degrees, tolerance):
    """The parsimony rule written out: the fewest control points, then the lower degree, then the
    lower error, among the cells within ``tolerance`` of the least finite error."""
    cells = [(table[k, i, j], (M, N, p)) for k, p in enumerate(degrees) for i, M in enumerate(sizes_s)
             for j, N in enumerate(sizes_t) if np.isfinite(table[k, i, j])]
    if not cells:
        return None
    least = min(e for e, _ in cells)
    near = [(M * N, p, e, (M, N, p)) for e, (M, N, p) in cells if e <= least * (1 + tolerance)]
    return min(near)[3]


def test_the_parsimony_rule_and_selects_choice_are_one_nearly_best():
    from funcnets.learn import nearly_best

    rng = np.random.default_rng(0)
    for _ in range(200):
        table = rng.uniform(1.0, 1.2, (2, 3, 4))
        table[rng.random(table.shape) < 0.3] = np.nan
        tolerance = rng.choice([0.0, 0.02, 0.1])
        assert _parsimonious(table, (4, 5, 6), (3, 4, 5, 6), (2, 3), tolerance) == \
            _naive_parsimonious(table, (4, 5, 6), (3, 4, 5, 6), (2, 3), tolerance)
        scores = [None if np.isnan(v) else v for v in table.ravel()]  # select: the first least score
        finite = [k for k, v in enumerate(scores) if v is not None]
        assert nearly_best(scores) == (min(finite, key=lambda k: scores[k]) if finite else None)


def test_a_selection_is_its_cells_fitted_one_by_one(monkeypatch):
    """Every table of select_surface (training, test and cross-validated errors) against fit_surface
    at each size on the folds of the one splitter, and its choice against the rule written out."""
    from funcnets.learn import kfold_labels
    from funcnets.surface import fit_surface, select as select_module

    rng = np.random.default_rng(5)
    s, t = rng.random(240), rng.random(240)
    z = np.sin(3 * s) * t + 0.01 * rng.standard_normal(240)
    ts, tt = rng.random(80), rng.random(80)
    zt = np.sin(3 * ts) * tt
    labels = []
    folds = select_module.kfold_labels
    monkeypatch.setattr(select_module, "kfold_labels", lambda *a: labels.append(a) or folds(*a))
    sel = select_surface(z, params=(s, t), sizes=((4, 5), (4, 6)), degrees=(2, 3), cv=3, seed=2,
                         test=(zt, (ts, tt)), progress=False)
    assert labels == [(240, 3, 2, "select_surface")]
    held = kfold_labels(240, 3, 2)
    for k, p in enumerate((2, 3)):
        for i, M in enumerate((4, 5)):
            for j, N in enumerate((4, 6)):
                surf = fit_surface(z, params=(s, t), size=(M, N), degree=p)
                test = np.abs(surf(ts, tt)[:, 0] - zt)
                cv = np.concatenate([surf_f(ts_f, tt_f)[:, 0] - z_f for surf_f, ts_f, tt_f, z_f in (
                    (fit_surface(z[held != f], params=(s[held != f], t[held != f]), size=(M, N), degree=p),
                     s[held == f], t[held == f], z[held == f]) for f in range(3))])
                expected = {"train_mean": surf.metadata["mean_error"], "train_rms": surf.metadata["rms_error"],
                            "test_mean": np.mean(test), "test_rms": np.sqrt(np.mean(test**2)),
                            "cv_rms": np.sqrt(np.mean(cv**2))}
                for name, value in expected.items():
                    assert sel.tables[name][k, i, j] == pytest.approx(value, rel=1e-9), (name, M, N, p)
    assert sel.best == _naive_parsimonious(sel.tables["test_mean"], (4, 5), (4, 6), (2, 3), 0.05)
