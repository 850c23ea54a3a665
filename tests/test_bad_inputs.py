"""The table of bad inputs: each row is an input that funcnets must refuse.

One parametrized table, :data:`CASES`.  A row gives a factory (a function of
a temporary folder that feeds the bad input to funcnets), the exact
``FuncNetError`` subclass (or warning class) expected and a fragment that the
message must contain.  Rows where funcnets does not yet give the right error
are marked ``xfail(strict=True)`` with the reason, so they flip when fixed.

Every message is also checked to be one line (the CLI prints it as is).
"""

import json
import warnings
from dataclasses import dataclass

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets.files import atomic_write, read_points


@dataclass
class Case:
    id: str
    factory: object  # callable(tmp_path) that feeds the bad input
    expected: type  # the exact FuncNetError subclass, or a FuncNetWarning subclass
    fragment: str  # must appear in the message
    xfail: str = None  # reason, where funcnets does not pass yet


CASES = []


def case(id, expected, fragment, xfail=None):
    """Decorator adding the decorated factory to the table."""

    def add(factory):
        CASES.append(Case(id, factory, expected, fragment, xfail))
        return factory

    return add


# ------------------------------------------------------------------ helpers


def xy_network(name="n"):
    net = fn.Network(name)
    x, y = net.inputs("x", "y")
    return net, x, y


def surface_json():
    return fn.models.tensor_product_surface(2, 2).to_json()


def edited(edit):
    """The JSON of a prebuilt network after ``edit(dict)``, read back."""
    data = json.loads(surface_json())
    edit(data)
    return fn.Network.from_json(json.dumps(data))


def first(data, kind, **where):
    """The first node of ``kind`` in a network dict whose fields match ``where``."""
    for node in data["nodes"]:
        if node["kind"] == kind and all(node.get(k) == v for k, v in where.items()):
            return node
    raise LookupError(kind)


def network_file(**fields):
    data = {"format": "funcnets.network", "version": 1, "name": "e", "functions": [], "nodes": []}
    data.update(fields)
    return fn.Network.from_json(json.dumps(data))


def points_file(tmp_path, name, text):
    path = tmp_path / name
    atomic_write(path, text)
    return path


# ------------------------------------------------------- the network builder


@case("builder: cycle", fn.NetworkStructureError, "would close the cycle g#0 -> m -> g#0")
def _(tmp_path):
    net = fn.Network("c")
    x = net.input("x")
    f, g = net.function("f"), net.function("g")
    m = net.unit("m", net.neuron(f, x))
    net.connect(net.neuron(g, m), m)


@case("builder: unit of another network", fn.NetworkStructureError,
      "Unit 'x' belongs to network 'a', not to 'b'")
def _(tmp_path):
    a, b = fn.Network("a"), fn.Network("b")
    b.neuron(b.function("f"), a.input("x"))


@case("builder: function of another network", fn.NetworkStructureError,
      "Function 'f' belongs to 'b', not to network 'a'")
def _(tmp_path):
    a, b = fn.Network("a"), fn.Network("b")
    a.neuron(b.function("f"), a.input("x"))


@case("builder: unknown unit name suggests close names", fn.NetworkStructureError,
      "has no unit named 'sigm' to use as an input of neuron 'f#0'. Did you mean 'sigma'?")
def _(tmp_path):
    net = fn.Network("a")
    net.inputs("sigma", "tau")
    net.neuron(net.function("f"), "sigm")


@case("builder: unknown unit in expression()", fn.NetworkStructureError,
      "The network 'n' has no unit named 'q'")
def _(tmp_path):
    xy_network()[0].expression("q")


@case("builder: wrong arity", fn.NetworkStructureError,
      "Function 'F' was declared with arity 2 but neuron 'F#0' links 1 unit(s) into it")
def _(tmp_path):
    net, x, y = xy_network()
    net.neuron(net.function("F", arity=2), x)


@case("builder: a function declared again with another arity", fn.NetworkStructureError,
      "already has a function named 'F' (arity 2). Reuse that function object")
def _(tmp_path):
    net = fn.Network("n")
    net.function("F", arity=2)
    net.function("F", arity=3)


@case("builder: arity out of range", fn.NetworkStructureError,
      "The 'arity' parameter of function 'F' must be an int >= 1. Got 0 instead.")
def _(tmp_path):
    fn.Network("n").function("F", arity=0)


