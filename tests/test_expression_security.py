"""Expressions from files are data: evaluated by walking their tree, bounded by what was built.

Class 1 (code runs): a Sum's index is a name sympy's code printer wrote
verbatim into the source ``lambdify`` compiled; the tree walker of
:mod:`funcnets.network._plan` prints nothing, so the payload below is an
inert name at the three entry points (``Network.load(p).evaluate``,
``funcnets simplify --verify``, ``funcnets predict`` through a Custom basis).
Class 2 (hangs): every bound of :mod:`funcnets.network.srepr` refuses its
crafted case with a FileFormatError naming the field, and the evaluation cost
is checked before evaluating.  A hypothesis grammar over the whole node set
runs in a subprocess under memory and time limits (tests/expression_grammar.py;
``FUNCNETS_FUZZ_EXAMPLES`` sets the number of examples).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets.cli import main
from funcnets.learn import FittedNetwork
from funcnets.network.families import Member
from funcnets.network.numeric import lambdify
from test_file_security import fitted_files, network_with_concrete, time_limit  # noqa: F401 (fixture)

HERE = Path(__file__).parent


def index_payload(sentinel, body="Symbol('s')"):
    """``Sum(body, (k, 0, 1))`` whose index name, printed verbatim as code, would create ``sentinel``."""
    name = (f"k in range(1)) + builtins.__import__('os').open({str(sentinel)!r}, 65) * 0 "
            f"+ builtins.sum(0 for k")
    return f"Sum({body}, Tuple(Symbol({name!r}), Integer(0), Integer(1)))"


# -- class 1: no code runs ---------------------------------------------------------------------


def test_a_sums_index_cannot_run_code_through_network_evaluate(tmp_path):
    path = tmp_path / "net.json"
    path.write_text(network_with_concrete(index_payload(tmp_path / "ran")))
    x = np.linspace(0, 1, 7)
    out = fn.Network.load(path).evaluate({"x": x}).outputs["z"]
    assert not (tmp_path / "ran").exists()
    np.testing.assert_allclose(out, 2 * x)  # the sum of s over two terms, whatever the index is called


def test_a_sums_index_cannot_run_code_through_simplify_verify(tmp_path, capsys):
    s = sympy.Symbol("s")
    net = fn.models.associative()
    g = net.function("g", known=sympy.Lambda(s, 2 * s))
    net.output("z", net.neuron(g, "x"))
    data = json.loads(net.to_json())
    entry = next(f for f in data["functions"] if f["name"] == "g")
    entry["known"]["expr"] = index_payload(tmp_path / "ran")
    path = tmp_path / "net.json"
    path.write_text(json.dumps(data))
    assert main(["simplify", str(path), "--verify"]) == 0
    assert not (tmp_path / "ran").exists()
    assert "largest output error" in capsys.readouterr().out


def test_a_sums_index_cannot_run_code_through_predict(fitted_files, tmp_path, monkeypatch):  # noqa: F811
    def write(expr, name):
        data = json.loads(json.dumps(fitted_files["custom"]))
        data["bases"]["f"]["exprs"][1] = expr
        (tmp_path / name).write_text(json.dumps(data))

    write(index_payload(tmp_path / "ran", body="Symbol('x')"), "crafted.json")
    write("Mul(Integer(2), Symbol('x'))", "plain.json")  # the same basis function, 2x, written plainly
    rng = np.random.default_rng(1)
    a, b = rng.random((2, 20))
    (tmp_path / "in.csv").write_text("a,b\n" + "\n".join(f"{float(u)!r},{float(v)!r}" for u, v in zip(a, b)) + "\n")
    monkeypatch.chdir(tmp_path)
    assert main(["predict", "crafted.json", "in.csv", "-o", "crafted.csv"]) == 0
    assert main(["predict", "plain.json", "in.csv", "-o", "plain.csv"]) == 0
    assert not (tmp_path / "ran").exists()
    crafted = np.loadtxt(tmp_path / "crafted.csv", delimiter=",", skiprows=1)
    plain = np.loadtxt(tmp_path / "plain.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(crafted, plain, rtol=1e-12)


X, Y, K, J = sympy.symbols("x y k j")


@pytest.mark.parametrize("expr", [
    sympy.Sum(X**K / (K + 1), (K, 0, 5)),
    sympy.Sum(K * X, (K, 3, 1)),  # sympy's convention for a reversed range: minus the sum from 2 to 2
    sympy.Sum(X**K * Y**J, (K, 0, 3), (J, 1, 2)),
    sympy.Piecewise((X, X < 0.3), (Y**2, Y > 0.5), (1, True)),
    sympy.Piecewise((1, sympy.And(X > 0.2, sympy.Or(Y < 0.3, sympy.Not(X > 0.9)))), (0, True)),
    sympy.Heaviside(X - 0.5) + sympy.Heaviside(Y - 0.5, 0) + sympy.sign(X - Y),
    sympy.acot(X - 0.5) + sympy.coth(X + 1) + sympy.sec(X) * sympy.csc(Y + 1) * sympy.cot(X + 1),
    sympy.Min(X, Y, 0.4) + sympy.Max(X, 2 * Y) + sympy.atan2(Y - 0.5, X - 0.5),
    sympy.floor(3 * X) + sympy.ceiling(2 * Y) + sympy.Abs(X - Y) + sympy.sqrt(X) * sympy.log(Y + 1),
    sympy.asinh(X) + sympy.acosh(X + 1) + sympy.atanh(X / 2) + sympy.sech(Y) + sympy.csch(Y + 1) + sympy.pi,
])
def test_the_tree_walker_agrees_with_sympy_substitution(expr):
    rng = np.random.default_rng(2)
    x, y = rng.random((2, 40))
    got = np.broadcast_to(lambdify((X, Y), expr)(x, y), x.shape)
    want = [float(expr.subs({X: u, Y: v}).doit()) for u, v in zip(x, y)]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_family_members_are_bound_by_name_and_an_unbound_one_is_named():
    f = sympy.Symbol("f")
    expr = sympy.Sum(Member(f, K, X) * 2**K, (K, 0, 2)) + Member(f, 1, Y)
    table = {"f_0": np.sin, "f_1": np.cos, "f_2": np.exp}
    x, y = np.linspace(0, 1, 5), np.linspace(1, 2, 5)
    np.testing.assert_allclose(lambdify((X, Y), expr, table)(x, y),
                               np.sin(x) + 2 * np.cos(x) + 4 * np.exp(x) + np.cos(y))
    with pytest.raises(fn.DataError, match="calls the function 'f_2'"):
        lambdify((X, Y), expr, {"f_0": np.sin, "f_1": np.cos})


# -- class 2: bounds on what was built ----------------------------------------------------------


@pytest.mark.parametrize("text, fragment", [
    ("Mul(Symbol('s'), Float('1e999999', precision=53))", "beyond double precision"),
    ("Mul(Symbol('s'), Float('1e99999999', precision=53))", "beyond double precision"),  # hung sympy
    ("Mul(Symbol('s'), Float('1.8e308', precision=53))", "not a finite double"),
    ("Mul(Symbol('s'), Float('inf', precision=53))", "not a decimal number"),
    ("Add(Symbol('s'), nan)", "nan (not a number)"),
    ("Add(Symbol('s'), zoo)", "zoo (not a number)"),
    ("Pow(Mul(Integer(3), Symbol('s')), Integer(1000))", "more than 400 digits"),
    ("Pow(Pow(Pow(Mul(Integer(7), Symbol('s')), Integer(99)), Integer(99)), Integer(99))", "more than 400 digits"),
    ("Pow(Pow(Mul(Symbol('t'), Symbol('s')), Integer(100)), Integer(100))", "exponent beyond"),
    ("Mul(Pow(Symbol('s'), Integer(1000)), Pow(Symbol('s'), Integer(1000)))", "exponent beyond"),
    ("Max(" + ", ".join(f"Rational({i}, {i + 1})" for i in range(1, 3000)) + ", Symbol('s'))", "Max of"),
    ("Min(" + ", ".join(f"Add(Symbol('s'), Integer({i}))" for i in range(9)) + ")", "Min of 9 arguments"),
    ("Max(Max(" + ", ".join(f"Symbol('t{i}')" for i in range(5)) + "), Max("
     + ", ".join(f"Symbol('t{i}')" for i in range(5, 10)) + "))", "Max of 10 arguments"),
    ("Sum(Sum(Symbol('s'), Tuple(Symbol('k'), Integer(0), Integer(9999999))), "
     "Tuple(Symbol('j'), Integer(0), Integer(9999999)))", "nested sums of more than"),
    ("Sum(Symbol('s'), Tuple(Symbol('k'), Integer(10000000), Integer(-100000000)))", "more than 10000000 terms"),
    ("Add(" * 150 + "Add(" + ", ".join(f"Symbol('s{i}')" for i in range(2000)) + ")"
     + ", Symbol('s'))" * 150, "to build"),
    ("Member(Symbol('s'), Integer(0), Symbol('s'))", "the function 's_0' is not one of the functions"),
    # found by the grammar: sympy's floor evaluates a Sum's integer part (1.5 s each, 17 s for six)
    ("Add(" + ", ".join(f"floor(Sum(Integer({k}), Tuple(Symbol('j'), Integer(0), Integer(1000))))"
                        for k in range(3, 9)) + ")", "a floor of a Sum"),
    ("ceiling(Sum(Symbol('s'), Tuple(Symbol('j'), Integer(0), Integer(9))))", "a ceiling of a Sum"),
])
def test_crafted_concrete_forms_are_refused_by_name_at_load(text, fragment):
    with time_limit(10), pytest.raises(fn.FileFormatError) as info:
        fn.Network.from_json(network_with_concrete(text, args=("s", "t", *(f"t{i}" for i in range(10)))))
    message = str(info.value)
    assert fragment in message and "'known'.'expr'" in message and "function 'g'" in message


def test_a_sum_too_long_to_evaluate_is_refused_before_evaluating():
    text = "Sum(Symbol('s'), Tuple(Symbol('k'), Integer(0), Integer(9999999)))"
    net = fn.Network.from_json(network_with_concrete(text))  # a valid expression: it loads
    with time_limit(10), pytest.raises(fn.DataError, match="concrete form of function 'g' is a sum of 10000000"):
        net.evaluate({"x": np.linspace(0, 1, 2000)})


def test_a_sum_on_too_many_points_is_refused_before_evaluating():
    text = "Sum(Mul(Symbol('s'), Symbol('k')), Tuple(Symbol('k'), Integer(0), Integer(99999)))"
    net = fn.Network.from_json(network_with_concrete(text))
    np.testing.assert_allclose(net.evaluate({"x": np.ones(3)}).outputs["z"], 99999 * 100000 / 2)
    with time_limit(10), pytest.raises(fn.DataError, match="on each of 20000 points"):
        net.evaluate({"x": np.ones(20000)})


def test_a_declared_tensor_too_large_is_refused_before_anything_is_built():
    args = [f"u{i}" for i in range(60000)]
    data = {"format": "funcnets.network", "version": 2, "name": "huge", "functions": [],
            "nodes": [{"kind": "neuron", "name": "T", "function": "TENSOR", "operator": True,
                       "args": args, "shape": [30000, 30000], "constants": "P"}]}
    with time_limit(10), pytest.raises(fn.FileFormatError, match='"shape" of the tensor neuron .* 30000 x 30000'):
        fn.Network.from_json(json.dumps(data))


def test_a_tensor_too_large_to_write_out_stays_indexed():
    net = fn.Network("t")
    s, t = net.inputs("s", "t")
    rows = [net.neuron(f, s) for f in net.functions("f", 65, known=True)]
    cols = [net.neuron(g, t) for g in net.functions("g", 65, known=True)]
    net.output("z", net.tensor(rows, cols))
    assert isinstance(net.expressions(indexed=True)["z"][0], sympy.Sum)
    with time_limit(10), pytest.raises(fn.NetworkStructureError, match=r"65 x 65 = 4225 members .*\(indexed=True\)"):
        net.expressions()


def test_expression_grammar_only_refuses_by_name_within_time_and_memory(tmp_path):
    # a fixed set of examples by default (CI must not fail at random); FUNCNETS_FUZZ_EXAMPLES=N explores anew
    examples = int(os.environ.get("FUNCNETS_FUZZ_EXAMPLES", "300"))
    mode = "random" if "FUNCNETS_FUZZ_EXAMPLES" in os.environ else "fixed"
    run = subprocess.run([sys.executable, str(HERE / "expression_grammar.py"), str(examples), str(tmp_path), mode],
                         capture_output=True, text=True, timeout=60 + examples, cwd=HERE)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert f"examples {examples}:" in run.stdout and not (tmp_path / "ran").exists()
