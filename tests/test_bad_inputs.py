"""The table of bad inputs: each row is an input that funcnets must refuse.

One parametrized table, :data:`CASES`.  A row gives a factory (a function of
a temporary folder that feeds the bad input to funcnets), the exact
``FuncNetError`` subclass (or warning class) expected and a fragment that the
message must contain.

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
    fragment: object  # a str, or a tuple of str, that must appear in the message


CASES = []


def case(id, expected, fragment):
    """Decorator adding the decorated factory to the table."""

    def add(factory):
        CASES.append(Case(id, factory, expected, fragment))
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


@case("builder: a NaN link weight", fn.NetworkStructureError, "weight nan is not a finite number")
def _(tmp_path):
    net, x, y = xy_network()
    net.neuron(fn.SUM, x, y, weights=[float("nan"), 2.0])


@case("builder: a weight name that is an expression", fn.NetworkStructureError,
      "the weight name '1+' is not a valid constant name: it must start with a letter")
def _(tmp_path):
    net, x, y = xy_network()
    net.neuron(fn.SUM, x, y, weights=["1+", 2])


@case("network JSON: 'inverse' written as text", fn.FileFormatError,
      "'inverse' and 'operator' of")
def _(tmp_path):
    data = json.loads(fn.models.associative().to_json())
    node = next(n for n in data["nodes"] if n.get("kind") == "neuron" and not n.get("operator"))
    node["inverse"] = "yes"
    fn.Network.from_json(json.dumps(data))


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


@case("evaluate: functions that are not a mapping (found by hypothesis)", fn.DataError,
      "The 'functions' of evaluate must map function names to callables, e.g. {'F': numpy.add}. "
      "Got str instead.")
def _(tmp_path):
    net = fn.models.associative()
    net.evaluate({"x": [1.0], "y": [2.0], "w": [3.0]}, functions="x0")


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


@case("builder: family named by an int (found by hypothesis)", fn.NetworkStructureError,
      "The 'name' parameter of functions() must be a family name (a str without spaces, "
      "commas, brackets or '#'). Got 0 instead.")
def _(tmp_path):
    fn.Network("n").functions(0, 1)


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
      "Network file version 9 is not supported (this funcnets reads versions 1, 2)")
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
      "Network file: the concrete form ('known'.'expr') of function 'g' is refused: not srepr text (SyntaxError")
def _(tmp_path):
    network_file(functions=[{"name": "g", "arity": 1, "known": {"args": ["t"], "expr": "Add(("}}])


@case("network JSON: concrete form argument names not str", fn.FileFormatError,
      "the 'args' field of the concrete form of function 'g' must list argument names")
def _(tmp_path):
    network_file(functions=[{"name": "g", "arity": 1,
                             "known": {"args": [1], "expr": "Symbol('t')"}}])


@case("network JSON: code in a concrete form is not run", fn.FileFormatError,
      "the concrete form ('known'.'expr') of function 'g' is refused: unexpected Attribute")
def _(tmp_path):
    network_file(functions=[{"name": "g", "arity": 1,
                             "known": {"args": ["t"], "expr": "__import__('os').getpid()"}}])


@case("network JSON: a float beyond double precision in a concrete form", fn.FileFormatError,
      ("concrete form ('known'.'expr') of function 'g' is refused", "beyond double precision"))
def _(tmp_path):
    network_file(functions=[{"name": "g", "arity": 1, "known": {
        "args": ["t"], "expr": "Mul(Symbol('t'), Float('1e999999', precision=53))"}}])


@case("network JSON: a Max of thousands of rationals (quadratic in sympy)", fn.FileFormatError,
      ("concrete form ('known'.'expr') of function 'g' is refused", "Max of"))
def _(tmp_path):
    args = ", ".join(f"Rational({i}, {i + 1})" for i in range(1, 3000))
    network_file(functions=[{"name": "g", "arity": 1, "known": {"args": ["t"], "expr": f"Max({args}, Symbol('t'))"}}])


@case("network JSON: nested sums of 1e14 terms", fn.FileFormatError,
      ("concrete form ('known'.'expr') of function 'g' is refused", "nested sums of more than"))
def _(tmp_path):
    inner = "Sum(Symbol('t'), Tuple(Symbol('k'), Integer(0), Integer(9999999)))"
    network_file(functions=[{"name": "g", "arity": 1, "known": {
        "args": ["t"], "expr": f"Sum({inner}, Tuple(Symbol('j'), Integer(0), Integer(9999999)))"}}])


@case("network JSON: a family member in a concrete form", fn.FileFormatError,
      ("concrete form ('known'.'expr') of function 'g' is refused", "is not one of the functions"))
def _(tmp_path):
    network_file(functions=[{"name": "g", "arity": 1, "known": {
        "args": ["t"], "expr": "Member(Symbol('t'), Integer(0), Symbol('t'))"}}])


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
      "Network file must be JSON text (str or bytes). Got NoneType.")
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


# -------------------------------------------------------------- fn.fit data


def henon_network():
    """x = f(a) + g(b), f and g unknown (the Henon map of the learn tests)."""
    net = fn.Network("henon")
    a, b = net.inputs("a", "b")
    f, g = net.function("f"), net.function("g")
    net.output("x", net.neuron(fn.SUM, net.neuron(f, a), net.neuron(g, b)))
    return net


def henon_data(n=50, seed=0):
    a, b = np.random.default_rng(seed).uniform(-1, 1, (2, n))
    return {"a": a, "b": b, "x": a**2 + b}


def fit_henon(data=None, bases=None, constraints=("g(0)",), **kwargs):
    from funcnets.bases import Polynomial

    data = henon_data() if data is None else data
    bases = Polynomial(2) if bases is None else bases
    return fn.fit(henon_network(), data, bases=bases,
                  constraints=list(constraints) if constraints else None, **kwargs)


def with_entry(name, value, data=None):
    data = henon_data() if data is None else data
    data[name] = value
    return data


@case("fit: NaN in an input", fn.DataError,
      "The data entry 'a' has 1 non-finite value(s) (shape (50,)). Remove or impute them.")
def _(tmp_path):
    data = henon_data()
    data["a"][3] = np.nan
    fit_henon(data)


@case("fit: infinity in the output", fn.DataError, "The data entry 'x' has 1 non-finite value(s)")
def _(tmp_path):
    data = henon_data()
    data["x"][0] = np.inf
    fit_henon(data)


@case("fit: inputs of different lengths", fn.DataError,
      "must be 1-D arrays of one length (outputs may be (n, d)). Got shapes "
      "{'a': (50,), 'b': (49,), 'x': (50,)}")
def _(tmp_path):
    data = henon_data()
    fit_henon(with_entry("b", data["b"][:-1], data))


@case("fit: a 2-D input", fn.DataError, "Got shapes {'a': (10, 5), 'b': (50,), 'x': (50,)}")
def _(tmp_path):
    data = henon_data()
    fit_henon(with_entry("a", data["a"].reshape(10, 5), data))


@case("fit: a missing input", fn.DataError,
      "must hold the inputs ['a', 'b'] and outputs ['x']. Missing: ['b'].")
def _(tmp_path):
    data = henon_data()
    del data["b"]
    fit_henon(data)


@case("fit: no samples", fn.DataError, "The data for 'henon' have no samples.")
def _(tmp_path):
    fit_henon({"a": [], "b": [], "x": []})


@case("fit: a scalar input (found by hypothesis)", fn.DataError,
      "Got shapes {'a': (), 'b': (50,), 'x': (50,)}.")
def _(tmp_path):
    fit_henon(with_entry("a", np.float64(0.27)))


@case("fit: a value so large that the basis overflows (found by hypothesis)", fn.DataError,
      "f(a) with data 'a': Polynomial(degree=2, constant=True) overflows on values in [0, 1e+200]: "
      "its design matrix is not finite there. Rescale the data")
def _(tmp_path):
    data = henon_data(12)
    fit_henon(with_entry("a", np.r_[np.zeros(11), 1e200], data))


@case("fit: non-numeric data", fn.DataError,
      "The data entry 'a' must be a numeric array of equal-length rows (could not convert "
      "string to float: 'x').")
def _(tmp_path):
    fit_henon(with_entry("a", ["x"] * 50))


@case("fit: ragged data", fn.DataError,
      "The data entry 'a' must be a numeric array of equal-length rows")
def _(tmp_path):
    fit_henon(with_entry("a", [[1.0], [2.0, 3.0]]))


@case("fit: fewer points than coefficients (least squares)", fn.DataError,
      "4 equations (4 samples) cannot determine the 11 free coefficients of f, g (12 "
      "coefficients, 1 constraint). Use fewer basis functions or more data.")
def _(tmp_path):
    from funcnets.bases import Polynomial

    fit_henon(henon_data(4), bases=Polynomial(5))


@case("fit: fewer points than coefficients (minimax)", fn.DataError,
      "4 equations (4 samples) cannot determine the 11 free coefficients of f, g")
def _(tmp_path):
    from funcnets.bases import Polynomial

    fit_henon(henon_data(4), bases=Polynomial(5), method="minimax")


@case("fit: fewer points than coefficients (tensor product)", fn.DataError,
      "10 equations (10 samples) cannot determine the 25 free coefficients")
def _(tmp_path):
    from funcnets.bases import BSpline

    s, t = np.random.default_rng(0).uniform(0, 1, (2, 10))
    fn.fit(fn.models.tensor_product_surface(4, 4), {"s": s, "t": t, "P": s * t}, bases=BSpline(5))


@case("fit: knot spans with no data", fn.BasisError,
      ("BSpline(n_basis=30, degree=3, knots='uniform') has no data in the knot spans [",
       "so the coefficients of basis functions 14, 15, 16, 17, 18, 19 are not determined",
       "Add data points in the unsupported knot intervals, remove or move knots, reduce the "
       "spline degree, or shrink the fitting domain."))
def _(tmp_path):
    from funcnets.bases import BSpline

    rng = np.random.default_rng(0)
    a = np.concatenate([rng.uniform(-1, -0.2, 100), rng.uniform(0.5, 1, 100)])
    b = rng.uniform(-1, 1, 200)
    fit_henon({"a": a, "b": b, "x": a**2 + b}, bases=BSpline(30))


def henon_spec():
    """The Henon model as bare expressions: no Step 4 of a theorem, so the general one fixes its gauge."""
    from funcnets.learn import ModelSpec

    a, b = sympy.symbols("a b")
    return ModelSpec.from_expressions({"x": sympy.Function("f")(a) + sympy.Function("g")(b)},
                                      inputs=["a", "b"], name="henon")


def coincident_inputs(n):
    """Henon data with b = a: f + p, g - p fit alike for every p both bases hold (not a gauge:
    the general Step 4 fixes only what is free on any data, f's level here)."""
    data = henon_data(n)
    return with_entry("b", data["a"].copy(), data)


@case("fit: coincident inputs leave more free than the gauge", fn.SingularSystemError,
      ("The least-squares system of 'henon' is singular or too ill-conditioned to trust: "
       "condition number ", "The data do not determine the coefficients of f, g",
       "Fix the gauge with constraints", "fn.simplify(net).constraints lists"))
def _(tmp_path):
    fn.fit(henon_spec(), coincident_inputs(100), bases=fn.bases.Polynomial(2))


@case("fit: a fixed penalty on what the data leave free", fn.SingularSystemError,
      ("The data do not determine the coefficients of f, g",
       "A penalty cannot choose among coefficients that give the same fit (a gauge)"))
def _(tmp_path):
    from funcnets.bases import BSpline

    fn.fit(henon_spec(), coincident_inputs(200), bases=BSpline(8), penalty=1e-3)


@case("fit: a GCV penalty on what the data leave free", fn.SingularSystemError,
      "A penalty cannot choose among coefficients that give the same fit (a gauge)")
def _(tmp_path):
    from funcnets.bases import BSpline

    fn.fit(henon_spec(), coincident_inputs(200), bases=BSpline(8), penalty="gcv")


def exp_network():
    """w = exp(f(a) + g(b)) through a concrete exp neuron."""
    net = fn.Network("exp")
    a, b = net.inputs("a", "b")
    f, g = net.function("f"), net.function("g")
    e = net.function("e", known=sympy.Lambda(sympy.Symbol("t"), sympy.exp(sympy.Symbol("t"))))
    net.output("w", net.neuron(e, net.neuron(fn.SUM, net.neuron(f, a), net.neuron(g, b))))
    return net


@case("fit: outputs outside the range of a known outer function", fn.FitError,
      ("Output 'w' is learned through log(w) (its known outer function inverted), which is "
       "undefined at ", "the outputs must be > 0 there."))
def _(tmp_path):
    from funcnets.bases import Polynomial

    a, b = np.random.default_rng(0).uniform(-1, 1, (2, 50))
    fn.fit(exp_network(), {"a": a, "b": b, "w": a}, bases=fn.bases.Polynomial(2))


@case("fit: a known outer function around something nonlinear", fn.FitError,
      "its known outer function was undone (log(w) = f(a)*g(b)), but what it wraps is still not linear")
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.learn import ModelSpec

    a, b = sympy.symbols("a b")
    f, g = sympy.Function("f"), sympy.Function("g")
    spec = ModelSpec.from_expressions({"w": sympy.exp(f(a) * g(b))}, inputs=["a", "b"])
    x, y = np.random.default_rng(0).uniform(0.5, 1, (2, 50))
    fn.fit(spec, {"a": x, "b": y, "w": np.exp(x * y)}, bases=fn.bases.Polynomial(2))


@case("fit: a scaled exponential family with outputs of both signs", fn.FitError,
      "which needs outputs of one sign and never zero. Got ")
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.simplify.cauchy import PexiderExponential

    x, y = np.random.default_rng(0).uniform(-1, 1, (2, 50))
    fn.fit(PexiderExponential.examples()[0], {"x": x, "y": y, "z": x + y}, bases=Polynomial(1))


@case("fit: constraints that contradict each other, penalized or not", fn.ConstraintError,
      "The 2 equality constraints are inconsistent: they cannot all hold")
def _(tmp_path):
    fit_henon(constraints=("g(0)", "g(0) - 1"), penalty="gcv")


@case("fit: a constraint whose constant part holds a symbol that is no gauge symbol", fn.FitError,
      "The constraint -b + f_1(0) still has the free symbols ['b'] after the gauge values were "
      "substituted. Pass their values in constraints={...}.")
def _(tmp_path):
    from funcnets.bases import Polynomial

    x = np.linspace(0, 1, 20)
    fn.fit(fn.models.additive(2), {"x_1": x, "x_2": x, "z": x}, bases=Polynomial(2),
           constraints=["f_1(0) - b"])


@case("fit: a product of unknowns beside another term (fit_rank would refuse it too)", fn.FitError,
      "(products of unknown functions are learned only in an output that is nothing but a sum of "
      "them, sum_k p_k(s) q_k(t), as aczel_bilinear leaves)")
def _(tmp_path):
    import sympy
    from funcnets.bases import Polynomial
    from funcnets.learn.spec import ModelSpec

    x, y = sympy.symbols("x y")
    p, q, r = (sympy.Function(n) for n in "pqr")
    s, t = np.random.default_rng(0).uniform(0, 1, (2, 60))
    spec = ModelSpec.from_expressions({"z": p(x) * q(y) + r(x)}, inputs=["x", "y"])
    fn.fit(spec, {"x": s, "y": t, "z": s * t + s}, bases=Polynomial(2))


@case("fit: a product of unknown functions by minimax", fn.FitError,
      ("multiplies the unknowns", "is fitted by funcnets.learn.rank.fit_rank"))
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.simplify.aczel import AczelBilinear

    s, t = np.random.default_rng(0).uniform(0, 1, (2, 60))
    fn.fit(AczelBilinear.examples()[0], {"s": s, "t": t, "P": s * t}, bases=Polynomial(2),
           method="minimax")


def _bisymmetric_data(z=None):
    x, y, u, v = np.random.default_rng(0).uniform(0.5, 1.5, (4, 60))
    return {"x": x, "y": y, "u": u, "v": v, "z": x + y + u + v if z is None else z(x, y, u, v)}


@case("fit: a penalty on the bisymmetry solution (variable projection)", fn.ParameterError,
      ("The 'penalty' parameter of fit must be None for 'bisymmetry'", "fn.select"))
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.simplify.bisymmetry import Bisymmetry

    fn.fit(Bisymmetry.examples()[0], _bisymmetric_data(), bases=Polynomial(2), penalty=0.1)


@case("fit: the bisymmetry solution by minimax", fn.ParameterError,
      "The 'method' parameter of fit must be 'lstsq' for 'bisymmetry'")
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.simplify.bisymmetry import Bisymmetry

    fn.fit(Bisymmetry.examples()[0], _bisymmetric_data(), bases=Polynomial(2), method="minimax")


@case("fit: bisymmetric data that do not depend on x (a = 0)", fn.FitError,
      ("The fitted constant(s) a of 'bisymmetry' are 0", "they must be nonzero"))
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.simplify.bisymmetry import Bisymmetry

    fn.fit(Bisymmetry.examples()[0], _bisymmetric_data(lambda x, y, u, v: v), bases=fn.bases.Polynomial(2))


@case("fit: bisymmetry with a constraint list that leaves the scale free", fn.FitError,
      ("the zero solution fits trivially", "Keep Step 4's constraints"))
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.simplify.bisymmetry import Bisymmetry

    fn.fit(Bisymmetry.examples()[0], _bisymmetric_data(), bases=Polynomial(2), constraints=["f(0.5)"])


@case("fit: a bisymmetry fit whose learned f is not monotone", fn.FitError,
      ("learned a function that its outputs cannot be predicted from", "is not monotone on"))
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.simplify.bisymmetry import Bisymmetry

    fn.fit(Bisymmetry.examples()[0], _bisymmetric_data(lambda x, y, u, v: x * y * u * v),
           bases=fn.bases.Polynomial(2))


@case("fit: a constant that trades off against the scale of the function it multiplies",
      fn.FitError, ("The data do not determine the constants a of 'model'", "Fix one with a constraint"))
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.learn.spec import ModelSpec

    x, y = sympy.symbols("x y")
    f, g = sympy.Function("f"), sympy.Function("g")
    spec = ModelSpec.from_expressions({"z": sympy.Symbol("a") * f(x) + g(y)}, inputs=["x", "y"],
                                      constraints=(sympy.Eq(f(0), 0), sympy.Eq(g(0), 0)))
    u, v = np.random.default_rng(1).uniform(-1, 1, (2, 100))
    fn.fit(spec, {"x": u, "y": v, "z": 2 * u + v**2}, bases=fn.bases.Polynomial(2))


@case("fit: streamed data for a model learned by variable projection", fn.DataError,
      ("is learned by variable projection", "left free by its constraints", "needs its data in memory"))
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.learn.chunked import ArraySource
    from funcnets.simplify.bisymmetry import Bisymmetry

    fn.fit(Bisymmetry.examples()[0], ArraySource(_bisymmetric_data()), bases=fn.bases.Polynomial(2))


@case("fit: streamed data for a rank-limited model (a sum of products of unknowns)", fn.DataError,
      ("is learned as a rank-limited model", "needs its data in memory"))
def _(tmp_path):
    from funcnets.learn.chunked import ArraySource
    from funcnets.simplify.aczel import AczelBilinear

    s, t = np.random.default_rng(0).uniform(0, 1, (2, 60))
    fn.fit(AczelBilinear.examples()[0], ArraySource({"s": s, "t": t, "P": s * t}), bases=fn.bases.Polynomial(2))


@case("fit: streamed data for a model whose general solution has branches", fn.DataError,
      ("states 4 branches of its general solution (cos, cosh, one, zero)", "stream one branch"))
def _(tmp_path):
    from funcnets.learn.chunked import ArraySource

    x, y = np.random.default_rng(0).uniform(-1, 1, (2, 60))
    fn.fit(fn.simplify("f(x + y) + f(x - y) = 2*f(x)*f(y)"),
           ArraySource({"x": x, "y": y, "z": np.cos(x + y) + np.cos(x - y)}), bases=fn.bases.Polynomial(1))


@case("fit: data that no branch of the general solution can be fitted to", fn.FitError,
      ("No branch of the general solution of", "(gev, gumbel)", "[gev]", "[gumbel]"))
def _(tmp_path):
    x, n = np.random.default_rng(0).uniform(0.5, 2, (2, 60))
    fn.fit(fn.simplify("F(x)**n = F(a(n)*x + b(n))"), {"x": x, "n": n, "z": 1 + x},  # no CDF: z > 1
           bases=fn.bases.Polynomial(1))


@case("fit_projected: a model without constants times unknown functions", fn.FitError,
      ("fit_projected needs a model whose unknown constants multiply unknown functions",
       "Fit it with fn.fit"))
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.learn.projection import fit_projected

    x, y = np.random.default_rng(0).uniform(0, 1, (2, 40))
    fit_projected(fn.models.additive(2), {"x_1": x, "x_2": y, "z": x + y}, bases=fn.bases.Polynomial(2))


@case("fit_projected: starting points of the wrong length", fn.ParameterError,
      "The 'starts' parameter of fit_projected must list finite points of 2 values (a, b)")
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.learn.projection import fit_projected
    from funcnets.simplify.bisymmetry import Bisymmetry

    fit_projected(Bisymmetry.examples()[0], _bisymmetric_data(), bases=Polynomial(2), starts=[(1.0,)])


@case("fit_rank: data of lower rank than the model", fn.FitError,
      "has rank below 2 (singular values ")
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.learn.rank import fit_rank
    from funcnets.simplify.aczel import AczelBilinear

    s, t = np.random.default_rng(0).uniform(0, 1, (2, 60))
    fit_rank(AczelBilinear.examples()[0], {"s": s, "t": t, "P": s * t}, bases=fn.bases.Polynomial(2))


def _rank_fit(**options):
    from funcnets.learn.rank import fit_rank
    from funcnets.simplify.aczel import AczelBilinear

    s, t = np.random.default_rng(0).uniform(0, 1, (2, 60))
    return fit_rank(AczelBilinear.examples()[0], {"s": s, "t": t, "P": (1 + s) * t**2 + s**2 * (1 - t)}, **options)


@case("fit_rank: a dict of bases missing a function", fn.ParameterError,
      "must give a basis for every function q_0, q_1. Missing: q_1.")
def _(tmp_path):
    P2 = fn.bases.Polynomial(2)
    _rank_fit(bases={"p_0": P2, "p_1": P2, "q_0": P2})


@case("fit_rank: two bases on one side", fn.ParameterError,
      "must give the same basis to p_0, p_1 (the p side of the rank-limited model shares one basis)")
def _(tmp_path):
    P2, P3 = fn.bases.Polynomial(2), fn.bases.Polynomial(3)
    _rank_fit(bases={"p_0": P2, "p_1": P3, "q_0": P2, "q_1": P2})


@case("fit: a list of constraints for a rank-limited model", fn.ParameterError,
      "must be None or a dict of gauge points (s_0, s_1) for a rank-limited model")
def _(tmp_path):
    _rank_fit(bases=fn.bases.Polynomial(2), constraints=["p_0(0) - 1"])


@case("fit_rank: an unknown gauge point", fn.ParameterError,
      "must map the gauge points ['s_0', 's_1'] to values. Got the unknown key(s) ['x_9'] instead.")
def _(tmp_path):
    _rank_fit(bases=fn.bases.Polynomial(2), constraints={"x_9": 0.3})


@case("rank-limited fit: an original function called with two arguments (was evaluated at the first)",
      fn.ParameterError, "The function 'alpha_0' takes 1 argument. Got 2 instead.")
def _(tmp_path):
    _rank_fit(bases=fn.bases.Polynomial(2)).function("alpha_0")(0.3, 0.4)


@case("rank-limited fit: a function it does not know (the message lists the p_k, q_k)", fn.ParameterError,
      "The 'name' parameter of function must be one of 'p_0', 'p_1', 'q_0', 'q_1', 'p_0^-1'")
def _(tmp_path):
    _rank_fit(bases=fn.bases.Polynomial(2)).function("r_0")


@case("fit_rank: not a sum of products", fn.FitError, "fit_rank needs a model whose one output is")
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.learn.rank import fit_rank

    fit_rank(henon_network(), henon_data(), bases=fn.bases.Polynomial(2))


@case("function: an original function the fit does not determine", fn.ParameterError,
      ("The function 'g' of the original network is not determined by the fit: g(t) = a + c*t",
       "the constant a is not identifiable", "fixing a is the uniqueness constraint g(0) = a",
       "fitted.function('g', values={'a': 1.0})"))
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.simplify.cauchy import PexiderAdditive

    x, y = np.random.default_rng(0).uniform(-1, 1, (2, 50))
    fitted = fn.fit(PexiderAdditive.examples()[0], {"x": x, "y": y, "z": x + y + 1}, bases=Polynomial(1))
    fitted.function("g")


@case("fit: collinear inputs", fn.SingularSystemError, "condition number ")
def _(tmp_path):
    data = henon_data(100)
    fit_henon(with_entry("b", data["a"].copy(), data))


@case("fit: ill-conditioned polynomial", fn.SingularSystemError,
      ("condition number ", "(numerical rank "))
def _(tmp_path):
    from funcnets.bases import Polynomial

    data = henon_data(100)
    fit_henon(with_entry("a", 1e6 + data["a"] * 1e-6, data), bases=Polynomial(6))


@case("fit: a constant input", fn.DataError,
      "cannot learn its domain from training values that are all equal to 0.3. Give the basis "
      "a domain=(a, b) or use varied data.")
def _(tmp_path):
    data = henon_data()
    fit_henon(with_entry("a", np.full(50, 0.3), data))


@case("fit: an unknown inverse beside an unknown function", fn.FitError,
      ("uses f^-1(g(x)) inside its expression", "only where the rest of the output is known and invertible"))
def _(tmp_path):
    net = fn.Network("inverse beside an unknown")
    x, y = net.inputs("x", "y")
    f, g, h = net.function("f"), net.function("g"), net.function("h")
    net.output("u", net.neuron(fn.SUM, net.neuron(f.inverse, net.neuron(g, x)), net.neuron(h, y)))
    xv, yv = np.random.default_rng(0).random((2, 40))
    fn.fit(net, {"x": xv, "y": yv, "u": xv + yv}, bases=fn.bases.Polynomial(2))


@case("fit: homogeneous system without a function to scale", fn.FitError, "the zero solution fits trivially")
def _(tmp_path):
    from funcnets.bases import Polynomial
    from funcnets.learn import ModelSpec

    x, y = np.random.default_rng(0).random((2, 30))  # z = a x + b y with z = 0: nothing sets a scale
    spec = ModelSpec.from_expressions({"z": sympy.Symbol("a") * sympy.Symbol("x") + sympy.Symbol("b") * sympy.Symbol("y")},
                                      inputs=["x", "y"])
    fn.fit(spec, {"x": x, "y": y, "z": np.zeros(30)}, bases=Polynomial(3))


@case("fit: unknown method", fn.ParameterError,
      "The 'method' parameter of fit must be one of 'lstsq', 'minimax', 'l1'. Got 'lsq' instead.")
def _(tmp_path):
    fit_henon(method="lsq")


@case("fit: negative penalty", fn.ParameterError,
      "The 'penalty' parameter of fit must be None, a float >= 0 or 'gcv'. Got -1 instead.")
def _(tmp_path):
    fit_henon(penalty=-1)


@case("fit: a basis missing", fn.ParameterError,
      "must give a basis for every learned function and given family of 'henon' (f, g). Missing: g.")
def _(tmp_path):
    from funcnets.bases import Polynomial

    fit_henon(bases={"f": Polynomial(2)})


@case("fit: a basis under a misspelt name", fn.ParameterError,
      "Missing: g. It also names 'gg', which the model does not have (a misspelling?).")
def _(tmp_path):
    from funcnets.bases import Polynomial

    fit_henon(bases={"f": Polynomial(2), "gg": Polynomial(2)})


@case("fit: weights of the wrong shape", fn.DataError,
      "The 'weights' parameter of fit must be one number per sample, shape (50,). "
      "Got shape (3,) instead.")
def _(tmp_path):
    fit_henon(weights=np.ones(3))


@case("fit: a negative weight", fn.DataError,
      "The 'weights' parameter of fit must be finite and nonnegative: 1 of the 50 are not (the first "
      "at index 4: -1). Give each sample a weight >= 0 (0 leaves it out).")
def _(tmp_path):
    fit_henon(weights=np.where(np.arange(50) == 4, -1.0, 1.0))


@case("fit, streamed: a negative weight in the second chunk", fn.DataError,
      "The 'weights' parameter of fit must be finite and nonnegative: 1 of the 50 are not (the first "
      "at index 29: nan)")
def _(tmp_path):
    data, w = henon_data(), np.where(np.arange(50) == 29, np.nan, 1.0)
    chunks = [{k: v[:25] for k, v in data.items()}, {k: v[25:] for k, v in data.items()}]
    fn.fit(henon_spec(), chunks, bases=fn.bases.Polynomial(2), weights=[w[:25], w[25:]])


@case("fit, streamed: a chunk's weights of the wrong shape", fn.DataError,
      "The 'weights' parameter of fit must be one number per sample: a chunk of 25 samples got weights of "
      "shape (24,).")
def _(tmp_path):
    data, w = henon_data(), np.ones(50)
    chunks = [{k: v[:25] for k, v in data.items()}, {k: v[25:] for k, v in data.items()}]
    fn.fit(henon_spec(), chunks, bases=fn.bases.Polynomial(2), weights=[w[:25], w[26:]])


@case("fit, streamed: memory-mapped arrays of different lengths", fn.DataError,
      "Streamed arrays must share their first axis (one row per sample). Got shapes {'a': (50,), 'b': (49,),")
def _(tmp_path):
    data = henon_data()
    for k, v in data.items():
        np.save(tmp_path / f"{k}.npy", v[:49] if k == "b" else v)
    mapped = {k: np.load(tmp_path / f"{k}.npy", mmap_mode="r") for k in data}
    fn.fit(henon_spec(), mapped, bases=fn.bases.Polynomial(2))


@case("fit, dask: arrays of different lengths", fn.DataError,
      "Streamed arrays must share their first axis (one row per sample). Got shapes {'a': (50,), 'b': (49,),")
def _(tmp_path):
    da = pytest.importorskip("dask.array")
    data = henon_data()
    fn.fit(henon_spec(), {k: da.from_array(v[:49] if k == "b" else v, chunks=25) for k, v in data.items()},
           bases=fn.bases.Polynomial(2))


@case("fit: training values beyond a B-spline's given domain", fn.DataError,
      "is defined on [0, 1] but the training values reach [-0.99")
def _(tmp_path):
    from funcnets.bases import BSpline, Polynomial

    fit_henon(bases={"f": BSpline(6, domain=(0, 1)), "g": Polynomial(2)})


@case("fit: all weights zero", fn.DataError,
      "The 'weights' parameter of fit is all zero: no sample enters the fit.")
def _(tmp_path):
    fit_henon(weights=np.zeros(50))


@case("fit: constraint on a function the network lacks", fn.FitError,
      "The constraint h(0) involves 'h', which is not a learned function of 'henon' (those "
      "are: f, g).")
def _(tmp_path):
    fit_henon(constraints=["h(0)"])


@case("fit: constraint that does not parse", fn.ParameterError,
      "The 'constraints' parameter of fit must hold sympy equations or formulas such as 'g(0)' or "
      "'f(1) == 2'. Got 'g(0' instead")
def _(tmp_path):
    fit_henon(constraints=["g(0"])


# ------------------------------------------- fitted models and the estimator


@case("estimator: predict before fit", fn.NotFittedError,
      "This FunctionalNetworkRegressor is not fitted yet; call fit(X, y) first.")
def _(tmp_path):
    from funcnets.bases import Polynomial

    fn.FunctionalNetworkRegressor(henon_network(), bases=Polynomial(2)).predict(np.ones((3, 2)))


@case("estimator: predict with another number of columns", fn.DataError,
      "X has 3 features, but FunctionalNetworkRegressor is expecting 2 features as input")
def _(tmp_path):
    from funcnets.bases import Polynomial

    data = henon_data()
    model = fn.FunctionalNetworkRegressor(henon_network(), bases=Polynomial(2), constraints=["g(0)"])
    model.fit(np.column_stack([data["a"], data["b"]]), data["x"])
    model.predict(np.ones((3, 3)))


@case("estimator: fit without y", fn.DataError,
      "FunctionalNetworkRegressor requires y to be passed, but the target y is None.")
def _(tmp_path):
    fn.FunctionalNetworkRegressor().fit(np.ones((5, 2)), None)


@case("estimator: fit on one sample", fn.DataError, "needs at least 2 samples to fit. Got 1 sample")
def _(tmp_path):
    fn.FunctionalNetworkRegressor().fit(np.ones((1, 2)), [1.0])


@case("estimator: complex X", fn.DataError, "Complex data not supported: X holds complex numbers")
def _(tmp_path):
    fn.FunctionalNetworkRegressor().fit(np.ones((5, 2)) * 1j, np.ones(5))


@case("estimator: sparse X", fn.DataError, "X is a sparse matrix; FunctionalNetworkRegressor needs a dense "
      "array. Pass X.toarray().")
def _(tmp_path):
    import scipy.sparse

    fn.FunctionalNetworkRegressor().fit(scipy.sparse.csr_array(np.ones((5, 2))), np.ones(5))


@case("estimator: NaN in y", fn.DataError, "Input y contains NaN (1 non-finite of 5 values)")
def _(tmp_path):
    fn.FunctionalNetworkRegressor().fit(np.ones((5, 2)), [1.0, 2.0, np.nan, 3.0, 4.0])


@case("estimator: ragged X (found by hypothesis)", fn.DataError,
      "X must be a numeric array of shape (n_samples, n_features) with rows of equal length")
def _(tmp_path):
    from funcnets.bases import Polynomial

    fn.FunctionalNetworkRegressor(henon_network(), bases=Polynomial(2)).fit([[0.0], []], [1.0, 2.0])


@case("estimator: scalar y (found by hypothesis)", fn.DataError,
      "y must be a 1-D or 2-D array (n_samples[, n_outputs]). Got shape ().")
def _(tmp_path):
    from funcnets.bases import Polynomial

    fn.FunctionalNetworkRegressor(henon_network(), bases=Polynomial(2)).fit([[0.3, 0.1]], True)


@case("estimator: ragged y (found by hypothesis)", fn.DataError,
      "y must be a numeric array of shape (n_samples,) or (n_samples, n_outputs) with rows of "
      "equal length")
def _(tmp_path):
    from funcnets.bases import Polynomial

    fn.FunctionalNetworkRegressor(henon_network(), bases=Polynomial(2)).fit(
        np.zeros((3, 2)), [[0.1], [], [0.2]])


@case("basis: design matrix before its knots are known", fn.NotFittedError,
      "has no knots yet. Pass domain=(a, b) or call .fitted(x) with the training values first.")
def _(tmp_path):
    from funcnets.bases import BSpline

    BSpline(5).design_matrix(np.linspace(0, 1, 4))


@case("basis: degree out of range", fn.ParameterError,
      "The 'degree' parameter of Polynomial must be an int >= 0. Got -1 instead.")
def _(tmp_path):
    from funcnets.bases import Polynomial

    Polynomial(-1)


@case("basis: too few B-splines for the degree", fn.ParameterError,
      "The 'n_basis' parameter of BSpline must be an int >= 4. Got 2 instead.")
def _(tmp_path):
    from funcnets.bases import BSpline

    BSpline(2, degree=3)


@case("predict: a missing input", fn.DataError, "predict of 'henon' needs the inputs ['a', 'b']. Missing: ['b'].")
def _(tmp_path):
    fit_henon().predict(a=[1.0, 2.0])


@case("predict: NaN", fn.DataError, "non-finite value(s)")
def _(tmp_path):
    fit_henon().predict(a=[np.nan, 0.5], b=[0.1, 0.2])


@case("predict: non-numeric input", fn.DataError,
      "The input 'a' of predict must be numeric (could not convert string to float: 'q').")
def _(tmp_path):
    fit_henon().predict(a=["q", 2], b=[1, 1])


@case("predict: inputs of two shapes (the one check of predict's inputs and a function's arguments)", fn.DataError,
      "The inputs of predict must have one shape (or broadcast to one). Got shapes [(2,), (3,)] ('a', 'b')")
def _(tmp_path):
    fit_henon().predict(a=[0.1, 0.2], b=[0.1, 0.2, 0.3])


@case("invert: a learned function that is not monotone", fn.NotMonotoneError,
      ("The learned function 'f' is not monotone on [", "so its inverse f^-1, which the model "
       "needs, is not defined there"))
def _(tmp_path):
    from funcnets.bases import Polynomial

    x, y, w = np.random.default_rng(6).uniform(-1.0, 1.0, (3, 200))
    fitted = fn.fit(fn.models.associative(), {"x": x, "y": y, "w": w, "u": np.sqrt(x**2 + y**2 + w**2)},
                    bases=Polynomial(3), constraints={"x_0": 0.8})
    fitted.predict(x=x, y=y, w=w)


@case("fitted JSON: truncated", fn.FileFormatError, "Fitted-network file is not valid JSON (line ")
def _(tmp_path):
    text = fit_henon().to_json()
    fn.FittedNetwork.from_json(text[: len(text) // 2])


@case("fitted JSON: another kind of file", fn.FileFormatError,
      "This JSON is not a fitted network (its 'format' is None, expected 'funcnets.FittedNetwork')")
def _(tmp_path):
    fn.FittedNetwork.from_json("[]")


def edited_fitted(edit):
    data = json.loads(fit_henon().to_json())
    edit(data)
    return fn.FittedNetwork.from_json(json.dumps(data))


def pexider_fit():
    from funcnets.simplify import simplify

    net = fn.Network("pexider")
    a, b = net.inputs("a", "b")
    f, g, h = net.function("f"), net.function("g"), net.function("h")
    net.output("z", net.neuron(f, net.neuron(fn.SUM, a, b)), net.neuron(fn.SUM, net.neuron(g, a), net.neuron(h, b)))
    rng = np.random.default_rng(0)
    d = {"a": rng.uniform(0, 1, 50), "b": rng.uniform(0, 1, 50)}
    d["z"] = 2 * (d["a"] + d["b"]) + 3
    return fn.fit(simplify(net), d, bases=fn.bases.Polynomial(2))


@case("function: a free constant given a callable", fn.ParameterError,
      "must give the free constant 'a_1' of 'g' a finite number. Got function")
def _(tmp_path):
    pexider_fit().function("g", values={"a_1": lambda t: t})


@case("function: values for a part the fit determines", fn.ParameterError,
      "Got 'c', which the fit determines or 'g' does not contain")
def _(tmp_path):
    pexider_fit().function("g", values={"a_1": 0.5, "c": 7.0})


@case("function: an original function called with the wrong number of arguments", fn.ParameterError,
      "The function 'g' takes 1 argument. Got 2 instead.")
def _(tmp_path):
    pexider_fit().function("g", values={"a_1": 0.5})(0.1, 0.2)


@case("function: a free function given a number", fn.ParameterError,
      "must give the free function 'f' of 'F' a vectorized callable (e.g. np.exp). Got float.")
def _(tmp_path):
    from funcnets.simplify import simplify

    x, y, z = np.random.default_rng(18).uniform(0.5, 1.5, (3, 100))
    fitted = fn.fit(simplify(fn.models.generalized_associative()), {"x": x, "y": y, "z": z, "u": x + y + z},
                    bases=fn.bases.Polynomial(2))
    fitted.function("F", values={"f": 3.0})


@case("function: a name the fit does not know", fn.ParameterError,
      "The 'name' parameter of function must be one of 'f', 'g', 'f^-1', 'g^-1'. Got 'h' instead.")
def _(tmp_path):
    fit_henon().function("h")


@case("coefficients: a name the fit does not know", fn.ParameterError,
      "The 'name' parameter of coefficients must be a learned function, an unknown constant or a "
      "constant prefix of 'henon' (f, g). Got 'h' instead.")
def _(tmp_path):
    fit_henon().coefficients("h")


@case("function: the inverse of a vector-valued learned function", fn.DataError,
      "The learned function 'f' is vector-valued and cannot be inverted.")
def _(tmp_path):
    data = henon_data()
    fit_henon({**data, "x": np.c_[data["x"], data["a"]]}).function("f^-1")(0.3)


@case("fitted JSON: a basis its family refuses", fn.FileFormatError,
      "The fitted-network JSON's basis of 'f' is invalid: The 'domain' parameter of Polynomial must be")
def _(tmp_path):
    edited_fitted(lambda d: d["bases"]["f"].update(domain=[1.0, -1.0]))


@case("fitted JSON: no basis for a learned function (was a 'fit' parameter error)", fn.FileFormatError,
      "The fitted-network JSON has no basis for 'f', which its model learns or is given")
def _(tmp_path):
    edited_fitted(lambda d: d["bases"].pop("f"))


@case("fitted JSON: an output without an expression", fn.FileFormatError,
      "The fitted-network JSON lacks the entry 'y'.")
def _(tmp_path):
    edited_fitted(lambda d: d["spec"].update(outputs=["y"]))


@case("fitted JSON: choices that are not numbers", fn.FileFormatError,
      "The fitted-network JSON's 'choices' entry is invalid (ValueError(")
def _(tmp_path):
    edited_fitted(lambda d: d.update(choices={"constant": "a", "options": [["x", None]]}))


def bisymmetry_fit(A=-0.4, B=0.6, C=0.5):
    """A bisymmetric operator with a < 0, fitted: (a, b) and (-a, -b) fit its outputs alike."""
    net = fn.Network("bisymmetric")
    p, q, r, s = net.inputs("p", "q", "r", "s")
    M = net.function("M", arity=2)
    net.output("w", net.neuron(M, net.neuron(M, p, r), net.neuron(M, q, s)),
               net.neuron(M, net.neuron(M, p, q), net.neuron(M, r, s)))
    mean = lambda x, y: np.cbrt(A * x**3 + B * y**3 + C)  # noqa: E731
    P, Q, R, S = np.random.default_rng(1).uniform(0.2, 1.0, (4, 200))
    return fn.fit(net, {"p": P, "q": Q, "r": R, "s": S, "w": mean(mean(P, R), mean(Q, S))},
                  bases=fn.bases.Polynomial(3))


@case("function: an operator the data fix only up to a common sign", fn.ParameterError,
      ("The function 'M' of the original network is not determined by the fit: the data fit M(x, y) = ",
       "fitted.function('M', values={'a': -0.4})"))
def _(tmp_path):
    bisymmetry_fit().function("M")


@case("function: a value of the sign-free constant that no fit has", fn.ParameterError,
      "The 'values' parameter of function must give 'a' one of the values the data allow (0.4, -0.4)")
def _(tmp_path):
    bisymmetry_fit().function("M", values={"a": 0.3})


@case("fit: a constraint that ties two projected constants", fn.FitError,
      "names the constant(s) a, b, which are found by variable projection")
def _(tmp_path):
    from funcnets.simplify.bisymmetry import Bisymmetry

    x, y, u, v = np.random.default_rng(0).uniform(0.1, 1.0, (4, 60))
    fn.fit(Bisymmetry.examples()[0], {"x": x, "y": y, "u": u, "v": v, "z": x + y + u + v},
           bases=fn.bases.Polynomial(2), constraints=["a - b"])


@case("function: arguments of two shapes", fn.DataError,
      "The arguments of 'F' must have one shape (or broadcast to one). Got shapes [(2,), (3,)]")
def _(tmp_path):
    w, x, y = np.random.default_rng(0).uniform(0.5, 1.5, (3, 60))
    fitted = fn.fit(fn.models.associative(), {"w": w, "x": x, "y": y, "u": w * x * y}, fn.bases.Polynomial(3))
    fitted.function("F")(np.ones(2), np.ones(3))


@case("estimator: input_names that are not the inputs", fn.ParameterError,
      "must name the network's inputs ['x_1', 'x_2'], one per column of X. Not inputs: ['Y']. Missing: ['x_2']")
def _(tmp_path):
    from funcnets.learn.estimator import FunctionalNetworkRegressor

    X = np.random.default_rng(0).random((30, 2))
    FunctionalNetworkRegressor(fn.models.additive(2), input_names=["x_1", "Y"]).fit(X, X[:, 0] + X[:, 1])


@case("fit: max_condition below 1", fn.ParameterError,
      "The 'max_condition' parameter of fit must be a number >= 1")
def _(tmp_path):
    fn.fit(henon_spec(), henon_data(), bases=fn.bases.Polynomial(2), max_condition=-1)


@case("fit: complex data", fn.DataError, "The data entry 'a' is complex; funcnets fits real data")
def _(tmp_path):
    data = henon_data()
    fn.fit(henon_spec(), {**data, "a": data["a"] + 1j}, bases=fn.bases.Polynomial(2))


@case("fit: complex data in streamed chunks", fn.DataError, "The data entry 'a' is complex")
def _(tmp_path):
    data = henon_data()
    chunks = [{k: (v + 1j if k == "a" else v)[i:i + 25] for k, v in data.items()} for i in (0, 25)]
    fn.fit(henon_spec(), chunks, bases=fn.bases.Polynomial(2))


@case("fit: weights given as a dict", fn.DataError,
      "The 'weights' parameter of fit must be numbers, one per sample (shape (50,)). Got dict")
def _(tmp_path):
    fn.fit(henon_spec(), henon_data(), bases=fn.bases.Polynomial(2), weights={"x": np.ones(50)})


@case("select: a keyword fit does not take", fn.ParameterError, "Got the unknown 'foo'")
def _(tmp_path):
    fn.select(henon_spec(), henon_data(), {"k": [2]}, bases=lambda k: fn.bases.Polynomial(k), foo=1, progress=False)


@case("select: test data without an input", fn.DataError,
      "The 'test' data of select: The data for")
def _(tmp_path):
    data = henon_data()
    fn.select(henon_spec(), data, {"k": [2]}, bases=lambda k: fn.bases.Polynomial(k), progress=False,
              test={"a": data["a"]})


@case("fitted JSON: expressions edited to null (found by hypothesis)", fn.FileFormatError,
      "The fitted-network JSON's field 'spec.expressions' must be a JSON object mapping names to a "
      "string of at most 1000000 characters without NUL. Got None.")
def _(tmp_path):
    edited_fitted(lambda d: d["spec"].update(expressions=None))


@case("fitted JSON: an output name edited to a list (found by hypothesis)", fn.FileFormatError,
      "The fitted-network JSON's field 'spec.outputs[0]' must be a string of at most 1000 characters "
      "without NUL. Got a JSON array of 0 items.")
def _(tmp_path):
    edited_fitted(lambda d: d["spec"].update(outputs=[[]]))


@case("fitted JSON: an input name edited to a list (found by hypothesis)", fn.FileFormatError,
      "The fitted-network JSON's field 'spec.inputs[0]' must be a string of at most 1000 characters "
      "without NUL. Got a JSON array of 0 items.")
def _(tmp_path):
    edited_fitted(lambda d: d["spec"].update(inputs=[[], "b"])).predict(a=np.zeros(3), b=np.zeros(3))


@case("fitted JSON: a coefficient row emptied (found by hypothesis)", fn.FileFormatError,
      "The fitted-network JSON's field 'coefficients' must be a 2-dimensional array of finite "
      "numbers (rectangular). Got a ragged array.")
def _(tmp_path):
    edited_fitted(lambda d: d["coefficients"][0].clear()).predict(a=np.zeros(3), b=np.zeros(3))


@case("fitted JSON: coefficients flattened to one list", fn.FileFormatError,
      "The fitted-network JSON's field 'coefficients' must be a 2-dimensional array of finite "
      "numbers. Got an array of shape (6,).")
def _(tmp_path):
    edited_fitted(lambda d: d.update(coefficients=[row[0] for row in d["coefficients"]]))


@case("fitted JSON: a coefficient written as text", fn.FileFormatError,
      "The fitted-network JSON's field 'coefficients' must be a 2-dimensional array of finite "
      "numbers. Got an array of shape (6, 1) holding '1.0'.")
def _(tmp_path):
    edited_fitted(lambda d: d["coefficients"][0].__setitem__(0, "1.0"))


@case("fitted JSON: a NaN coefficient", fn.FileFormatError,
      "The fitted-network JSON's field 'coefficients' must be a 2-dimensional array of finite "
      "numbers. Got an array of shape (6, 1) holding nan.")
def _(tmp_path):
    edited_fitted(lambda d: d["coefficients"][0].__setitem__(0, float("nan")))


@case("fitted JSON: an extra coefficient column on a scalar output", fn.FileFormatError,
      "have 2 columns, but its outputs are scalar")
def _(tmp_path):
    edited_fitted(lambda d: [row.append(0.0) for row in d["coefficients"]])


@case("fitted JSON: a coefficient row removed (found by hypothesis)", fn.FileFormatError,
      "The fitted-network JSON's 'coefficients' has shape (5, 1), but its model and bases need "
      "6 rows. Was the file edited or truncated?")
def _(tmp_path):
    edited_fitted(lambda d: d["coefficients"].pop(0)).predict(a=np.zeros(3), b=np.zeros(3))


@case("fitted JSON: bases edited to null (found by hypothesis)", fn.FileFormatError,
      "The fitted-network JSON's field 'bases' must be a JSON object mapping names to a JSON "
      "object. Got None.")
def _(tmp_path):
    edited_fitted(lambda d: d.update(bases=None))


#: Fields of a fitted-network file that from_json once used without checking their type
#: (found by hypothesis): (where, field, edited value, the raw error it gave).
UNCHECKED_FITTED_FIELDS = [
    ((), "given_bases", [], "TypeError: 'list' object is not a mapping"),
    ((), "diagnostics", 3, "TypeError: 'int' object is not iterable (dict(diagnostics))"),
    ((), "vector_outputs", [[1, 2, 3]], "ValueError: dictionary update sequence element #0 has "
                                        "length 3; 2 is required"),
    ((), "inverse_domains", {"f": True}, "TypeError: 'bool' object is not iterable"),
    (("spec",), "given", {"f": [1]}, "ValueError: not enough values to unpack (expected 2, got 1)"),
]


def _add_unchecked_fitted_rows():
    for where, field_name, value, raw in UNCHECKED_FITTED_FIELDS:
        def factory(tmp_path, where=where, field_name=field_name, value=value):
            def edit(data):
                target = data
                for key in where:
                    target = target[key]
                target[field_name] = value
            edited_fitted(edit).predict(a=np.zeros(3), b=np.zeros(3))

        CASES.append(Case(
            f"fitted JSON: {field_name!r} of the wrong type (found by hypothesis; was a raw "
            f"{raw.split(':')[0]})", factory, fn.FileFormatError, f"field '{'.'.join(where + (field_name,))}"))


_add_unchecked_fitted_rows()


@case("basis dict: family edited to a list (found by hypothesis)", fn.FileFormatError,
      "Cannot rebuild a basis from []: the 'family' entry must be one of 'polynomial'")
def _(tmp_path):
    from funcnets import bases

    bases.from_dict({"family": [], "degree": 2})


def code_that_touches(marker):
    """Python source that creates ``marker`` when a loader evaluates it."""
    return f"__import__('pathlib').Path({str(marker)!r}).touch()"


def refuse_running_code(load, marker):
    """Call ``load``; fail (whatever it raised) if it created ``marker``."""
    try:
        load()
    finally:
        if marker.exists():
            raise AssertionError("loading the file ran Python code that it contained")


@case("fitted JSON: code in an expression is not run", fn.FileFormatError,
      ("The model description's field expressions['x'] is refused", "unexpected Attribute in a sympy expression"))
def _(tmp_path):
    data = json.loads(fit_henon().to_json())
    data["spec"]["expressions"]["x"] = code_that_touches(tmp_path / "ran")
    refuse_running_code(lambda: fn.FittedNetwork.from_json(json.dumps(data)), tmp_path / "ran")


@case("basis dict: code in a Custom expression is not run", fn.FileFormatError,
      "The custom basis entry 'exprs' is refused: unexpected Attribute")
def _(tmp_path):
    from funcnets import bases

    spec = {"family": "custom", "exprs": [code_that_touches(tmp_path / "ran")], "symbol": "x",
            "domain": None}
    refuse_running_code(lambda: bases.from_dict(spec), tmp_path / "ran")


def exec_bytes(marker):
    """srepr text applying an undefined 'exec' to the bytes of code that creates ``marker``."""
    code = f"open({str(marker)!r}, 'w').close()".encode()
    return f"Function('exec')(Function('bytes')(Tuple({', '.join(f'Integer({b})' for b in code)})))"


def concrete_file(expr):
    return network_file(functions=[{"name": "g", "arity": 1, "known": {"args": ["s"], "expr": expr}}])


@case("network JSON: a concrete form applying 'exec' to bytes is refused at load", fn.FileFormatError,
      ("concrete form ('known'.'expr') of function 'g' is refused", "'bytes', 'exec'"))
def _(tmp_path):
    refuse_running_code(lambda: concrete_file(f"Add(Symbol('s'), {exec_bytes(tmp_path / 'ran')})"),
                        tmp_path / "ran")


@case("network JSON: a builtin called by name ('print')", fn.FileFormatError,
      "the function 'print' is not one of the functions allowed here (none)")
def _(tmp_path):
    concrete_file("Function('print')(Symbol('s'))")


@case("network JSON: a power tower", fn.FileFormatError, "a power with an exponent beyond 1000")
def _(tmp_path):
    concrete_file("Pow(Integer(7), Pow(Integer(10), Integer(100000000)))")


@case("network JSON: a huge integer", fn.FileFormatError, "an integer of more than 400 digits")
def _(tmp_path):
    concrete_file("Mul(Symbol('s'), Integer(" + "7" * 1000 + "))")


@case("network JSON: nesting deeper than the parser takes", fn.FileFormatError, "not srepr text")
def _(tmp_path):
    concrete_file("sin(" * 5000 + "Symbol('s')" + ")" * 5000)


@case("network JSON: a concrete form with a symbol that is not an argument", fn.FileFormatError,
      "the symbol 'y' is not one of the symbols allowed here (s)")
def _(tmp_path):
    concrete_file("Add(Symbol('s'), Symbol('y'))")


@case("fitted JSON: an output expression applying 'exec'", fn.FileFormatError,
      ("The model description's field expressions['x'] is refused", "'bytes', 'exec'"))
def _(tmp_path):
    data = json.loads(fit_henon().to_json())
    data["spec"]["expressions"]["x"] = exec_bytes(tmp_path / "ran")
    refuse_running_code(lambda: fn.FittedNetwork.from_json(json.dumps(data)), tmp_path / "ran")


@case("evaluate: a concrete form built in Python that applies 'exec'", fn.DataError,
      "calls the function 'bytes', which has no numeric value here")
def _(tmp_path):
    s = sympy.Symbol("s")
    payload = sympy.Function("exec")(sympy.Function("bytes")(sympy.Tuple(*b"print(1)")))
    net, x, y = xy_network()
    net.output("z", net.neuron(fn.SUM, net.neuron(net.function("g", 1, known=sympy.Lambda(s, s + payload)), x), y))
    net.evaluate({"x": np.ones(2), "y": np.ones(2)})


@case("evaluate: a concrete form that is complex on the data", fn.DataError,
      "The function 'g' of neuron 'g#0' gives complex values on these data")
def _(tmp_path):
    s = sympy.Symbol("s")
    net, x, y = xy_network()
    net.output("z", net.neuron(fn.SUM, net.neuron(net.function("g", 1, known=sympy.Lambda(s, s + sympy.I * s)), x), y))
    net.evaluate({"x": -np.ones(2), "y": np.ones(2)})


# --------------------------------------------------- selection and simplify


def select_henon(grid=None, data=None, **kwargs):
    from funcnets.bases import Polynomial

    return fn.select(henon_network(), henon_data() if data is None else data,
                     {"degree": [1, 2]} if grid is None else grid,
                     bases=lambda degree: Polynomial(degree), constraints=["g(0)"], progress=False,
                     **kwargs)


@case("select: folds out of range", fn.ParameterError,
      "The 'cv' parameter of select must be an int in [2, 50]. Got 1 instead.")
def _(tmp_path):
    select_henon(cv=1)


@case("kfold_labels: more folds than samples", fn.ParameterError,
      "The 'cv' parameter of kfold_labels must be an int in [2, 7]. Got 8 instead.")
def _(tmp_path):
    from funcnets.learn import kfold_labels

    kfold_labels(7, 8)


@case("select: a grid parameter nothing takes", fn.ParameterError,
      "The 'candidates' parameter of select names ['degre'], which neither 'model' nor 'bases' accepts")
def _(tmp_path):
    select_henon(grid={"degre": [1, 2]})


@case("select: cross-validation of gridded data", fn.ParameterError,
      "The 'cv' parameter of select must be None for gridded data (grid=True). Got 3 instead.")
def _(tmp_path):
    u = np.linspace(0, 1, 8)
    fn.select(lambda n: fn.models.tensor_product_surface(n, n), {"s": u, "t": u, "P": np.outer(u, u)}, {"n": [3]},
              bases=lambda n: fn.bases.BSpline(n + 1), grid=True, cv=3, progress=False)


@case("select: the candidates given twice, also by their old name grid=", fn.ParameterError,
      "select takes its grid of candidates once: as 'candidates' (its third argument) or by the old name 'grid='.")
def _(tmp_path):
    from funcnets.bases import Polynomial

    fn.select(henon_network(), henon_data(), {"degree": [1]}, bases=lambda degree: Polynomial(degree),
              grid={"degree": [2]}, progress=False)


@case("select: an empty grid of candidates", fn.ParameterError,
      "The 'candidates' parameter of select must be a non-empty dict of parameter name -> non-empty list")
def _(tmp_path):
    select_henon(grid={"degree": []})


@case("select: unknown criterion", fn.ParameterError,
      "The 'criterion' parameter of select must be one of 'test_rmse'")
def _(tmp_path):
    select_henon(criterion="aic")


@case("select: no candidate can be fitted", fn.ParameterError,
      ("No candidate of the grid could be fitted", "5 equations (5 samples) cannot determine"))
def _(tmp_path):
    select_henon(grid={"degree": [6, 7]}, data=henon_data(5))


@case("select_surface: folds out of range", fn.ParameterError,
      "The 'cv' parameter of select_surface must be an int in [2, 120]. Got 1 instead.")
def _(tmp_path):
    from funcnets.surface import select_surface

    select_surface(grid_points(), sizes=range(4, 6), cv=1)


@case("select_surface: more folds than points", fn.ParameterError,
      "The 'cv' parameter of select_surface must be an int in [2, 120]. Got 121 instead.")
def _(tmp_path):
    from funcnets.surface import select_surface

    select_surface(grid_points(), sizes=range(4, 6), cv=121)


@case("select_surface: no size can be fitted", fn.ParameterError,
      ("No size could be fitted: (50, 50, 3): A 12 x 10 grid cannot determine 50 x 50 control "
       "points"))
def _(tmp_path):
    from funcnets.surface import select_surface

    select_surface(grid_points(), sizes=[50, 60])


@case("simplify: not a network", fn.ParameterError,
      "simplify() needs a funcnets Network (fn.Network or fn.models.*) or a functional equation "
      "(text such as 'f(x + y) = f(x) + f(y)', or a sympy Eq). Got the name 'associative' "
      "instead.")
def _(tmp_path):
    fn.simplify("associative")


@case("simplify: an equation without '='", fn.ParameterError,
      ("The equation 'f(x) + 1' has no '='", "Write it as 'left = right'"))
def _(tmp_path):
    fn.simplify("f(x) + 1")


@case("simplify: an equation with two '='", fn.ParameterError, "has more than one '='")
def _(tmp_path):
    fn.simplify("f(x) = f(y) = 1")


@case("simplify: an equation that cannot be read", fn.ParameterError,
      ("The equation 'f(x = 2' cannot be read", "Write it as 'left = right'"))
def _(tmp_path):
    fn.simplify("f(x = 2")


@case("simplify: an equation that holds trivially", fn.ParameterError, "holds trivially")
def _(tmp_path):
    fn.simplify("f(x + y) = f(y + x)")


@case("simplify: an equation without unknown function", fn.ParameterError, "has no unknown function")
def _(tmp_path):
    fn.simplify("x + y = 2*x")


@case("simplify: an equation with a function of two arities", fn.ParameterError,
      "uses the function 'f' with 2 arities")
def _(tmp_path):
    fn.simplify("f(x) = f(x, y)")


@case("simplify: an equation with a constant side", fn.ParameterError, "has the constant side 1")
def _(tmp_path):
    fn.simplify("f(x) = 1")


@case("simplify: an equation whose given functions are not in it", fn.ParameterError,
      ("The 'given' parameter of equation_network names 'g'", "the functions are a, alpha_0, b, f_0"))
def _(tmp_path):
    from funcnets.simplify.equation import equation_network

    equation_network("a(s)*b(t) = alpha_0(s)*f_0(t)", given=["g"])


@case("simplify: an equation no network can state", fn.ParameterError,
      ("cannot be stated by a network", "tan(x)"))
def _(tmp_path):
    fn.simplify("f(x) = tan(x)")


@case("simplify: theorems of the wrong type", fn.ParameterError,
      "The 'theorems' parameter of simplify must be a sequence of Theorem instances")
def _(tmp_path):
    fn.simplify(fn.models.associative(), theorems=["nope"])


# ------------------------------------------------------------------ surfaces


def grid_points(n_s=12, n_t=10):
    s, t = np.meshgrid(np.linspace(0, 1, n_s), np.linspace(0, 1, n_t), indexing="ij")
    return np.stack([s, t, np.sin(s + t)], axis=-1)


def fit_surface(*args, **kwargs):
    from funcnets.surface import fit_surface

    return fit_surface(*args, **kwargs)


def surface_text():
    return fit_surface(grid_points(), size=(5, 5)).to_json()


def edited_surface(edit):
    from funcnets.surface import BSplineSurface

    data = json.loads(surface_text())
    edit(data)
    return BSplineSurface.from_json(json.dumps(data))


@case("surface: parameters outside [0, 1]", fn.DataError,
      "60 of the 's' parameters lie outside [0, 1]. Rescale them")
def _(tmp_path):
    points = grid_points().reshape(-1, 3)
    fit_surface(points, params=(points[:, 0] * 2, points[:, 1]), size=5)


@case("surface: negative parameters", fn.DataError, "of the 's' parameters lie outside [0, 1]")
def _(tmp_path):
    points = grid_points().reshape(-1, 3)
    fit_surface(points, params=(points[:, 0] - 0.5, points[:, 1]), size=5)


@case("surface: ragged parameters (found by hypothesis)", fn.DataError,
      "params must be a pair (s, t) of numeric 1-D arrays in [0, 1]")
def _(tmp_path):
    points = grid_points().reshape(-1, 3)
    fit_surface(points, params=([[], [0.5, 0.2]], points[:, 1]), size=4)


@case("surface: parameters of the wrong length", fn.DataError, "params must have lengths (120, 120)")
def _(tmp_path):
    points = grid_points().reshape(-1, 3)
    fit_surface(points, params=(points[:10, 0], points[:, 1]), size=5)


@case("surface: negative degree", fn.ParameterError,
      "The 'degree' parameter of fit_surface must be an int >= 0. Got -1 instead.")
def _(tmp_path):
    fit_surface(grid_points(), size=5, degree=-1)


@case("surface: fractional degree", fn.ParameterError,
      "The 'degree' parameter of fit_surface must be an int >= 0. Got 2.5 instead.")
def _(tmp_path):
    fit_surface(grid_points(), size=5, degree=2.5)


@case("surface: degree too high for the size", fn.ParameterError,
      "must give at least degree + 1 = 8 control points in each direction. Got M = 5 instead.")
def _(tmp_path):
    fit_surface(grid_points(), size=5, degree=7)


@case("surface: size 0", fn.ParameterError,
      "The 'size' parameter of fit_surface must be an int >= 1. Got 0 instead.")
def _(tmp_path):
    fit_surface(grid_points(), size=0)


@case("surface: size of three numbers", fn.ParameterError,
      "The 'size' parameter of fit_surface must be an int or a pair (M, N). Got (5, 5, 5) instead.")
def _(tmp_path):
    fit_surface(grid_points(), size=(5, 5, 5))


@case("surface: no size", fn.ParameterError, "use funcnets.surface.select_surface to choose it")
def _(tmp_path):
    fit_surface(grid_points())


@case("surface: more control points than grid lines", fn.DataError,
      "A 12 x 10 grid cannot determine 50 x 5 control points")
def _(tmp_path):
    fit_surface(grid_points(), size=(50, 5))


@case("surface: fewer points than control points", fn.DataError,
      "20 points cannot determine 5 x 5 = 25 control points. Use fewer control points or more data.")
def _(tmp_path):
    fit_surface(grid_points().reshape(-1, 3)[:20], size=(5, 5))


@case("surface: points of the wrong shape", fn.DataError, "Got shape (5, 5, 5, 3).")
def _(tmp_path):
    fit_surface(np.zeros((5, 5, 5, 3)), size=4)


@case("surface: non-finite points", fn.DataError, "points contain 1 non-finite values.")
def _(tmp_path):
    points = grid_points()
    points[3, 4, 2] = np.nan
    fit_surface(points, size=4)


@case("surface: unknown knot rule", fn.ParameterError,
      "The 'knots' parameter of fit_surface must be 'uniform', 'averaging'")
def _(tmp_path):
    fit_surface(grid_points(), size=5, knots="magic")


@case("surface: knot spans with no data", fn.BasisError,
      ("has no data in the knot spans [0.4, 0.6), [0.6, 0.8), [0.8, 1) of the domain [0, 1]",
       "Add data points in the unsupported knot intervals"))
def _(tmp_path):
    points = grid_points().reshape(-1, 3)
    half = points[points[:, 0] < 0.4]
    fit_surface(half, params=(half[:, 0], half[:, 1]), size=(8, 4))


@case("surface: a file name instead of points", fn.DataError,
      "points must be an array, not the file name 'points.csv'; read the file first with "
      "funcnets.files.read_points(path).")
def _(tmp_path):
    fit_surface("points.csv", size=5)


@case("surface: ragged points", fn.DataError,
      "points must be a numeric array with rows of equal length")
def _(tmp_path):
    fit_surface([[1.0, 2.0, 3.0], [1.0, 2.0]], size=5)


@case("surface: collinear points cannot be parameterized on a plane", fn.DataError,
      "The 100 points are collinear (or coincide): no plane to project them on")
def _(tmp_path):
    fit_surface(np.column_stack([np.linspace(0, 1, 100)] * 3), size=4)


@case("surface, streamed: exactly collinear points (the scatter matrix's rounding is no plane)", fn.DataError,
      "The 100 points are collinear (or coincide): no plane to project them on")
def _(tmp_path):
    line = np.array([300.0, -1000.0, 2000.0]) + np.linspace(0, 1, 100)[:, None] * [1.0, 2.0, -0.5]
    fit_surface(lambda: iter([line[:50], line[50:]]), params="plane", size=4)


@case("surface: a plane that folds a height field", fn.SurfaceFitWarning,
      ("The fitted surface strays from the data (plane+foot-point(4) parameters): its control net reaches",
       "Try params='xy' if z is a height over x, y, smoothing='gcv' or fewer control points"))
def _(tmp_path):
    xy = np.random.default_rng(0).uniform(-1, 1, (3000, 2))  # z = f(x, y) steep: the best plane tilts
    fit_surface(np.c_[xy, np.sin(3 * xy[:, 0]) * np.cos(2 * xy[:, 1]) + 0.5 * xy[:, 1] ** 2],
                params="plane", size=(8, 8))


@case("surface: weights that are not numbers", fn.DataError,
      "The 'weights' parameter of fit_surface must be numbers, one per point (shape (100,)). Got str 'abc'")
def _(tmp_path):
    fit_surface(np.random.default_rng(0).random((100, 3)), params="xy", size=4, weights="abc")


@case("surface: a negative weight", fn.DataError,
      "The 'weights' parameter of fit_surface must be finite and nonnegative: 1 of the 100 are not "
      "(the first at index 7: -1)")
def _(tmp_path):
    fit_surface(np.random.default_rng(0).random((100, 3)), params="xy", size=4,
                weights=np.where(np.arange(100) == 7, -1.0, 1.0))


@case("surface, streamed: a negative weight", fn.DataError,
      "The 'weights' parameter of fit_surface must be finite and nonnegative: 1 of the 100 are not "
      "(the first at index 60: -3)")
def _(tmp_path):
    X, w = np.random.default_rng(0).random((100, 3)), np.where(np.arange(100) == 60, -3.0, 1.0)
    fit_surface(lambda: iter([X[:50], X[50:]]), params="xy", size=4, weights=lambda: iter([w[:50], w[50:]]))


@case("surface, streamed: a chunk's weights of the wrong shape", fn.DataError,
      "The 'weights' parameter of fit_surface must be one number per point: a chunk of 50 points got "
      "weights of shape (49,).")
def _(tmp_path):
    X, w = np.random.default_rng(0).random((100, 3)), np.ones(100)
    fit_surface(lambda: iter([X[:50], X[50:]]), params="xy", size=4, weights=lambda: iter([w[:49], w[50:]]))


def _streamed_cloud():
    xy = np.random.default_rng(0).random((400, 2))
    X = np.c_[xy, np.sin(3 * xy[:, 0]) * xy[:, 1]]
    return lambda: iter([X[:200], X[200:]])


@case("surface, streamed: a tolerance in norm='max'", fn.ParameterError,
      "fit_surface(tolerance=...) on streamed points does not take norm='max'")
def _(tmp_path):
    fit_surface(_streamed_cloud(), params="xy", tolerance=0.01, norm="max")


@case("surface, streamed: a tolerance with smoothing", fn.ParameterError,
      "on streamed points does not take smoothing: the rounds are plain least squares")
def _(tmp_path):
    fit_surface(_streamed_cloud(), params="xy", tolerance=0.01, smoothing=1e-3)


@case("surface, streamed: a tolerance with prescribed curves", fn.ParameterError,
      "on streamed points does not take curves: the rounds are plain least squares")
def _(tmp_path):
    fit_surface(_streamed_cloud(), params="xy", tolerance=0.01, curves={"s": []})


@case("surface, streamed: a tolerance with refine_positions=True", fn.ParameterError,
      "on streamed points does not take refine_positions=True")
def _(tmp_path):
    fit_surface(_streamed_cloud(), params="xy", tolerance=0.01, refine_positions=True)


@case("surface, streamed: a tolerance with params='plane'", fn.ParameterError,
      ("does not take the 'plane' parameterization: its foot points move every round", "Give params='xy'"))
def _(tmp_path):
    fit_surface(_streamed_cloud(), params="plane", tolerance=0.01)


@case("surface, streamed: a tolerance where the default parameterization is 'plane'", fn.ParameterError,
      "does not take the 'plane' parameterization (chosen by default: ")
def _(tmp_path):
    u, v = np.random.default_rng(1).random((2, 400))  # a tilted patch: the default projects on its plane
    X = np.c_[u, v, u + v] @ np.linalg.qr(np.random.default_rng(2).standard_normal((3, 3)))[0]
    fit_surface(lambda: iter([X[:200], X[200:]]), tolerance=0.01)


@case("surface, streamed: a tolerance whose round leaves tensor basis functions without data", fn.ToleranceError,
      ("Meeting the tolerance needs more control points than the data determine: the fit with 5 x 5",
       "have no data under their support"))
def _(tmp_path):
    a = np.random.default_rng(0).random((3000, 2)) * 0.5  # two opposite quarters of the square: no data
    xy = np.r_[a, a + 0.5]                               # in the other two once a knot splits both directions
    X = np.c_[xy, np.sin(6 * xy[:, 0]) * np.cos(5 * xy[:, 1])]
    fit_surface(lambda: iter([X[:3000], X[3000:]]), params="xy", tolerance=1e-3)


@case("surface: all weights zero", fn.DataError,
      "The 'weights' parameter of fit_surface is all zero: no point enters the fit")
def _(tmp_path):
    fit_surface(np.random.default_rng(0).random((100, 3)), params="xy", size=4, weights=np.zeros(100))


@case("surface: complex points", fn.DataError, "points must be real numbers; got a complex array")
def _(tmp_path):
    fit_surface(np.random.default_rng(0).random((100, 3)) + 0j, params="xy", size=4)


@case("surface: a parameter that is NaN", fn.DataError,
      "1 of the 's' parameters are not finite (the first at index 3)")
def _(tmp_path):
    s, t = np.random.default_rng(0).random((2, 100))
    fit_surface(s * t, params=(np.where(np.arange(100) == 3, np.nan, s), t), size=4)


@case("surface: corners without data (a disk of points)", fn.SingularSystemError,
      ("19 of the 144 tensor basis functions (i, j) have no data under their support: (0, 0)",
       "smoothing='gcv'"))
def _(tmp_path):
    x, y = np.random.default_rng(0).random((2, 400))
    disk = (x - 0.5) ** 2 + (y - 0.5) ** 2 < 0.2
    fit_surface(np.sin(x[disk]) * y[disk], params=(x[disk], y[disk]), size=12)


@case("surface: a negative smoothing weight", fn.ParameterError,
      "The 'smoothing' parameter of fit_surface must be None, a float >= 0 or 'gcv'. Got -0.5 instead.")
def _(tmp_path):
    fit_surface(np.random.default_rng(0).random((100, 3)), params="xy", size=4, smoothing=-0.5)


@case("select_surface: a smoothing weight that is no number", fn.ParameterError,
      "The 'smoothing' parameter of select_surface must be None, a float >= 0 or 'gcv'. Got 'auto' instead.")
def _(tmp_path):
    fn.surface.select_surface(np.random.default_rng(0).random((100, 3)), params="xy", smoothing="auto")


@case("surface: a smoothing weight that overflows", fn.DataError,
      "The penalty weight 1e+308 is too large: weight times the penalty's entries")
def _(tmp_path):
    fit_surface(np.random.default_rng(0).random((100, 3)), params="xy", size=4, smoothing=1e308)


@case("surface: a smoothing weight too heavy to solve", fn.SingularSystemError,
      "The penalty weight 1e+20 makes the 6 x 6 system too ill-conditioned to trust")
def _(tmp_path):
    fit_surface(np.random.default_rng(0).random((500, 3)), params="xy", size=6, smoothing=1e20)


@case("surface: an unknown roughness", fn.ParameterError,
      "The 'roughness' parameter of fit_surface must be one of 'auto', 'thin-plate', 'thin-plate-3'")
def _(tmp_path):
    fit_surface(np.random.default_rng(0).random((100, 3)), params="xy", size=4, smoothing="gcv",
                roughness="thin-plate-2")


@case("surface: data on a circle fix no quadratic (the third-order energy)", fn.SingularSystemError,
      "for the third-order energy a quadratic (six points not on a conic)")
def _(tmp_path):
    th = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    x, y = 0.5 + 0.4 * np.cos(th), 0.5 + 0.4 * np.sin(th)
    fit_surface(np.c_[x, y, x + np.cos(th)], params="xy", size=6, smoothing="gcv", roughness="thin-plate-3")


@case("tensor solve: several candidate penalties with a fixed weight", fn.DataError,
      "Several candidate penalties (thin-plate, thin-plate-3) need the weight 'gcv'")
def _(tmp_path):
    from funcnets.bases import BSpline
    from funcnets.learn.roughness import AUTO_ORDERS, tensor_penalties
    from funcnets.learn.tensor_normal import solve_scattered

    b = BSpline(5, domain=(0, 1))
    s, t = np.random.default_rng(0).random((2, 100))
    solve_scattered(b.design_matrix(s), b.design_matrix(t), s * t, penalty=(tensor_penalties(b, b, AUTO_ORDERS), 0.1))


def _grid_designs():
    B = np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]])
    return B, np.vstack([B, [[0.0, 1.0]]])  # a 3 x 4 grid