@case("builder: arity of the wrong type", fn.NetworkStructureError,
      "The 'arity' parameter of function 'F' must be an int >= 1. Got '2' instead.")
def _(tmp_path):
    fn.Network("n").function("F", arity="2")


@case("builder: duplicate unit name", fn.NetworkStructureError,
      "The network 'n' already has a unit named 'x'. Choose another name.")
def _(tmp_path):
    xy_network()[0].input("x")


@case("builder: neuron named like a unit", fn.NetworkStructureError,
      "already has a unit named 'x'")
def _(tmp_path):
    net, x, y = xy_network()
    net.neuron(net.function("f"), y, name="x")


@case("builder: link into an input", fn.NetworkStructureError,
      "Cannot link 'f#0' into input unit 'y': inputs receive data, not links")
def _(tmp_path):
    net, x, y = xy_network()
    net.connect(net.neuron(net.function("f"), x), y)


@case("builder: link into a finished neuron", fn.NetworkStructureError,
      "Cannot link 'y' into neuron 'f#0' after it was made")
def _(tmp_path):
    net, x, y = xy_network()
    net.connect(y, net.neuron(net.function("f"), x))


@case("builder: neuron fed by an output", fn.NetworkStructureError,
      "Neuron 'f#1' links from output unit 'z'. Outputs end the network")
def _(tmp_path):
    net, x, y = xy_network()
    f = net.function("f")
    z = net.output("z", net.neuron(f, x))
    net.neuron(f, z)


@case("builder: output with no link", fn.NetworkStructureError,
      "The output unit 'z' has no link into it.")
def _(tmp_path):
    xy_network()[0].output("z")


@case("builder: storing unit with no link", fn.NetworkStructureError,
      "The intermediate unit 'm' has no link into it.")
def _(tmp_path):
    xy_network()[0].unit("m")


@case("builder: network with no output", fn.NetworkStructureError,
      "The network 'n' has no output unit. Add one with net.output(name, unit).")
def _(tmp_path):
    net, x, y = xy_network()
    net.neuron(net.function("f"), x)
    net.validate()


@case("builder: unused input", fn.UnusedInputWarning,
      "Input 'y' of network 'n' feeds no neuron or unit; link it or remove it.")
def _(tmp_path):
    net, x, y = xy_network()
    net.output("z", net.neuron(net.function("f"), x))
    net.equations()


@case("builder: not a unit", fn.NetworkStructureError,
      "An input of neuron 'f#0' must be a unit of network 'n'")
def _(tmp_path):
    net = fn.Network("n")
    net.neuron(net.function("f"), 3)


@case("builder: not a function", fn.NetworkStructureError,
      "The function of a neuron must be a neural function of network 'n'")
def _(tmp_path):
    net, x, y = xy_network()
    net.neuron(len, x)


@case("builder: inverse of a function of two arguments", fn.NetworkStructureError,
      "Function 'F' has arity 2; only functions of one argument have an inverse")
def _(tmp_path):
    fn.Network("n").function("F", arity=2).inverse


@case("builder: bad unit name", fn.NetworkStructureError,
      "must be a non-empty str without spaces, commas, brackets or '#'. Got 'x y' instead.")
def _(tmp_path):
    fn.Network("n").input("x y")


@case("builder: empty network name", fn.NetworkStructureError,
      "The 'name' parameter of Network must be a non-empty str. Got '' instead.")
def _(tmp_path):
    fn.Network("")


@case("builder: family of zero functions", fn.NetworkStructureError,
      "The 'count' parameter of functions('f', ...) must be an int >= 1. Got 0 instead.")
def _(tmp_path):
    fn.Network("n").functions("f", 0)


@case("builder: sum of nothing", fn.NetworkStructureError,
      "Neuron '+#0' (fn.SUM) needs at least one input link.")
def _(tmp_path):
    fn.Network("n").neuron(fn.SUM)


@case("builder: weights count", fn.NetworkStructureError,
      "Neuron '+#0' has 2 input link(s) but 1 weight(s). Give one weight per link.")
def _(tmp_path):
    net, x, y = xy_network()
    net.neuron(fn.SUM, x, y, weights=["c"])


@case("builder: weights on a product", fn.NetworkStructureError,
      "only fn.SUM neurons take link weights")
def _(tmp_path):
    net, x, y = xy_network()
    net.neuron(fn.PRODUCT, x, y, weights=[1, 2])


