"""The `funcnets simplify` command."""

import json

import funcnets as fn
from funcnets.cli import main


def test_simplify_prints_derivation_and_constraints(capsys):
    assert main(["simplify", "associative"]) == 0
    out = capsys.readouterr().out
    assert "associativity at 'u'" in out
    assert "F(x, y) = f^-1(f(x) + f(y))" in out
    assert "Uniqueness constraints:\n  f(x_0) = a" in out
    assert "u = f^-1(f(w) + f(x) + f(y))" in out


def test_simplify_writes_network_and_drawing(tmp_path, capsys):
    out, fig = tmp_path / "fig2.json", tmp_path / "fig2.png"
    assert main(["simplify", "tensor_product_surface:2,1", "-o", str(out), "--draw", str(fig)]) == 0
    net = fn.Network.load(out)
    assert net.constants == tuple(f"P_{i}_{j}" for i in range(3) for j in range(2))
    assert net.equations() == []
    assert fig.stat().st_size > 1000
    assert json.loads(out.read_text())["name"] == "tensor_product_surface(2, 1)"


def test_simplify_latex_and_verify(capsys):
    assert main(["simplify", "generalized_associative", "--latex", "--verify"]) == 0
    out = capsys.readouterr().out
    assert r"\paragraph{Simplification of the network 'generalized\_associative'}" in out
    assert r"k^{-1}" in out or "k^-1" in out
    assert "ok  step 1 (generalized_associativity)" in out


def test_simplify_of_a_network_file_that_nothing_matches(tmp_path, capsys):
    net = fn.Network("plain")
    x, y = net.inputs("x", "y")
    F = net.function("F", arity=2)
    net.output("u", net.neuron(F, net.neuron(F, x, y), x), net.neuron(F, x, net.neuron(F, y, x)))
    path = tmp_path / "plain.json"
    net.save(path)
    assert main(["simplify", str(path)]) == 0
    out = capsys.readouterr().out
    assert "No theorem of the registry applies to the network 'plain'" in out
    assert "Unsolved equations:" in out


def test_simplify_user_error_is_one_line(capsys):
    assert main(["simplify", "asociative"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Did you mean 'associative'" in err


def test_simplify_reads_an_equation_and_writes_the_network_it_implies(tmp_path, capsys):
    out = tmp_path / "quadratic.json"
    assert main(["simplify", "f(x+y) + f(x-y) = 2*f(x) + 2*f(y)", "--verify", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "quadratic_equation at 'z'" in text
    assert "f(t) = c*t**2" in text
    assert "ok  step 1 (quadratic_equation)" in text
    assert fn.Network.load(out).equations() == []