@case("tensor solve: grid column weights of the wrong shape", fn.DataError,
      "The 'weights' parameter of solve_tensor_lstsq must be one number per grid column, shape (4,). Got shape (3,)")
def _(tmp_path):
    from funcnets.learn.tensor import solve_tensor_lstsq

    solve_tensor_lstsq(*_grid_designs(), np.ones((3, 4)), grid=True, weights=(np.ones(3), np.ones(3)))


@case("tensor solve: grid column weights of the wrong shape, penalized (the same check)", fn.DataError,
      "The 'weights' parameter of solve_tensor_lstsq must be one number per grid column, shape (4,). Got shape (3,)")
def _(tmp_path):
    from funcnets.learn.tensor import solve_tensor_lstsq

    solve_tensor_lstsq(*_grid_designs(), np.ones((3, 4)), grid=True, weights=(np.ones(3), np.ones(3)),
                       penalty=(np.eye(4), 0.1))


@case("tensor solve: grid values of the wrong shape with full grid weights", fn.DataError,
      "values must have shape (3, 4) or (3, 4, 'd') to match the design matrices")
def _(tmp_path):
    from funcnets.learn.tensor import solve_tensor_lstsq

    solve_tensor_lstsq(*_grid_designs(), np.ones((3, 3)), grid=True, weights=np.ones((3, 4)))


