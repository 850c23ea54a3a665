"""Opening a network or fitted-model file is as safe as opening a CSV.

Crafted expressions (code execution through undefined functions named like
builtins, power towers, huge integers, deep nesting) are refused at load time
with a FileFormatError naming the field and the offending name, or are inert;
expressions built in Python can reach nothing but numpy and the callables the
user binds.  A hypothesis test mutates the expression fields of saved files
and checks that nothing but FuncNetError escapes and no sentinel file appears.
"""

import contextlib
import json
import signal

import numpy as np
import pytest
import sympy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import funcnets as fn
from funcnets.bases import Custom, Polynomial
from funcnets.learn import FittedNetwork, fit
from test_bad_inputs import henon_network as henon  # x = f(a) + g(b), as in the bad-input table

#: Seconds any single load or use may take before the test fails (a hang guard, not a timing).
LIMIT = 20


@contextlib.contextmanager
def time_limit(seconds=LIMIT):
    """Fail instead of hanging (SIGALRM; the suite runs on POSIX)."""

    def stop(signum, frame):
        raise AssertionError(f"took more than {seconds} s: a file made funcnets compute for long")

    old = signal.signal(signal.SIGALRM, stop)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def exec_payload(sentinel):
    """srepr text that, if a builtin 'exec' were reached, would create ``sentinel``."""
    code = f"open({str(sentinel)!r}, 'w').close()".encode()
    return f"Function('exec')(Function('bytes')(Tuple({', '.join(f'Integer({b})' for b in code)})))"


def network_with_concrete(expr_text, args=("s",)):
    return json.dumps({"format": "funcnets.network", "version": 1, "name": "crafted",
                       "functions": [{"name": "g", "arity": len(args),
                                      "known": {"args": list(args), "expr": expr_text},
                                      "family": None, "index": None}],
                       "nodes": [{"kind": "input", "name": "x"},
                                 {"kind": "neuron", "name": "g#0", "function": "g",
                                  "inverse": False, "args": ["x"]},
                                 {"kind": "output", "name": "z", "links": ["g#0"]}]})


@pytest.fixture(scope="module")
def fitted_files():
    """Saved fitted networks: a Henon model with a Custom basis, an associative one with a solution."""
    rng = np.random.default_rng(0)
    a, b = rng.random((2, 60))
    custom = fit(henon(), {"a": a, "b": b, "x": 1 - 1.4 * a**2 + 0.3 * b},
                 bases=Custom(["1", "x", "x**2"]), constraints=["g(0)"])
    x, y, w = rng.uniform(0.1, 1.0, (3, 100))
    assoc = fit(fn.models.associative(), {"x": x, "y": y, "w": w, "u": np.sqrt(x**2 + y**2 + w**2)},
                bases=Polynomial(3), constraints={"x_0": 0.5})
    return {"custom": json.loads(custom.to_json()), "associative": json.loads(assoc.to_json())}


# -- network files ------------------------------------------------------------------------------


@pytest.mark.parametrize("payload, name", [
    ("exec", "exec"),
    ("Function('print')(Symbol('s'))", "print"),
    ("Function('__import__')(Symbol('s'))", "__import__"),
    ("Add(Symbol('s'), Function('open')(Symbol('s')))", "open"),
    ("Function('numpy.save')(Symbol('s'))", "numpy.save"),
])
def test_a_concrete_form_calling_a_builtin_is_refused_at_load(payload, name, tmp_path):
    sentinel = tmp_path / "ran"
    text = exec_payload(sentinel) if payload == "exec" else payload
    with pytest.raises(fn.FileFormatError) as info:
        fn.Network.from_json(network_with_concrete(text))
    message = str(info.value)
    assert f"'{name}'" in message and "function 'g'" in message and "'known'.'expr'" in message
    assert not sentinel.exists()


@pytest.mark.parametrize("text, fragment", [
    ("Pow(Integer(7), Pow(Integer(10), Integer(100000000)))", "exponent beyond"),
    ("Pow(Pow(Symbol('s'), Integer(1000)), Integer(1000))", "exponent beyond"),
    ("Pow(Integer(10), Integer(999))", "more than 400 digits"),
    ("Mul(Symbol('s'), Integer(" + "9" * 401 + "))", "more than 400 digits"),
    ("Mul(Symbol('s'), Integer(" + "9" * 5000 + "))", "not srepr text"),
    ("Mul(Symbol('s'), Float('1.5', precision=100000000))", "Float precision"),
    ("Add(" * 1000 + "Symbol('s')" + ")" * 1000, "not srepr text"),
    ("sin(" * 150 + "Symbol('s')" + ")" * 150, None),  # deep but legal: loads
    ("Add(Symbol('s'), Symbol('os'))", "the symbol 'os' is not one of the symbols allowed here (s)"),
    ("Mul(Symbol('s'), gamma(Integer(100000)))", "'gamma' is not a sympy class"),
    ("Function('f')('__import__(\"os\")')", "must be sympy expressions"),
])
def test_numbers_powers_and_nesting_are_bounded(text, fragment):
    with time_limit():
        if fragment is None:
            net = fn.Network.from_json(network_with_concrete(text))
            out = net.evaluate({"x": np.linspace(0, 1, 5)}).outputs["z"]
            assert np.all(np.isfinite(out))
            return
        with pytest.raises(fn.FileFormatError) as info:
            fn.Network.from_json(network_with_concrete(text))
    assert fragment in str(info.value)