@case("builder: weight named like an input", fn.NetworkStructureError,
      "the weight 'x' has the name of an input unit")
def _(tmp_path):
    net, x, y = xy_network()
    net.neuron(fn.SUM, x, y, weights=["x", 1])


@case("builder: weight Symbol named like an input", fn.NetworkStructureError,
      "the weight 'x' has the name of an input unit")
def _(tmp_path):
    net, x, y = xy_network()
    net.neuron(fn.SUM, x, y, weights=[sympy.Symbol("x"), 1])


@case("builder: weight that is an expression", fn.NetworkStructureError,
      "weight x + 1 is neither a constant name nor a number")
def _(tmp_path):
    net, x, y = xy_network()
    net.neuron(fn.SUM, x, y, weights=[sympy.Symbol("x") + 1, 1])


@case("builder: concrete form of another arity", fn.NetworkStructureError,
      "The concrete form of function 'g' takes 2 argument(s) but the function was declared "
      "with arity 1")
def _(tmp_path):
    t, u = sympy.symbols("t u")
    fn.Network("n").function("g", known=sympy.Lambda((t, u), t * u))


@case("builder: concrete form that is a Python callable", fn.NetworkStructureError,
      "The 'known' parameter of function 'g' must be None (unknown), True (given later) or a "
      "sympy expression / Lambda")
def _(tmp_path):
    fn.Network("n").function("g", known=lambda t: t * t)


@case("builder: duplicate link", fn.NetworkStructureError,
      "Unit 'f#0' is already linked into 'z'")
def _(tmp_path):
    net, x, y = xy_network()
    z = net.output("z", net.neuron(net.function("f"), x))
    net.connect("f#0", z)


# ------------------------------------------------------------ network JSON

_TEXT = surface_json()


@case("network JSON: empty text", fn.FileFormatError,
      "Network file is not valid JSON (line 1, column 1: Expecting value); it may be truncated")
def _(tmp_path):
    fn.Network.from_json("")


@case("network JSON: truncated in the middle", fn.FileFormatError,
      "Network file is not valid JSON (line ")