@case("tensor solve: a constraint on no coefficient with a nonzero value", fn.DataError,
      "1 equality constraints read 0 = (nonzero value): they involve no coefficient")
def _(tmp_path):
    from funcnets.learn.tensor import solve_tensor_lstsq

    B = _grid_designs()[0]
    K = np.zeros((2, 4))
    K[0, 0] = 1.0
    solve_tensor_lstsq(B, B, np.ones((3, 3)), grid=True, constraints=(K, np.array([1.0, 2.0])))


@case("TensorBlock.solve: a NaN weight with a penalty (was \"values contain 200 non-finite entries\")",
      fn.DataError, "The 'weights' parameter of TensorBlock.solve must be finite and nonnegative: 1 of the 200 "
      "are not (the first at index 3: nan)")
def _(tmp_path):
    from funcnets.learn.problem import check_problem

    u = np.random.default_rng(0).random((200, 2))
    problem = check_problem(fn.models.tensor_product_surface(3, 3),
                            {"s": u[:, 0], "t": u[:, 1], "P": np.sin(u[:, 0])}, fn.bases.BSpline(4))
    form = problem.form
    form.attach_bases(problem.bases, problem.data)
    weights = np.ones(200)
    weights[3] = np.nan
    form.tensor.solve(form, problem.data, weights, False, 1e12, penalty=0.1)


