"""Progress bars of the in-memory surface runs: the sizes of a selection and the foot-point rounds of a
``"plane"`` fit, each one :func:`funcnets._progress.progress` bar; ``progress=False``,
``FUNCNETS_PROGRESS=0`` and the command's ``--no-progress`` turn them off.

Oracles: the cells a selection tabulates and the rounds a fit is asked for (counted by a recording
stand-in for the bar), and the environment the command leaves behind.
"""

import os

import numpy as np
import pytest

import funcnets as fn
import funcnets.surface.learner as learner_module
import funcnets.surface.select as select_module
from funcnets import _progress
from funcnets.cli import main


class _Bars:
    """Stands in for ``progress``: records every bar (its total, steps, description and switch)."""

    def __init__(self):
        self.bars = []

    def __call__(self, iterable, total=None, desc=None, enabled=True):
        bar = {"total": total, "desc": desc, "enabled": enabled, "steps": 0,
               "switch": os.environ.get(_progress.ENV_VARIABLE)}
        self.bars.append(bar)
        for item in iterable:
            bar["steps"] += 1
            yield item


def _heights(n=300, seed=0):
    rng = np.random.default_rng(seed)
    s, t = rng.random(n), rng.random(n)
    return s, t, np.sin(3 * s) * np.cos(2 * t) + 0.01 * rng.standard_normal(n)


def test_a_selection_shows_one_bar_over_its_cells(monkeypatch):
    bars = _Bars()
    monkeypatch.setattr(select_module, "progress_bar", bars)
    s, t, z = _heights()
    sel = fn.surface.select_surface(z, params=(s, t), sizes=(range(4, 7), range(4, 6)), degrees=(2, 3), cv=3)
    (bar,) = bars.bars
    cells = sum(np.isfinite(sel.tables["cv_rms"]).ravel()) + len(sel.failures)
    assert bar["total"] == bar["steps"] == cells == 2 * 3 * 2 and bar["enabled"] and bar["desc"]
    fn.surface.select_surface(z, params=(s, t), sizes=range(4, 6), progress=False)
    assert bars.bars[-1]["enabled"] is False


def test_a_plane_fit_shows_its_foot_point_rounds(monkeypatch):
    bars = _Bars()
    monkeypatch.setattr(learner_module, "progress", bars)
    s, t, z = _heights(400)
    points = np.column_stack([s, t, 0.2 * z])
    fn.surface.fit_surface(points, params="plane", size=6, iterations=3)
    assert [(b["total"], b["steps"]) for b in bars.bars] == [(3, 3)]
    fn.surface.fit_surface(points, params=(s, t), size=6)  # given parameters: no rounds, no bar
    assert len(bars.bars) == 1


def test_the_switch_silences_the_bar(monkeypatch):
    monkeypatch.setenv(_progress.ENV_VARIABLE, "0")
    items = range(3)
    assert _progress.progress(items, total=3, desc="x") is items
    monkeypatch.setenv(_progress.ENV_VARIABLE, "1")
    assert _progress.progress(items, total=3, desc="x") is not items  # a bar (tqdm hides it off a terminal)


@pytest.mark.parametrize("before, after, switch", [(["--no-progress"], [], "0"), ([], ["--no-progress"], "0"),
                                                   ([], [], None)],
                         ids=["--no-progress before the command", "after it", "default"])
def test_the_command_switch_holds_while_the_command_runs(before, after, switch, monkeypatch, tmp_path, capsys):
    monkeypatch.delenv(_progress.ENV_VARIABLE, raising=False)
    bars = _Bars()
    monkeypatch.setattr(select_module, "progress_bar", bars)
    s, t, z = _heights(400)
    path = tmp_path / "points.csv"
    np.savetxt(path, np.column_stack([s, t, z]), delimiter=",", header="x,y,z", comments="")
    assert main([*before, "fit-surface", str(path), "--params", "xy", "--select", "4:5", *after]) == 0
    assert [b["switch"] for b in bars.bars] == [switch]
    assert _progress.ENV_VARIABLE not in os.environ  # restored after the command
    assert "best (M, N)" in capsys.readouterr().out


def test_a_banded_gcv_search_counts_its_factorizations(monkeypatch):
    """The banded search ticks a counter once per factorization (the trial weights it evaluated)."""
    from scipy.interpolate import BSpline as ScipyBSpline

    from funcnets.learn.smoothing import _search, choose_weight, thin_plate_penalty
    from funcnets.learn.tensor import grid_normal_equations

    counted = []

    class _Counter:
        def __init__(self, desc, enabled=True):
            counted.append({"desc": desc, "ticks": 0})

        def __enter__(self):
            return lambda: counted[-1].__setitem__("ticks", counted[-1]["ticks"] + 1)

        def __exit__(self, *exc):
            return False

    monkeypatch.setattr(_search, "counter", _Counter)
    monkeypatch.setattr(_search, "BANDED_ABOVE", 50)
    basis = fn.bases.BSpline(9, domain=(0, 1))
    x = np.linspace(0, 1, 25)
    B = ScipyBSpline.design_matrix(x, np.asarray(basis.knots), 3).toarray()
    z = np.sin(3 * x)[:, None] * np.cos(2 * x)[None, :] + 0.05 * np.random.default_rng(0).random((25, 25))
    _, info = choose_weight(grid_normal_equations(B, B, z), thin_plate_penalty(basis, basis, 2))
    (bar,) = counted
    assert bar["desc"] and bar["ticks"] == len(info["weights"]) > 0


def test_the_switch_silences_the_counter(monkeypatch):
    monkeypatch.setenv(_progress.ENV_VARIABLE, "0")
    with _progress.counter("x") as tick:
        assert tick() is None
    monkeypatch.setenv(_progress.ENV_VARIABLE, "1")
    with _progress.counter("x") as tick:
        tick()  # a bar (tqdm hides it off a terminal)