def _(tmp_path):
    fn.Network.from_json(_TEXT[: len(_TEXT) // 2])


@case("network JSON: last bracket missing", fn.FileFormatError, "it may be truncated")
def _(tmp_path):
    fn.Network.from_json(_TEXT.rstrip()[:-1])


@case("network JSON: truncated file names the file", fn.FileFormatError, "net.json: Network file")
def _(tmp_path):
    atomic_write(tmp_path / "net.json", _TEXT[:100])
    fn.Network.load(tmp_path / "net.json")


@case("network JSON: missing file", fn.FileFormatError, "Cannot read network file")
def _(tmp_path):
    fn.Network.load(tmp_path / "nothere.json")


@case("network JSON: another kind of file", fn.FileFormatError,
      'This is not a funcnets network file (expected "format": "funcnets.network")')
def _(tmp_path):
    fn.Network.from_json('{"points": [1, 2, 3]}')


@case("network JSON: newer version", fn.FileFormatError,
      "Network file version 9 is not supported (this funcnets reads 1)")
def _(tmp_path):
    edited(lambda d: d.update(version=9))


@case("network JSON: a field removed", fn.FileFormatError,
      "Network file: the file has no field 'nodes'. Is the file complete?")
def _(tmp_path):
    edited(lambda d: d.pop("nodes"))


@case("network JSON: arity edited to a str", fn.FileFormatError,
      "field 'arity' of function 'f_0' has the wrong type (str)")
def _(tmp_path):
    edited(lambda d: d["functions"][0].update(arity="2"))


@case("network JSON: function used with another arity", fn.FileFormatError,
      "Function 'f_0' was declared with arity 2 but neuron 'f_0#0' links 1 unit(s) into it")
def _(tmp_path):
    edited(lambda d: d["functions"][0].update(arity=2))


@case("network JSON: link to an unknown unit", fn.FileFormatError,
      "has no unit named 'nope' to use as an input of neuron 'alpha_0#0'")
def _(tmp_path):
    edited(lambda d: first(d, "neuron", name="alpha_0#0").update(args=["nope"]))


@case("network JSON: unknown node kind", fn.FileFormatError,
      "Network file: node 's' has unknown kind 'blob'")
def _(tmp_path):
    edited(lambda d: d["nodes"][0].update(kind="blob"))


@case("network JSON: output with no link", fn.FileFormatError,
      "The output 'P' has no link into it")
def _(tmp_path):
    edited(lambda d: first(d, "output").update(links=[]))


@case("network JSON: duplicate node", fn.FileFormatError, "already has a unit named 's'")
def _(tmp_path):
    edited(lambda d: d["nodes"].append(d["nodes"][0]))


@case("network JSON: undeclared function", fn.FileFormatError,
      "uses undeclared function 'alpha_0'")
def _(tmp_path):
    edited(lambda d: d.update(functions=[f for f in d["functions"] if f["name"] != "alpha_0"]))


@case("network JSON: unparsable concrete form", fn.FileFormatError,
      "the concrete form of function 'g' is not a sympy expression (SyntaxError",
      xfail="the message repeats itself: \"the concrete form of function 'g' is not a sympy "
            "expression (not a sympy expression (SyntaxError))\"; the inner reason should "
            "be given once")
def _(tmp_path):
    network_file(functions=[{"name": "g", "arity": 1, "known": {"args": ["t"], "expr": "Add(("}}])


@case("network JSON: concrete form argument names not str", fn.FileFormatError,
      "the 'args' field of the concrete form of function 'g' must list argument names")
def _(tmp_path):
    network_file(functions=[{"name": "g", "arity": 1,
                             "known": {"args": [1], "expr": "Symbol('t')"}}])


@case("network JSON: code in a concrete form is not run", fn.FileFormatError,
      "the concrete form of function 'g' is not a sympy expression (unexpected Attribute")
def _(tmp_path):
    network_file(functions=[{"name": "g", "arity": 1,
                             "known": {"args": ["t"], "expr": "__import__('os').getpid()"}}])


@case("network JSON: family edited to a number", fn.FileFormatError,
      "function 'g' has an invalid family 3 / index 'q'")
def _(tmp_path):
    network_file(functions=[{"name": "g", "arity": 1, "known": None, "family": 3, "index": "q"}])


@case("network JSON: weight value that is a symbol", fn.FileFormatError,
      "of node 's' must be a number; unknown constants are written {\"constant\": name}")
def _(tmp_path):
    network_file(nodes=[{"kind": "input", "name": "x"},
                        {"kind": "neuron", "name": "s", "function": "SUM", "operator": True,
                         "args": ["x"], "weights": [{"value": "Symbol('x')"}]}])


@case("network JSON: deeply nested garbage", fn.FileFormatError,
      "its JSON is nested too deeply")
def _(tmp_path):
    fn.Network.from_json("[" * 100000)


@case("network JSON: not text", fn.FileFormatError,
      "Network JSON must be str or bytes. Got NoneType.")
def _(tmp_path):
    fn.Network.from_json(None)


# ------------------------------------------------------------- point files


@case("points: row with a missing column", fn.FileFormatError,
      "points.csv, line 3: expected 3 columns (as on line 2), got 2: '1,0'")
def _(tmp_path):
    read_points(points_file(tmp_path, "points.csv", "x,y,z\n0,0,1\n1,0\n"))


@case("points: non-numeric token", fn.FileFormatError,
      "points.csv, line 4: '1.0.0' is not a number")
def _(tmp_path):
    read_points(points_file(tmp_path, "points.csv", "# scan\n0 0 1\n\n1 0 1.0.0\n"))


@case("points: NaN", fn.FileFormatError, "points.txt, line 2: 'NaN' is not finite")
def _(tmp_path):
    read_points(points_file(tmp_path, "points.txt", "0;0;1\n0;NaN;1\n"))


@case("points: empty file", fn.FileFormatError, "points.csv holds no points")
def _(tmp_path):
    read_points(points_file(tmp_path, "points.csv", ""))


@case("points: truncated XYZ", fn.FileFormatError,
      "cloud.xyz, line 1: the file declares 4 points but holds 2")
def _(tmp_path):
    read_points(points_file(tmp_path, "cloud.xyz", "4\nscan\n0 0 1\n1 0 2\n"))


@case("points: wrong number of coordinates", fn.DataError,
      "has 2 columns per point; 3 are needed. Got points of shape (2, 2)")
def _(tmp_path):
    read_points(points_file(tmp_path, "points.csv", "0,0\n1,1\n"), dim=3)


@case("points: 1-D npy array", fn.DataError,
      "holds an array of shape (6,); points must be 2-D, (n, d)")
def _(tmp_path):
    np.save(tmp_path / "p.npy", np.zeros(6))
    read_points(tmp_path / "p.npy")


# ---------------------------------------------------------------------- CLI


def cli_load(spec):
    from funcnets.cli import load_network

    return load_network(spec)


@case("CLI: unknown model suggests close names", fn.ParameterError,
      "Unknown model 'tensor_prodct_surface'. Did you mean 'tensor_product_surface'?")
def _(tmp_path):
    cli_load("tensor_prodct_surface:3,3")


@case("CLI: unknown model lists the models", fn.ParameterError,
      "Prebuilt models: additive, associative, generalized_associative, separable, "
      "tensor_product_surface; or give a network file ending in .json")
def _(tmp_path):
    cli_load("zzz")


@case("CLI: model argument not an int", fn.ParameterError,
      "Model arguments must be integers, as in 'tensor_product_surface:5,5'. Got 'x'")
def _(tmp_path):
    cli_load("tensor_product_surface:3,x")


@case("CLI: model argument out of range", fn.ParameterError,
      "The 'm' parameter of tensor_product_surface must be an int >= 0. Got -1 instead.")
def _(tmp_path):
    cli_load("tensor_product_surface:-1,2")


@case("CLI: too few model arguments", fn.ParameterError,
      "Model 'tensor_product_surface' does not take the arguments [3]")
def _(tmp_path):
    cli_load("tensor_product_surface:3")


@case("CLI: truncated network file", fn.FileFormatError, "net.json: Network file is not valid JSON")
def _(tmp_path):
    atomic_write(tmp_path / "net.json", _TEXT[:-10])
    cli_load(str(tmp_path / "net.json"))


# ------------------------------------------------------------------ the test


@pytest.mark.parametrize(
    "row",
    [pytest.param(c, id=c.id, marks=[pytest.mark.xfail(strict=True, reason=c.xfail)] if c.xfail else [])
     for c in CASES],
)
def test_bad_input(row, tmp_path):
    if issubclass(row.expected, Warning):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            row.factory(tmp_path)
        messages = [str(w.message) for w in caught if type(w.message) is row.expected]
        assert messages, f"no {row.expected.__name__}; got {[str(w.message) for w in caught]}"
        assert any(row.fragment in m for m in messages), messages
        return
    with pytest.raises(Exception) as info:
        row.factory(tmp_path)
    error = info.value
    assert type(error) is row.expected, f"{type(error).__name__}: {error}"
    assert row.fragment in str(error)
    assert "\n" not in str(error)


def test_the_table_has_one_row_per_id():
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))