@case("grid_normal_equations: a full array of grid weights", fn.DataError,
      "The 'weights' parameter of grid_normal_equations must be a pair (ws, wt) of per-row and per-column weights")
def _(tmp_path):
    from funcnets.learn.tensor import grid_normal_equations

    B = _grid_designs()[0]
    grid_normal_equations(B, B, np.ones((3, 3)), np.ones((3, 3)))


@case("remove_knots: a normal matrix G of the wrong shape", fn.ParameterError,
      "The normal matrix G given to remove_knots must have shape (25, 25) for the 5 x 5 net")
def _(tmp_path):
    from funcnets.bases.bspline_kernels import SplineRows
    from funcnets.surface.knot_removal import remove_knots

    s, t = np.random.default_rng(0).random((2, 300))
    U = np.r_[[0.0] * 4, 0.5, [1.0] * 4]
    remove_knots((SplineRows(s, U, 3), SplineRows(t, U, 3)), (s * t)[:, None], None, (U, U), (3, 3),
                 np.zeros((5, 5, 1)), 1.0, 2.0, G=np.eye(16))


@case("remove_grid_knots: a direction's normal matrix of the wrong shape", fn.ParameterError,
      "The normal matrices given to remove_grid_knots must have shapes (5, 5) and (5, 5) for the 5 x 5 net")
