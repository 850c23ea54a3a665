"""The worked examples of the learner run and reach their stated accuracy."""

import importlib.util
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _load(name):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", ["associative_operator", "generalized_associativity", "damped_oscillator"])
def test_exact_examples_reach_rounding_error(name, capsys):
    assert _load(name).main() < 1e-12
    assert "error" in capsys.readouterr().out


def test_henon_example_prints_both_methods(capsys):
    _load("henon_map").main(n=200)
    out = capsys.readouterr().out
    assert out.count("lstsq") == 2 and out.count("minimax") == 2


def test_separable_selection_example_picks_the_true_degrees(tmp_path, capsys):
    sel = _load("separable_selection").main(plot=str(tmp_path / "heat.png"))
    assert sel.best == {"m": 2, "n": 3} and (tmp_path / "heat.png").exists()


def test_user_network_example_is_close_to_the_truth(capsys):
    err = _load("user_network").main(n=800)
    assert np.max(err) < 0.05