# ------------------------------------------- the CLI's handling of user errors

#: Command lines that are user errors, each with a fragment of its message.
CLI_ERRORS = [
    (["equations", "tensor_prodct_surface:3,3"], "Did you mean 'tensor_product_surface'?"),
    (["equations", "additive:0"], "The 'k' parameter of additive must be an int >= 1"),
    (["equations", "missing.json"], "Cannot read network file 'missing.json'"),
    (["draw", "nothing_like_it", "-o", "x.png"], "Unknown model 'nothing_like_it'"),
]


@pytest.mark.parametrize("argv, fragment", CLI_ERRORS, ids=[" ".join(a) for a, _ in CLI_ERRORS])
def test_cli_user_error_is_one_line_and_status_2(argv, fragment, capsys, tmp_path, monkeypatch):
    from funcnets.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith("funcnets: error: ")
    assert captured.err.count("\n") == 1 and captured.err.endswith("\n")
    assert fragment in captured.err
    assert "Traceback" not in captured.err + captured.out


@pytest.mark.parametrize("argv, fragment", CLI_ERRORS[:1], ids=["unknown model"])
def test_cli_debug_shows_the_traceback(argv, fragment, tmp_path):
    import os
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=root)
    code = "import sys; from funcnets.cli import main; sys.exit(main(sys.argv[1:]))"
    plain = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                           cwd=tmp_path, env=env, timeout=120)
    debug = subprocess.run([sys.executable, "-c", code, "--debug", *argv], capture_output=True,
                           text=True, cwd=tmp_path, env=env, timeout=120)
    assert plain.returncode == 2
    assert plain.stderr.strip().count("\n") == 0 and "Traceback" not in plain.stderr
    assert debug.returncode != 0
    assert "Traceback (most recent call last)" in debug.stderr
    assert fragment in debug.stderr.splitlines()[-1]