def _(tmp_path):
    from funcnets.surface.knot_removal import remove_grid_knots

    U = np.r_[[0.0] * 4, 0.5, [1.0] * 4]
    remove_grid_knots((np.eye(4), np.eye(5)), np.zeros((5, 5, 1)), (U, U), (3, 3), 1.0, 2.0)


@case("choose_weight: a penalty matrix of the wrong shape", fn.ParameterError,
      "A penalty matrix for these normal equations must have shape (25, 25). Got (3, 3) instead.")
def _(tmp_path):
    from funcnets.bases import BSpline
    from funcnets.learn.tensor_gcv import choose_weight
    from funcnets.learn.tensor_normal import tensor_normal_equations

    b = BSpline(5, domain=(0, 1))
    s, t = np.random.default_rng(0).random((2, 100))
    choose_weight(tensor_normal_equations(b.design_matrix(s), b.design_matrix(t), s * t), np.eye(3))


@case("choose_weight: a penalty matrix with NaN", fn.ParameterError,
      "A penalty matrix must be finite; this one holds NaN or infinite entries.")
def _(tmp_path):
    from funcnets.bases import BSpline
    from funcnets.learn.tensor_gcv import choose_weight
    from funcnets.learn.tensor_normal import tensor_normal_equations

    b = BSpline(5, domain=(0, 1))
    s, t = np.random.default_rng(0).random((2, 100))
    choose_weight(tensor_normal_equations(b.design_matrix(s), b.design_matrix(t), s * t), np.full((25, 25), np.nan))