def test_a_weight_that_calls_a_function_is_refused(tmp_path):
    data = json.loads(fn.models.additive(2).to_json())
    for node in data["nodes"]:
        if node["kind"] == "neuron" and node.get("operator"):
            node["weights"] = [{"value": exec_payload(tmp_path / "ran")}, {"value": "Integer(1)"}]
    with pytest.raises(fn.FileFormatError, match="weight .* is refused: the functions 'bytes', 'exec'"):
        fn.Network.from_json(json.dumps(data))
    assert not (tmp_path / "ran").exists()


def test_files_written_today_with_every_elementary_function_load():
    a, b = sympy.symbols("a b")
    body = (sympy.pi * sympy.exp(-a) + sympy.E * sympy.Abs(b) + sympy.Piecewise((a, a < 1), (0, True))
            + sympy.Max(a, b) + sympy.sqrt(a**2 + 1) + sympy.atan2(a, b + 2) + sympy.Float(0.125)
            + sympy.floor(a) + sympy.Rational(2, 7) * sympy.log(1 + b**2))
    net = fn.Network("elementary")
    x, y = net.inputs("x", "y")
    g = net.function("g", 2, known=sympy.Lambda((a, b), body))
    net.output("z", net.neuron(g, x, y))
    again = fn.Network.from_json(net.to_json())
    data = {"x": np.linspace(0.1, 2, 9), "y": np.linspace(-1, 1, 9)}
    np.testing.assert_allclose(again.evaluate(data).outputs["z"], net.evaluate(data).outputs["z"],
                               rtol=1e-14)


# -- expressions built in Python -------------------------------------------------------------------


def test_a_concrete_form_built_in_python_cannot_reach_builtins(tmp_path):
    s = sympy.Symbol("s")
    code = f"open({str(tmp_path / 'ran')!r}, 'w').close()".encode()
    payload = sympy.Function("exec")(sympy.Function("bytes")(sympy.Tuple(*code)))
    net = fn.Network("py")
    x = net.input("x")
    net.output("z", net.neuron(net.function("g", 1, known=sympy.Lambda(s, s + payload)), x))
    with pytest.raises(fn.DataError, match="calls the function 'bytes'|calls the function 'exec'"):
        net.evaluate({"x": np.ones(3)})
    assert not (tmp_path / "ran").exists()


def test_print_by_name_is_an_error_not_a_silent_nan(capsys):
    s = sympy.Symbol("s")
    net = fn.Network("py")
    x = net.input("x")
    net.output("z", net.neuron(net.function("g", 1, known=sympy.Lambda(s, sympy.Function("print")(s))), x))
    with pytest.raises(fn.DataError, match="'print'"):
        net.evaluate({"x": np.ones(3)})
    assert capsys.readouterr().out == ""


def test_a_custom_basis_built_in_python_cannot_reach_builtins(tmp_path):
    x = sympy.Symbol("x")
    basis = Custom([sympy.Integer(1), sympy.Function("eval")(x)])
    with pytest.raises(fn.DataError, match="'eval'"):
        basis.design_matrix(np.linspace(0, 1, 4))


def test_callables_the_user_binds_keep_working():
    net = fn.models.additive(2)
    out = net.evaluate({"x_1": np.array([1.0]), "x_2": np.array([2.0])},
                       functions={"f_1": np.square, "f_2": lambda v: 10 * v}).outputs["z"]
    assert float(out[0]) == 21.0


# -- fitted-model files ------------------------------------------------------------------------------


@pytest.mark.parametrize("model, path, field", [
    ("custom", ("spec", "expressions", "x"), "expressions['x']"),
    ("associative", ("spec", "constraints", 0), "constraints[0]"),
    ("associative", ("spec", "solutions", "F"), "solutions['F']"),
])
def test_a_fitted_file_calling_a_builtin_is_refused_at_load(fitted_files, model, path, field, tmp_path):
    data = json.loads(json.dumps(fitted_files[model]))
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = exec_payload(tmp_path / "ran")
    with pytest.raises(fn.FileFormatError) as info:
        FittedNetwork.from_json(json.dumps(data))
    assert field in str(info.value) and "'exec'" in str(info.value)
    assert not (tmp_path / "ran").exists()


def test_a_custom_basis_in_a_fitted_file_calling_a_builtin_is_refused(fitted_files, tmp_path):
    data = json.loads(json.dumps(fitted_files["custom"]))
    data["bases"]["f"]["exprs"][1] = exec_payload(tmp_path / "ran")
    with pytest.raises(fn.FileFormatError, match="custom basis entry 'exprs' is refused: the functions 'bytes', 'exec'"):
        FittedNetwork.from_json(json.dumps(data))
    assert not (tmp_path / "ran").exists()


