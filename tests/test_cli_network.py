"""The `funcnets equations` and `funcnets draw` commands."""

import subprocess
import sys

import pytest

import funcnets as fn
from funcnets.cli import main


def test_equations_of_prebuilt_model(capsys):
    assert main(["equations", "tensor_product_surface:1,1"]) == 0
    out = capsys.readouterr().out
    assert "alpha_0(s)*f*_0(t) + alpha_1(s)*f*_1(t)" in out
    assert "beta_0(t)*f_0(s) + beta_1(t)*f_1(s)" in out


def test_equations_of_network_file(tmp_path, capsys):
    path = tmp_path / "net.json"
    fn.models.associative().save(path)
    assert main(["equations", str(path), "--latex"]) == 0
    assert r"F{\left(F{\left(x,y \right)},w \right)}" in capsys.readouterr().out


def test_draw_command(tmp_path, capsys):
    out = tmp_path / "fig.png"
    assert main(["draw", "separable:1,1", "-o", str(out)]) == 0
    assert out.stat().st_size > 1000


@pytest.mark.parametrize("spec,fragment", [
    ("tensor_prodct_surface:3,3", "Did you mean 'tensor_product_surface'"),
    ("associative:x", "must be integers"),
    ("associative:3", "does not take the arguments [3]"),
    ("missing.json", "Cannot read network file"),
])
def test_user_errors_are_one_line(spec, fragment, capsys):
    assert main(["equations", spec]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err


def test_debug_shows_traceback():
    proc = subprocess.run([sys.executable, "-m", "funcnets", "--debug", "equations", "nope"],
                          capture_output=True, text=True)
    assert proc.returncode != 0 and "Traceback" in proc.stderr