@case("solve_tensor_normal: a penalty matrix with NaN (the one check of choose_weight)", fn.DataError,
      "A penalty matrix must be finite; this one holds NaN or infinite entries.")
def _(tmp_path):
    from funcnets.bases import BSpline
    from funcnets.learn.tensor import solve_tensor_normal, tensor_normal_equations

    b = BSpline(5, domain=(0, 1))
    s, t = np.random.default_rng(0).random((2, 100))
    P = np.eye(25)
    P[3, 3] = np.nan
    solve_tensor_normal(tensor_normal_equations(b.design_matrix(s), b.design_matrix(t), s * t), penalty=(P, 0.1))


@case("choose_roughness: candidates not in a dict", fn.ParameterError,
      "choose_roughness needs at least one candidate penalty, as a dict {name: matrix}. Got list")
def _(tmp_path):
    from funcnets.bases import BSpline
    from funcnets.learn.tensor_gcv import choose_roughness
    from funcnets.learn.tensor_normal import tensor_normal_equations

    b = BSpline(5, domain=(0, 1))
    s, t = np.random.default_rng(0).random((2, 100))
    choose_roughness(tensor_normal_equations(b.design_matrix(s), b.design_matrix(t), s * t), [np.eye(25)])


@case("fit: roughness with minimax on a tensor model", fn.ParameterError,
      "applies to tensor-product models fitted by least squares (method='lstsq')")