def test_an_output_expression_with_a_foreign_symbol_is_refused(fitted_files):
    data = json.loads(json.dumps(fitted_files["custom"]))
    data["spec"]["expressions"]["x"] = "Add(Function('f')(Symbol('a')), Symbol('open'))"
    with pytest.raises(fn.FileFormatError, match="the symbol 'open' is not one of the symbols"):
        FittedNetwork.from_json(json.dumps(data))


# -- mutations of saved files (hypothesis) ------------------------------------------------------------

_NAMES = ["Add", "Mul", "Pow", "sin", "exp", "log", "Abs", "Piecewise", "Lambda", "Tuple", "Equality",
          "exec", "eval", "print", "open", "__import__", "getattr", "compile", "gamma", "factorial"]
_FUNCS = ["f", "g", "f^-1", "exec", "print", "open", "os.system", "numpy.save", "builtins.exec"]
_SYMBOLS = ["a", "b", "x", "s", "open", "__builtins__", "os.system('true')"]


def _sentinel_code(path):
    return "Tuple(" + ", ".join(f"Integer({b})" for b in f"open({str(path)!r},'w')".encode()) + ")"


def expression_texts(sentinel):
    leaf = st.one_of(
        st.sampled_from(_SYMBOLS).map(lambda s: f"Symbol({s!r})"),
        st.integers(-10**3, 10**3).map(lambda i: f"Integer({i})"),
        st.integers(0, 10**600).map(lambda i: f"Integer({i})"),
        st.sampled_from(["pi", "E", "oo", "nan", "true", "I"]),
        st.just(_sentinel_code(sentinel)),
        st.just(f"'{sentinel}'"),
        st.floats(allow_nan=False, allow_infinity=False).map(lambda v: f"Float('{v!r}', precision=53)"),
    )

    def extend(children):
        args = st.lists(children, min_size=1, max_size=3).map(", ".join)
        return st.one_of(
            st.tuples(st.sampled_from(_NAMES), args).map(lambda p: f"{p[0]}({p[1]})"),
            st.tuples(st.sampled_from(_FUNCS), args).map(lambda p: f"Function({p[0]!r})({p[1]})"),
            st.tuples(children, st.sampled_from(["__class__", "func", "args"])).map(lambda p: f"{p[0]}.{p[1]}"),
        )

    return st.recursive(leaf, extend, max_leaves=12)


def _use_network(text):
    net = fn.Network.from_json(network_with_concrete(text, args=("s",)))
    net.evaluate({"x": np.linspace(0, 1, 4)})


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_mutated_expression_fields_never_run_code_nor_escape(data, fitted_files, tmp_path):
    sentinel = tmp_path / "sentinel"
    text = data.draw(expression_texts(sentinel))
    target = data.draw(st.sampled_from(["network", "expressions", "constraints", "solutions", "custom"]))
    with time_limit():
        try:
            if target == "network":
                _use_network(text)
            else:
                saved = json.loads(json.dumps(fitted_files["associative" if target in
                                                          ("constraints", "solutions") else "custom"]))
                spec = saved["spec"]
                if target == "expressions":
                    spec["expressions"]["x"] = text
                elif target == "constraints":
                    spec["constraints"][0] = text
                elif target == "solutions":
                    spec["solutions"]["F"] = text
                else:
                    saved["bases"]["f"]["exprs"][0] = text
                fitted = FittedNetwork.from_json(json.dumps(saved))
                inputs = {name: np.linspace(0.2, 0.8, 4) for name in fitted.input_names}
                with np.errstate(all="ignore"):
                    fitted.predict(**inputs)
        except fn.FuncNetError:
            pass
    assert not sentinel.exists()


# -- formulas typed as strings ----------------------------------------------------------------------


def test_a_constraint_string_is_read_without_eval(tmp_path):
    rng = np.random.default_rng(1)
    a, b = rng.random((2, 40))
    data = {"a": a, "b": b, "x": a**2 + b}
    with pytest.raises(fn.ParameterError, match="formulas such as 'g\\(0\\)'") as info:
        fit(henon(), data, bases=Polynomial(2), constraints=[code_string(tmp_path / "ran")])
    assert "\n" not in str(info.value)
    assert not (tmp_path / "ran").exists()
    fitted = fit(henon(), data, bases=Polynomial(2), constraints=["g(0) == 0"])
    assert abs(float(fitted.function("g")(np.array([0.0]))[0])) < 1e-9


def test_a_custom_basis_string_is_read_without_eval(tmp_path):
    with pytest.raises(fn.ParameterError, match="must hold sympy expressions"):
        Custom(["1", code_string(tmp_path / "ran")])
    assert not (tmp_path / "ran").exists()
    basis = Custom(["1", "x^2", "sqrt(x)*log(x)"])
    np.testing.assert_allclose(basis.design_matrix(np.array([4.0]))[0], [1, 16, 2 * np.log(4)], rtol=1e-14)


def code_string(marker):
    return f"__import__('pathlib').Path({str(marker)!r}).touch()"