def _(tmp_path):
    from funcnets.bases import BSpline

    s, t = np.random.default_rng(0).random((2, 200))
    b = BSpline(5, domain=(0, 1))
    fn.fit(fn.simplify(fn.models.tensor_product_surface(4, 4)), data={"s": s, "t": t, "P": s * t},
           bases={"f": b, "f*": b}, method="minimax", roughness="thin-plate-3")


@case("surface: GCV with as many points as the null space", fn.SingularSystemError,
      ("3 data leave no residual degrees of freedom", "keeps the penalty's null space, 3 degrees of freedom"))
def _(tmp_path):
    x, y = np.random.default_rng(0).random((2, 3))
    fit_surface(np.c_[x, y, x + y], params="xy", size=8, smoothing="gcv")


@case("choose_roughness: no candidates", fn.ParameterError, "choose_roughness needs at least one candidate penalty")
def _(tmp_path):
    from funcnets.bases import BSpline
    from funcnets.learn.tensor_gcv import choose_roughness
    from funcnets.learn.tensor_normal import tensor_normal_equations

    b = BSpline(5, domain=(0, 1))
    s, t = np.random.default_rng(0).random((2, 100))
    choose_roughness(tensor_normal_equations(b.design_matrix(s), b.design_matrix(t), s * t), {})


@case("surface: evaluation outside [0, 1]", fn.DataError,
      "1 of the 1 's' parameters lie outside [0, 1] (or are not finite)")
def _(tmp_path):
    fit_surface(grid_points(), size=(5, 5))(np.array([1.5]), np.array([0.5]))


@case("surface JSON: truncated", fn.FileFormatError,
      "The B-spline surface file is not valid JSON")
def _(tmp_path):
    from funcnets.surface import BSplineSurface

    text = surface_text()
    BSplineSurface.from_json(text[: len(text) // 2])


@case("surface JSON: truncated file", fn.FileFormatError, "is not valid JSON (line ")
def _(tmp_path):
    from funcnets.surface import BSplineSurface

    atomic_write(tmp_path / "surface.json", surface_text()[:-3])
    BSplineSurface.from_json(tmp_path / "surface.json")


@case("surface JSON: a network file", fn.FileFormatError,
      'Not a funcnets B-spline surface: expected a JSON object with "format"')
def _(tmp_path):
    from funcnets.surface import BSplineSurface

    BSplineSurface.from_json(fn.models.associative().to_json())


def curve_text():
    from funcnets.surface import BSplineCurve

    return BSplineCurve([[0.0, 0.0], [1.0, 2.0], [2.0, 0.0], [3.0, 1.0]], [0, 0, 0, 0, 1, 1, 1, 1], 3).to_json()


@case("curve JSON: a surface file", fn.FileFormatError,
      'Not a funcnets B-spline curve: expected a JSON object with "format"')
def _(tmp_path):
    from funcnets.surface import BSplineCurve

    BSplineCurve.from_json(surface_text())


@case("curve JSON: truncated file", fn.FileFormatError, "The B-spline curve file is not valid JSON")
def _(tmp_path):
    from funcnets.surface import BSplineCurve

    atomic_write(tmp_path / "curve.json", curve_text()[:-3])
    BSplineCurve.from_json(tmp_path / "curve.json")


@case("curve JSON: knots edited", fn.FileFormatError, "The B-spline curve file is inconsistent")
def _(tmp_path):
    from funcnets.surface import BSplineCurve

    data = json.loads(curve_text())
    data["knots"] = data["knots"][:-1]
    BSplineCurve.from_json(json.dumps(data))


@case("curve JSON: a newer version", fn.FileFormatError, "this funcnets reads version 1")
def _(tmp_path):
    from funcnets.surface import BSplineCurve

    data = json.loads(curve_text())
    data["version"] = 2
    BSplineCurve.from_json(json.dumps(data))


@case("surface JSON: degree edited", fn.FileFormatError,
      "A degree-9 B-spline needs at least 10 control points in the s-direction. Got 5 instead.")
def _(tmp_path):
    edited_surface(lambda d: d.update(degree=[9, 9]))


@case("surface JSON: negative degree", fn.FileFormatError,
      "The B-spline surface file's field 'degree[0]' must be an integer in [0, 32]. Got -1.")
def _(tmp_path):
    edited_surface(lambda d: d.update(degree=[-1, 3]))


@case("surface JSON: a knot removed", fn.FileFormatError,
      "The knot vector of the s-direction must have 9 entries")
def _(tmp_path):
    edited_surface(lambda d: d["knots"][0].pop())


@case("surface JSON: knots reversed", fn.FileFormatError,
      "The knot vector of the s-direction must be finite and nondecreasing.")
def _(tmp_path):
    edited_surface(lambda d: d["knots"][0].reverse())


@case("surface JSON: a null control point", fn.FileFormatError,
      "The B-spline surface file's field 'control_points' must be a 2 or 3-dimensional array of finite "
      "numbers, at most 100000 a side. Got an array of shape (5, 5, 3) holding None.")
def _(tmp_path):
    edited_surface(lambda d: d["control_points"][0][0].__setitem__(0, None))


@case("surface JSON: a field removed", fn.FileFormatError,
      "The B-spline surface file's field 'knots' must be present. It is missing.")
def _(tmp_path):
    edited_surface(lambda d: d.pop("knots"))


@case("surface JSON: metadata of the wrong type", fn.FileFormatError,
      "The B-spline surface file's field 'metadata' must be a JSON object (or null). Got 5.")
def _(tmp_path):
    edited_surface(lambda d: d.update(metadata=5))


@case("surface JSON: a degree of Infinity", fn.FileFormatError,
      "The B-spline surface file's field 'degree' must be an integer in [0, 32] or an array")
def _(tmp_path):
    edited_surface(lambda d: d.update(degree=float("inf")))


@case("surface JSON: a degree of 100000", fn.FileFormatError,
      "The B-spline surface file's field 'degree[0]' must be an integer in [0, 32]. Got 100000.")
def _(tmp_path):
    edited_surface(lambda d: d.update(degree=[100000, 3]))


@case("surface JSON: a NUL in the text", fn.FileFormatError, "nor a path (it holds a NUL character)")
def _(tmp_path):
    from funcnets.surface import BSplineSurface

    BSplineSurface.from_json("\x00" + surface_text())


@case("surface JSON: an xy_frame that is not a mapping", fn.FileFormatError,
      "The B-spline surface file's field 'metadata.xy_frame' must be a JSON object. Got 5.")
def _(tmp_path):
    edited_surface(lambda d: d["metadata"].update(xy_frame=5))


@case("surface JSON: a metadata error written as text", fn.FileFormatError,
      "field 'metadata.rms_error' must be a finite number >= 0. Got 'small'.")
def _(tmp_path):
    edited_surface(lambda d: d["metadata"].update(rms_error="small"))


@case("surface JSON: a version of 5000 digits", fn.FileFormatError, "a number of more than 4300 digits")
def _(tmp_path):
    from funcnets.surface import BSplineSurface

    BSplineSurface.from_json(surface_text().replace('"version": 1', '"version": ' + "9" * 5000))


@case("fitted JSON: an output sign of 7", fn.FileFormatError,
      "field 'diagnostics.output_signs.x' must be one of 1, -1. Got 7.")
def _(tmp_path):
    edited_fitted(lambda d: d["diagnostics"].update(output_signs={"x": 7}))


@case("fitted JSON: a basis of 1e9 functions", fn.FileFormatError,
      "field 'bases.f.n_basis' must be an integer in [1, 100000]. Got 1000000000.")
def _(tmp_path):
    edited_fitted(lambda d: d["bases"].update(f={"family": "bspline", "n_basis": 10**9, "degree": 3,
                                                 "knots": "uniform", "domain": [0, 1]}))


@case("fitted JSON: a basis larger than the file's coefficients", fn.FileFormatError,
      "basis of 'f' declares n_basis = 5000, more than the")
def _(tmp_path):
    edited_fitted(lambda d: d["bases"].update(f={"family": "bspline", "n_basis": 5000, "degree": 3,
                                                 "knots": "uniform", "domain": [0, 1]}))


@case("network JSON: a byte that is not UTF-8", fn.FileFormatError, "is not UTF-8 text (line ")
def _(tmp_path):
    raw = fn.models.associative().to_json().encode().replace(b'"associative"', b'"assoc\xe9"')
    (tmp_path / "net.json").write_bytes(raw)
    fn.Network.load(tmp_path / "net.json")


@case("network JSON: a version of true", fn.FileFormatError, "Network file version True is not supported")
def _(tmp_path):
    data = json.loads(fn.models.associative().to_json())
    data["version"] = True
    fn.Network.from_json(json.dumps(data))


@case("basis: a billion B-splines", fn.ParameterError,
      "The 'n_basis' parameter of BSpline must be an int <= 100000 (a limit of funcnets")
def _(tmp_path):
    fn.bases.BSpline(10**9)


@case("points: a .npy header declaring more than the file holds", fn.FileFormatError,
      "its .npy header declares an array of shape (1000000000000, 3)")
def _(tmp_path):
    import struct

    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000000, 3), }".ljust(53) + "\n"
    (tmp_path / "huge.npy").write_bytes(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode())
    read_points(tmp_path / "huge.npy")


@case("points: a PLY header longer than 1 MB", fn.FileFormatError, "no 'end_header' line in its first")
def _(tmp_path):
    pytest.importorskip("plyfile")
    atomic_write(tmp_path / "big.ply", "ply\nformat ascii 1.0\ncomment " + "x" * (1 << 21) + "\nelement vertex 1\n"
                 "property float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n")
    read_points(tmp_path / "big.ply")


@case("STEP: a file that is not STEP", fn.FileFormatError, "is not a readable STEP file (OpenCASCADE refused it)")
def _(tmp_path):
    pytest.importorskip("OCP")
    atomic_write(tmp_path / "s.step", "solid cube\nendsolid\n")
    fn.surface.BSplineSurface.from_step(tmp_path / "s.step")


@case("IGES: a file with curves but no surface", fn.FileFormatError, "holds no non-rational B-spline surface")
def _(tmp_path):
    pytest.importorskip("OCP")
    fn.surface.BSplineCurve(np.eye(3), [0, 0, 0, 1, 1, 1], 2).to_iges(tmp_path / "c.igs")
    fn.surface.BSplineSurface.from_iges(tmp_path / "c.igs")


@case("GeoTIFF: three bands, not one of heights", fn.FileFormatError, "has 3 bands; a DEM is one band of heights")
def _(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    with rasterio.open(tmp_path / "rgb.tif", "w", driver="GTiff", height=2, width=2, count=3,
                       dtype="uint8") as target:
        target.write(np.zeros((3, 2, 2), "uint8"))
    read_points(tmp_path / "rgb.tif")


@case("GeoTIFF: every cell no-data", fn.FileFormatError, "holds no points: every one of its 4 cells is no-data")
def _(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    with rasterio.open(tmp_path / "void.tif", "w", driver="GTiff", height=2, width=2, count=1,
                       dtype="float32", nodata=-1.0) as target:
        target.write(np.full((1, 2, 2), -1.0, "float32"))
    read_points(tmp_path / "void.tif")


@case("fit CLI: a header of more than 10000 names", fn.FileFormatError,
      "the header names 10001 columns; funcnets reads at most 10000")
def _(tmp_path):
    from funcnets.cli.fit_cmd import read_columns

    n = 10_001
    atomic_write(tmp_path / "wide.csv", ",".join(f"c{i}" for i in range(n)) + "\n" + ",".join(["1"] * n) + "\n")
    read_columns(tmp_path / "wide.csv")


@case("draw: unsupported picture format", fn.ParameterError,
      "Cannot write a picture in the format 'bmpx' (x.bmpx). Use one of: ")
def _(tmp_path):
    fn.draw(fn.models.associative(), tmp_path / "x.bmpx")


# ---------------------------------------------------------------------- NURBS (rational=True)


def quarter_arc(n=20):
    theta = np.linspace(0, np.pi / 2, n)
    return np.c_[np.cos(theta), np.sin(theta)]


def sphere_grid(n=8):
    a = np.linspace(0, np.pi / 2, n)
    th, ph = np.meshgrid(a, a, indexing="ij")
    return np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1)


@case("NURBS: a rational fit that needs a non-positive weight", fn.FitError,
      ("The rational fit needs the weight w_", "a NURBS needs positive weights"))
def _(tmp_path):
    s = np.linspace(0, 1, 40)
    X = np.c_[s, np.random.default_rng(0).normal(size=40)]
    fn.surface.fit_curve(X, size=6, degree=2, params=s, rational=True)


@case("NURBS: a knot cell without points in a rational fit", fn.SingularSystemError,
      "a knot cell, a span in s times a span in t, holds no points")
def _(tmp_path):
    u = np.random.default_rng(0).random((400, 2)) * 0.5
    u[200:] += 0.5  # two diagonal cells of the 2 x 2 knot spans hold the points, two hold none
    X = np.c_[u, np.sin(u[:, 0]) * np.cos(u[:, 1])]
    fn.surface.fit_surface(X, params=(u[:, 0], u[:, 1]), size=4, degree=2, rational=True)


@case("fn.fit: the rational network on points a polynomial fits (the weights are free)", fn.SingularSystemError,
      ("leaves its weights free", "Fit the polynomial model"))
def _(tmp_path):
    from funcnets.surface.rational import rational_curve_network

    s = np.linspace(0, 1, 40)
    data = {"s": s, "x_1": s, "x_2": 1 - 2 * s, "r_1": np.zeros(40), "r_2": np.zeros(40)}  # a line
    family = fn.bases.BSpline(3, degree=2, knots=np.r_[0, 0, 0, 1, 1, 1.0], domain=(0.0, 1.0))
    fn.fit(rational_curve_network(3, 2), data, bases={"f": family}, constraints=["w_0 + w_1 + w_2 - 3"])


@case("NURBS: smoothing with rational=True", fn.ParameterError,
      "fit_surface(..., rational=True) takes no 'smoothing'")
def _(tmp_path):
    fn.surface.fit_surface(sphere_grid(), size=3, degree=2, smoothing=0.1, rational=True)


@case("NURBS: prescribed curves with rational=True", fn.ParameterError,
      "fit_surface(..., rational=True) takes no prescribed 'curves'")
def _(tmp_path):
    fn.surface.fit_surface(sphere_grid(), size=3, degree=2, curves={"s": []}, rational=True)


@case("NURBS: streamed points with rational=True", fn.ParameterError,
      "takes points in memory only")
def _(tmp_path):
    fn.surface.fit_surface(lambda: [sphere_grid().reshape(-1, 3)], size=3, degree=2, rational=True)


@case("NURBS: a non-positive weight in the constructor", fn.DataError,
      "The weights of a NURBSSurface must be finite and positive: weight (1, 0) is -1.0")
def _(tmp_path):
    from funcnets.surface.nurbs import NURBSSurface

    w = np.ones((3, 3))
    w[1, 0] = -1.0
    NURBSSurface(np.zeros((3, 3, 3)), w, ([0, 0, 0, 1, 1, 1], [0, 0, 0, 1, 1, 1]), 2)


@case("NURBS: weights of the wrong shape", fn.DataError,
      "The weights of a NURBSCurve must have shape (3,), one per control point. Got shape (2,)")
def _(tmp_path):
    fn.surface.NURBSCurve(quarter_arc(3), [1.0, 1.0], [0, 0, 0, 1, 1, 1], 2)


@case("NURBS: a JSON file without weights", fn.FileFormatError, "The NURBS curve file has no 'weights' field")
def _(tmp_path):
    data = fn.surface.fit_curve(quarter_arc(), size=3, degree=2, rational=True).to_dict()
    del data["weights"]
    fn.surface.NURBSCurve.from_dict(data)


@case("NURBS: STEP export of a rational surface", fn.ParameterError,
      "funcnets' STEP writer writes non-rational B-splines only (it would drop them)")
def _(tmp_path):
    fn.surface.fit_surface(sphere_grid(), size=3, degree=2, rational=True).to_step(tmp_path / "s.step")


@case("NURBS: a rational curve as a scipy BSpline", fn.ParameterError,
      "A NURBSCurve is not a scipy BSpline (it has weights)")
def _(tmp_path):
    fn.surface.fit_curve(quarter_arc(), size=3, degree=2, rational=True).bspline


@case("NURBS: a rational height field lifted to 3-D", fn.DataError,
      "A rational height field (d = 1) has no exact 3-D NURBS of the same degree")
def _(tmp_path):
    s = t = np.linspace(0, 1, 6)
    S, T = np.meshgrid(s, t, indexing="ij")
    fn.surface.fit_surface((1 + S * T)[..., None], params=(s, t), size=3, degree=2,
                           rational=True).to_obj(tmp_path / "h.obj")


@case("NURBS: a rational curve prescribed on a polynomial surface", fn.DataError,
      "is rational (a NURBSCurve with unequal weights); prescribed curves and Gordon surfaces")
def _(tmp_path):
    arc = fn.surface.fit_curve(np.c_[quarter_arc(20), np.zeros(20)], size=3, degree=2, rational=True)
    u = np.linspace(0, 1, 8)
    S, T = np.meshgrid(u, u, indexing="ij")
    fn.surface.fit_surface(np.stack([S, T, S * T], -1), params=(u, u), size=4, degree=2,
                           curves={"s": [(0.0, arc)]})


@case("SOM: too few points for a map", fn.DataError,
      "params='som' needs scattered points of shape (n, 2) or (n, 3) with n >= 4")
def _(tmp_path):
    from funcnets.surface.som import som_parameters

    som_parameters(np.eye(3))
@case("surface: a tolerance below the noise the data show", fn.ToleranceError,
      ("lies below the noise the data show", "Ask for a tolerance of at least"))
def _(tmp_path):
    s = t = np.linspace(0, 1, 40)
    z = np.add.outer(s, t) + 0.05 * np.random.default_rng(0).standard_normal((40, 40))
    fn.surface.fit_surface(z[..., None], params=(s, t), tolerance=0.005)


@case("surface: a tolerance that needs more control points than data", fn.ToleranceError,
      "needs more control points than the data determine")
def _(tmp_path):
    u = np.repeat(np.linspace(0, 1, 5), 2)  # two points at each of 5 parameters: no spline meets 0.1
    fn.surface.fit_curve(np.tile([0.0, 1.0], 5), params=u, tolerance=0.1)


@case("surface: a fit to a tolerance stops at its round limit", fn.ToleranceWarning,
      ("stopped at its limit of 2 rounds", "best fit is returned"))
def _(tmp_path):
    s = t = np.linspace(0, 1, 30)
    z = np.tanh(20 * (np.add.outer(s, t) - 1))
    fn.surface.fit_surface(z[..., None], params=(s, t), tolerance=1e-4, max_rounds=2)


@case("surface: a bad tolerance", fn.ParameterError, "'tolerance' parameter of fit_surface must be a positive")
def _(tmp_path):
    fn.surface.fit_surface(np.zeros((6, 6, 1)), tolerance=-1.0)


@case("surface: an unknown norm of a tolerance", fn.ParameterError, "norm")
def _(tmp_path):
    fn.surface.fit_surface(np.zeros((6, 6, 1)), tolerance=1.0, norm="l1")


@case("surface: rational=True with a tolerance", fn.ParameterError,
      "fit_surface(..., rational=True) takes a size, not a tolerance")
def _(tmp_path):
    fn.surface.fit_surface(np.zeros((6, 6, 1)), rational=True, tolerance=1.0)


@case("curve: rational=True with a tolerance", fn.ParameterError,
      "fit_curve(..., rational=True) takes a size, not a tolerance")
def _(tmp_path):
    fn.surface.fit_curve(np.c_[np.arange(10.0), np.arange(10.0)], rational=True, tolerance=0.1)


@case("curve: neither size nor tolerance", fn.ParameterError, "fit_curve needs size=")
def _(tmp_path):
    fn.surface.fit_curve(np.c_[np.arange(10.0), np.arange(10.0)])


@case("curve: a tolerance whose knots leave a basis function with weights 0 only", fn.ToleranceError,
      ("leave a basis function without data (or with weights 0 only)", "give those points positive weights"))
def _(tmp_path):
    u = np.linspace(0, 1, 200)
    fn.surface.fit_curve(np.abs(u - 0.3) + np.where(u > 0.5, np.sin(40 * u), 0.0), params=u,
                         weights=np.where(u > 0.5, 0.0, 1.0), tolerance=1e-4)


@case("curve: a tolerance below the noise the data show", fn.ToleranceError, "lies below the noise")
def _(tmp_path):
    x = np.linspace(0, 1, 300)
    fn.surface.fit_curve(np.sin(3 * x) + 0.1 * np.random.default_rng(1).standard_normal(300), params=x,
                         tolerance=0.01)


# ---------------------------------------------------------------------- CLI


def cli_load(spec):
    from funcnets.cli import load_network

    return load_network(spec)


@case("CLI: unknown model suggests close names", fn.ParameterError,
      "Unknown model 'tensor_prodct_surface'. Did you mean 'tensor_product_surface'?")
def _(tmp_path):
    cli_load("tensor_prodct_surface:3,3")


@case("CLI: unknown model lists the models", fn.ParameterError,
      "Prebuilt models: additive, associative, generalized_associative, parametric_curve, "
      "rational_curve, rational_surface, separable, tensor_product_surface; or give a network file "
      "ending in .json")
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


@pytest.mark.parametrize("row", CASES, ids=[c.id for c in CASES])
def test_bad_input(row, tmp_path):
    if issubclass(row.expected, Warning):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            row.factory(tmp_path)
        messages = [str(w.message) for w in caught if type(w.message) is row.expected]
        assert messages, f"no {row.expected.__name__}; got {[str(w.message) for w in caught]}"
        assert any(all(f in m for f in fragments(row)) for m in messages), messages
        return
    with pytest.raises(Exception) as info:
        row.factory(tmp_path)
    error = info.value
    assert type(error) is row.expected, f"{type(error).__name__}: {error}"
    for fragment in fragments(row):
        assert fragment in str(error)
    assert "\n" not in str(error)


def fragments(row):
    return (row.fragment,) if isinstance(row.fragment, str) else row.fragment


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
    (["fit-surface", "bad.csv", "--size", "4x4"],
     "bad.csv, line 3: expected 3 columns (as on line 2), got 2: '1,2'"),
    (["fit-surface", "missing.csv", "--size", "4x4"], "Cannot read points from missing.csv"),
    (["fit-surface", "points.csv", "--size", "4"], "The '--size' option of fit-surface must read MxN"),
    (["fit-surface", "points.csv", "--size", "40x40"], "100 points cannot determine 40 x 40"),
    (["fit-surface", "points.csv", "--rational", "--select", "3:4"],
     "--rational fits a NURBS surface of one --size to points in memory; it is not done with --select"),
    (["fit-surface", "points.csv", "--size", "4x4", "--degree", "-1"],
     "The 'degree' parameter of fit_surface must be an int >= 0. Got -1 instead."),
    (["draw", "associative", "-o", "x.bmpx"], "Cannot write a picture in the format 'bmpx'"),
    (["fit-surface", "points.csv", "--size", "4x4", "--degree", "100000"],
     "The 'degree' parameter of fit_surface must be an int <= 32 (a limit of funcnets"),
    (["fit-surface", "points.csv", "--szie", "4x4"], "fit-surface: unknown option --szie; did you mean --size?"),
    (["fit-surface", "points.csv"], "fit-surface: one of the arguments --size --select --tolerance is required"),
    (["predict", "fitted.json", "points.csv", "--shape", "4x4"],
     "--shape sets the cells of a raster prediction; points.csv is not a raster (.tif, .tiff)."),
    (["predict", "surface.json", "dem.tif"], "predict on the raster dem.tif writes a GeoTIFF: give -o out.tif."),
    (["simplify", "f(x) = "], "The equation 'f(x) = ' cannot be read: not a formula"),
    (["fit-surface", "points.npy", "--tolerance", "0.01", "--norm", "max"],
     "fit_surface(tolerance=...) on streamed points does not take norm='max'"),
    (["fit-surface", "points.npy", "--tolerance", "0.01"], "Give params='xy' (a height field; --params xy from"),
]


def write_cli_inputs(folder):
    s, t = np.meshgrid(np.linspace(0, 1, 10), np.linspace(0, 1, 10))
    table = np.column_stack([s.ravel(), t.ravel(), np.sin(s + t).ravel()])
    atomic_write(folder / "points.csv", "x,y,z\n" + "".join(f"{a},{b},{c}\n" for a, b, c in table.tolist()))
    atomic_write(folder / "bad.csv", "x,y,z\n0,0,1\n1,2\n")
    np.save(folder / "points.npy", table)  # (streamed input)


def cli_id(param):
    return None if hasattr(param, "marks") else " ".join(param[0])  # pytest.param has its id


@pytest.mark.parametrize("argv, fragment", CLI_ERRORS, ids=[cli_id(p) for p in CLI_ERRORS])
def test_cli_user_error_is_one_line_and_status_2(argv, fragment, capsys, tmp_path, monkeypatch):
    run_cli_expecting(argv, fragment, 2, capsys, tmp_path, monkeypatch)


#: Files that cannot be read or written: user errors too (status 2), found before the work.
CLI_OS_ERRORS = [
    (["simplify", "associative", "-o", "no/such/folder/s.json"],
     "No such file or directory: no/such/folder/s.json"),
    (["fit-surface", "points.csv", "--size", "4x4", "-o", "no/such/folder/s.json"],
     "No such file or directory: no/such/folder/s.json"),
    (["fit-surface", "points.csv", "--size", "4x4", "--plot", "no/such/folder/s.png"],
     "No such file or directory: no/such/folder/s.png"),
]


@pytest.mark.parametrize("argv, fragment", CLI_OS_ERRORS, ids=[cli_id(p) for p in CLI_OS_ERRORS])
def test_cli_file_error_is_one_line_and_status_2_before_the_work(argv, fragment, capsys, tmp_path,
                                                                   monkeypatch):
    from funcnets.cli import main

    monkeypatch.chdir(tmp_path)
    write_cli_inputs(tmp_path)
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""  # refused before simplifying or fitting: nothing was computed to lose
    assert captured.err == f"funcnets: error: {fragment}\n"
    assert not (tmp_path / "no").exists()


def run_cli_expecting(argv, fragment, status, capsys, tmp_path, monkeypatch):
    from funcnets.cli import main

    monkeypatch.chdir(tmp_path)
    write_cli_inputs(tmp_path)
    assert main(argv) == status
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
    debug = subprocess.run([sys.executable, "-c", code, "--debug", *argv], capture_output=True,
                           text=True, cwd=tmp_path, env=env, timeout=120)
    assert debug.returncode != 0  # (without --debug: the in-process tests above)
    assert "Traceback (most recent call last)" in debug.stderr
    assert fragment in debug.stderr.splitlines()[-1]
