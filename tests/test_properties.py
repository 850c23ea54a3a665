"""Property-based tests (hypothesis) of the builder, the JSON loader and the readers.

Two kinds of property:

* random *valid* inputs round-trip exactly: a network built with random
  builder calls comes back from ``to_json`` / ``from_json`` equal, with equal
  equations and bit-for-bit equal evaluation; random finite points written to
  a file are read back exactly;
* random *invalid* inputs (builder calls with bad arguments, garbage or
  mutated JSON, garbage point files) raise only ``FuncNetError`` subclasses,
  never a raw numpy / KeyError / TypeError; and where such an input is
  accepted, what comes back is usable: it round-trips through JSON, has the
  expected shape, and its values are finite where the inputs are moderate.

Examples are bounded (``max_examples`` small, no deadline) so the file runs in
well under a minute; set FUNCNETS_HYPOTHESIS_EXAMPLES to search longer.
"""

import json
import os
import string
import warnings

import numpy as np
import pytest
import sympy
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

import funcnets as fn
from funcnets.files import read_points

#: Raise FUNCNETS_HYPOTHESIS_EXAMPLES (e.g. to 2000) to hunt for bugs locally.
SETTINGS = settings(
    max_examples=int(os.environ.get("FUNCNETS_HYPOTHESIS_EXAMPLES", "40")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

T, U = sympy.symbols("t u")
CONCRETE = [
    (1, sympy.Lambda(T, T**2 + 1)),
    (1, sympy.Lambda(T, sympy.sin(T))),
    (2, sympy.Lambda((T, U), T * U + 1)),
    (2, sympy.Lambda((T, U), T - 2 * U)),
]


# ----------------------------------------------------------- valid networks


def callable_for(name, arity):
    """A deterministic vectorized function, different for each name."""
    k = 1 + sum(map(ord, name)) % 7

    def f(*args):
        assert len(args) == arity
        return np.tanh(sum((i + k) * np.asarray(a) for i, a in enumerate(args)) / 10)

    return f


@st.composite
def valid_networks(draw):
    """A random valid network built with the public builder, with the callables it needs."""
    net = fn.Network(draw(st.sampled_from(["n", "random", "net_1"])))
    n_inputs = draw(st.integers(1, 3))
    available = list(net.inputs(*[f"x{i}" for i in range(n_inputs)])) if n_inputs > 1 else [
        net.input("x0")
    ]
    functions = []
    for i in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["unknown", "given", "concrete", "family"]))
        if kind == "concrete":
            arity, known = draw(st.sampled_from(CONCRETE))
            functions.append(net.function(f"c{i}", arity=arity, known=known))
        elif kind == "family":
            functions += net.functions(f"g{i}", draw(st.integers(1, 3)), known=True)
        else:
            functions.append(
                net.function(f"f{i}", arity=draw(st.integers(1, 3)),
                             known=True if kind == "given" else None)
            )
    constant = iter(range(1000))
    for _ in range(draw(st.integers(1, 6))):
        choice = draw(st.sampled_from(["function", "inverse", "sum", "product", "unit"]))
        if choice in ("function", "inverse"):
            func = draw(st.sampled_from(functions))
            if choice == "inverse" and func.arity == 1:
                func = func.inverse
            args = [draw(st.sampled_from(available)) for _ in range(func.arity)]
            available.append(net.neuron(func, *args))
        elif choice in ("sum", "product"):
            args = draw(st.lists(st.sampled_from(available), min_size=1, max_size=3))
            if choice == "product":
                available.append(net.neuron(fn.PRODUCT, *args))
                continue
            weights = None
            if draw(st.booleans()):
                weights = [
                    draw(st.one_of(st.just(f"c_{next(constant)}"), st.integers(-3, 3),
                                   st.sampled_from([0.5, sympy.Rational(1, 3)])))
                    for _ in args
                ]
            available.append(net.neuron(fn.SUM, *args, weights=weights))
        else:
            sources = draw(st.lists(st.sampled_from(available), min_size=1, max_size=2,
                                    unique_by=lambda u: u.name))
            available.append(net.unit(f"m{len(available)}", *sources))
    for k in range(draw(st.integers(1, 2))):
        sources = draw(st.lists(st.sampled_from(available), min_size=1, max_size=3,
                                unique_by=lambda u: u.name))
        net.output(f"z{k}", *sources)
    table = {}
    for func in net.neural_functions.values():
        if not func.is_concrete:
            table[func.name] = callable_for(func.name, func.arity)
        if func.arity == 1:
            table[func.inverse.name] = callable_for(func.inverse.name, 1)
    return net, table


@SETTINGS
@given(valid_networks(), st.integers(0, 2**32 - 1))
def test_random_networks_round_trip_through_json_exactly(built, seed):
    net, table = built
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fn.UnusedInputWarning)
        text = net.to_json()
        back = fn.Network.from_json(text)
        assert back == net
        assert back.to_json() == text
        assert back.equations() == net.equations()
        assert back.expressions() == net.expressions()
        assert back.constants == net.constants
        rng = np.random.default_rng(seed)
        data = {name: rng.uniform(-1, 1, 17) for name in net.input_names}
        constants = {c: rng.uniform(-2, 2) for c in net.constants}
        before = net.evaluate(data, functions=table, constants=constants)
        after = back.evaluate(data, functions=table, constants=constants)
    assert before.outputs.keys() == after.outputs.keys()
    for name in before.outputs:
        np.testing.assert_array_equal(before.outputs[name], after.outputs[name])
    assert before.disagreement == after.disagreement


@SETTINGS
@given(valid_networks())
def test_copy_is_equal_and_independent(built):
    net, _ = built
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fn.UnusedInputWarning)
        copy = net.copy(name="other")
        assert copy.name == "other"
        assert copy.equations() == net.equations()
        copy.input("extra_input")
        assert "extra_input" not in net.input_names


# ------------------------------------------------------ invalid builder calls

NAMES = st.one_of(
    st.sampled_from(["x0", "x1", "f0", "z0", "m", "a b", "", "a#1", "f^-1", "(", "x0,", "F"]),
    st.text(string.ascii_letters + " #,()[]^-_", max_size=4),
    st.integers(-3, 40), st.none(), st.floats(allow_nan=True),
)  # small ints: net.functions("f", 10**9) is valid and would build 10**9 functions
ANYTHING = st.one_of(
    NAMES, st.booleans(), st.lists(st.integers(), max_size=2),
    st.just(sympy.Symbol("x0")), st.just(sympy.Symbol("q") + 1), st.just(object()),
)


#: How many positional arguments each builder method takes (min, max): the
#: calls are wrong in their values, not in their Python signature.
SIGNATURES = {
    "input": (1, 1), "inputs": (0, 3), "function": (1, 1), "functions": (2, 2),
    "neuron": (1, 4), "unit": (1, 3), "output": (1, 3), "connect": (2, 2),
    "expression": (1, 1), "kind": (1, 1), "validate": (0, 0), "equations": (0, 0),
    "evaluate": (0, 1), "inverse": (0, 0),
}


@st.composite
def builder_calls(draw):
    """A list of (method, args, kwargs) with arguments that are often wrong."""
    calls = []
    argument = st.one_of(NAMES, st.just("@unit"), st.just("@foreign"), st.just("@function"),
                         ANYTHING)
    for _ in range(draw(st.integers(1, 12))):
        method = draw(st.sampled_from(sorted(SIGNATURES)))
        low, high = SIGNATURES[method]
        args = draw(st.lists(argument, min_size=low, max_size=high))
        if method == "functions" and not isinstance(args[0], str):
            args[0] = draw(st.text(max_size=3))  # known: see "builder: family named by an int"
        kwargs = {}
        if method == "function" and draw(st.booleans()):
            kwargs["arity"] = draw(st.one_of(st.integers(-1, 3), ANYTHING))
        if method == "function" and draw(st.booleans()):
            kwargs["known"] = draw(st.one_of(st.just(True), st.sampled_from([c for _, c in CONCRETE]),
                                             ANYTHING))
        if method == "neuron" and draw(st.booleans()):
            kwargs["weights"] = draw(st.one_of(st.lists(ANYTHING, max_size=3), ANYTHING))
        if method == "neuron" and draw(st.booleans()):
            kwargs["name"] = draw(NAMES)
        calls.append((method, args, kwargs))
    return calls


def _resolve(arg, net, foreign, made):
    if arg == "@unit":
        return made["units"][-1] if made["units"] else "x0"
    if arg == "@foreign":
        return foreign
    if arg == "@function":
        return made["functions"][-1] if made["functions"] else fn.SUM
    return arg


@SETTINGS
@given(builder_calls())
@example([("output", ["x1", "x0"], {}), ("evaluate", ["x0"], {})])
@example([("output", ["x1", "x0"], {}), ("evaluate", ["@unit"], {})])
def test_invalid_builder_calls_raise_only_funcnet_errors(calls):
    net = fn.Network("n")
    other = fn.Network("other")
    foreign = other.input("y")
    made = {"units": [net.input("x0")], "functions": [net.function("f0")]}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fn.UnusedInputWarning)
        for method, args, kwargs in calls:
            args = [_resolve(a, net, foreign, made) for a in args]
            try:
                if method == "neuron":
                    result = net.neuron(args[0], *args[1:], **kwargs)
                elif method == "inverse":
                    result = made["functions"][-1].inverse
                elif method == "evaluate":
                    result = net.evaluate({"x0": np.arange(3.0)}, *args[:1])
                else:
                    result = getattr(net, method)(*args, **kwargs)
            except fn.FuncNetError:
                continue
            for item in result if isinstance(result, list) else [result]:
                if isinstance(item, fn.Unit):
                    made["units"].append(item)
                elif isinstance(item, fn.NeuralFunction):
                    made["functions"].append(item)
    # Whatever was accepted still makes a network that round-trips.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fn.UnusedInputWarning)
        assert fn.Network.from_json(net.to_json()) == net


# ------------------------------------------------------------ garbage JSON

JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=5)),
    lambda children: st.one_of(st.lists(children, max_size=3),
                               st.dictionaries(st.text(max_size=6), children, max_size=3)),
    max_leaves=8,
)


def loads_or_funcnet_error(text):
    """Read ``text`` as a network; return the network or None on a FuncNetError."""
    try:
        return fn.Network.from_json(text)
    except fn.FuncNetError:
        return None


@SETTINGS
@given(st.one_of(st.text(max_size=60), st.binary(max_size=60), JSON_VALUES.map(json.dumps)))
@example(fn.models.separable(1, 1).to_json())  # (so that the round-trip check runs every time)
def test_garbage_json_raises_only_funcnet_errors(text):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fn.UnusedInputWarning)
        net = loads_or_funcnet_error(text)
        event("accepted" if net is not None else "refused")
        if net is not None:  # text that describes a network must round-trip
            assert fn.Network.from_json(net.to_json()) == net


def _paths(value, prefix=()):
    """Every path into a nested JSON value."""
    yield prefix
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _paths(item, prefix + (key,))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from _paths(item, prefix + (index,))


@st.composite
def mutated_json(draw, base, untouched=()):
    """The JSON text of ``base`` after 1-3 random edits (a field replaced or deleted), maybe cut.

    Fields whose path starts with one of ``untouched`` (tuples of keys) are not edited.
    """
    data = json.loads(json.dumps(base))
    paths = [p for p in _paths(base) if p and not any(p[:len(u)] == u for u in untouched)]
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(paths))
        parent = data
        try:
            for key in path[:-1]:
                parent = parent[key]
            action = draw(st.sampled_from(["replace", "delete"]))
            if action == "delete" and isinstance(parent, dict):
                parent.pop(path[-1], None)
            elif action == "delete" and isinstance(parent, list) and path[-1] < len(parent):
                del parent[path[-1]]
            else:
                parent[path[-1]] = draw(JSON_VALUES)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier edit removed this path
    text = json.dumps(data)
    if draw(st.booleans()):
        text = text[: draw(st.integers(0, len(text)))]
    return text


def mutated_network_json():
    return mutated_json(json.loads(fn.models.separable(1, 1).to_json()))


@SETTINGS
@given(mutated_network_json())
def test_edited_or_truncated_network_json_raises_only_funcnet_errors(text):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fn.UnusedInputWarning)
        net = loads_or_funcnet_error(text)
        if net is not None:  # an edit that still describes a network must round-trip
            assert fn.Network.from_json(net.to_json()) == net


# ------------------------------------------------------------- point files

CSV_ALPHABET = "0123456789.-+eE,; \t\n#xyzna\"'\r"


@SETTINGS
@given(
    st.one_of(st.text(alphabet=CSV_ALPHABET, max_size=80), st.binary(max_size=80)),
    st.sampled_from([".csv", ".txt", ".xyz", ".npy"]),
)
def test_garbage_point_files_give_points_or_funcnet_errors(tmp_path_factory, content, extension):
    path = tmp_path_factory.mktemp("p") / f"points{extension}"
    path.write_bytes(content.encode("utf-8") if isinstance(content, str) else content)
    try:
        points = read_points(path)
    except (fn.FileFormatError, fn.DataError) as err:
        assert "\n" not in str(err)
        return
    assert points.ndim == 2 and points.shape[0] >= 1 and points.shape[1] >= 1
    assert points.dtype == np.float64 and np.isfinite(points).all()


FINITE = st.floats(allow_nan=False, allow_infinity=False, width=64)


@SETTINGS
@given(
    st.integers(1, 8).flatmap(lambda d: st.lists(st.lists(FINITE, min_size=d, max_size=d),
                                                  min_size=1, max_size=10)),
    st.sampled_from([",", ";", " ", "\t", " , "]),
    st.sampled_from([".csv", ".txt", ".xyz", ".npy"]),
    st.booleans(),
)
def test_finite_points_round_trip_exactly(tmp_path_factory, rows, separator, extension, header):
    points = np.array(rows, dtype=np.float64)
    path = tmp_path_factory.mktemp("p") / f"points{extension}"
    if extension == ".npy":
        np.save(path, points)
    else:
        if extension == ".xyz":
            separator = " "
            lines = [str(len(points)), "a title"] if header else []
        else:
            lines = [separator.join(f"c{i}" for i in range(points.shape[1]))] if header else []
        lines += [separator.join(repr(float(v)) for v in row) for row in points]
        path.write_text("\n".join(lines) + "\n")
    np.testing.assert_array_equal(read_points(path), points)
    assert read_points(path).shape == points.shape


# ------------------------------------------------------------------ fn.fit


def henon_network():
    net = fn.Network("henon")
    a, b = net.inputs("a", "b")
    f, g = net.function("f"), net.function("g")
    net.output("x", net.neuron(fn.SUM, net.neuron(f, a), net.neuron(g, b)))
    return net


NUMERIC_ENTRIES = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), max_size=12),
    st.lists(st.floats(-1, 1), min_size=0, max_size=12).map(np.asarray),
    st.integers(0, 3).flatmap(lambda r: st.lists(st.integers(0, 4), min_size=r, max_size=r)).map(
        lambda shape: np.random.default_rng(len(shape)).uniform(-1, 1, shape)),
    st.floats(-1, 1), st.integers(-2, 2), st.booleans(),
)


@st.composite
def bad_fit_data(draw):
    """Numeric fit data that are often wrong: NaN, inf, shapes, missing or extra entries."""
    n = draw(st.integers(0, 12))
    rng = np.random.default_rng(draw(st.integers(0, 2**16)))
    data = {"a": rng.uniform(-1, 1, n), "b": rng.uniform(-1, 1, n)}
    data["x"] = data["a"] ** 2 + data["b"]
    for _ in range(draw(st.integers(0, 3))):
        key = draw(st.sampled_from(["a", "b", "x", "extra"]))
        if draw(st.booleans()):
            data[key] = draw(NUMERIC_ENTRIES)
        else:
            data.pop(key, None)
    return data


@SETTINGS
@given(bad_fit_data(), st.sampled_from(["lstsq", "minimax", "l1"]), st.integers(0, 4))
@example({"a": [0.0] * 11 + [1e200], "b": np.linspace(-1, 1, 12), "x": np.zeros(12)}, "lstsq", 2)
@example({"a": np.float64(0.27), "b": np.zeros(12), "x": np.zeros(12)}, "lstsq", 1)
def test_bad_numeric_fit_data_raise_only_funcnet_errors(data, method, degree):
    from funcnets.bases import Polynomial

    try:
        fitted = fn.fit(henon_network(), data, bases=Polynomial(degree), constraints=["g(0)"],
                        method=method)
    except fn.FuncNetError as err:
        assert "\n" not in str(err)
        return
    prediction = fitted.predict(a=np.asarray(data["a"]), b=np.asarray(data["b"]))
    assert np.all(np.isfinite(prediction))


@SETTINGS
@given(st.integers(0, 4), st.integers(0, 3), st.integers(0, 2**32 - 1))
def test_fitted_networks_round_trip_through_json_exactly(degree_f, degree_g, seed):
    from funcnets.bases import Polynomial

    rng = np.random.default_rng(seed)
    a, b = rng.uniform(-1, 1, (2, 40))
    data = {"a": a, "b": b, "x": np.sin(2 * a) + b**3 + rng.normal(0, 0.01, 40)}
    fitted = fn.fit(henon_network(), data, bases={"f": Polynomial(degree_f), "g": Polynomial(degree_g)},
                    constraints=["g(0)"])
    back = fn.FittedNetwork.from_json(fitted.to_json())
    at, bt = rng.uniform(-1, 1, (2, 25))
    np.testing.assert_array_equal(back.predict(a=at, b=bt), fitted.predict(a=at, b=bt))
    for name in ("f", "g"):
        np.testing.assert_array_equal(back.coefficients(name), fitted.coefficients(name))


# ------------------------------------------------------------------ surfaces


@SETTINGS
@given(st.integers(1, 3), st.integers(1, 3), st.integers(0, 3), st.integers(0, 2), st.integers(1, 3),
       st.integers(0, 2**32 - 1))
def test_surfaces_round_trip_through_json_exactly(p, q, extra_m, extra_n, dim, seed):
    from funcnets.surface import BSplineSurface
    from funcnets.surface.knots import uniform_knots

    M, N = p + 1 + extra_m, q + 1 + extra_n
    rng = np.random.default_rng(seed)
    surface = BSplineSurface(rng.normal(size=(M, N, dim)) * 10.0 ** rng.integers(-5, 5),
                             (uniform_knots(M, p), uniform_knots(N, q)), (p, q))
    back = BSplineSurface.from_json(surface.to_json())
    np.testing.assert_array_equal(back.control_points, surface.control_points)
    s, t = rng.uniform(0, 1, (2, 30))
    np.testing.assert_array_equal(back(s, t), surface(s, t))


def _surface_base():
    from funcnets.surface import BSplineSurface
    from funcnets.surface.knots import uniform_knots

    P = np.arange(4 * 5 * 3, dtype=float).reshape(4, 5, 3)
    return json.loads(BSplineSurface(P, (uniform_knots(4, 2), uniform_knots(5, 3)), (2, 3)).to_json())


_SURFACE_BASE = _surface_base()


@SETTINGS
@given(st.one_of(st.text(max_size=40), JSON_VALUES.map(json.dumps)))
@example(json.dumps(_SURFACE_BASE))  # (so that the checks of an accepted surface run every time)
def test_garbage_surface_json_raises_only_funcnet_errors(text):
    from funcnets.surface import BSplineSurface

    if not text.lstrip().startswith("{"):
        text = "{" + text  # keep from_json from taking the text for a file name
    try:
        surface = BSplineSurface.from_json(text)
    except fn.FileFormatError:
        return
    assert_usable_surface(surface)


def assert_usable_surface(surface, size=None):
    """A surface that was accepted evaluates to finite points and round-trips through JSON."""
    from funcnets.surface import BSplineSurface

    event("accepted")
    u = np.linspace(0, 1, 4)
    values = surface(u, u)
    assert values.shape == (4, surface.control_points.shape[-1])
    assert np.all(np.isfinite(values))
    assert BSplineSurface.from_json(surface.to_json()) == surface
    if size is not None:
        assert surface.size == ((size, size) if isinstance(size, int) else tuple(size))


PARITY_ALPHABET = "0123456789.-+eE,; \t\n\r#xnaif_\"'\x0b\x0c\xa0\u2028"


@SETTINGS
@given(st.text(alphabet=PARITY_ALPHABET, max_size=60), st.sampled_from([".csv", ".xyz"]))
def test_fast_point_reader_agrees_with_the_careful_one(tmp_path_factory, text, extension):
    """read_points' numpy fast path returns exactly what the line-by-line reader would."""
    import funcnets.surface.pointfiles as files

    path = tmp_path_factory.mktemp("p") / f"points{extension}"
    path.write_text(text, encoding="utf-8", newline="")

    def outcome():
        try:
            return read_points(path)
        except (fn.FileFormatError, fn.DataError) as err:
            return f"{type(err).__name__}: {err}"

    fast = outcome()
    original = files._fast_array
    files._fast_array = lambda lines, separators: None
    try:
        careful = outcome()
    finally:
        files._fast_array = original
    assert type(fast) is type(careful), (fast, careful)
    if isinstance(careful, str):
        assert fast == careful
    else:
        np.testing.assert_array_equal(fast, careful)
        assert fast.shape == careful.shape


def _fitted_base():
    from funcnets.bases import Polynomial

    a, b = np.random.default_rng(0).uniform(-1, 1, (2, 30))
    fitted = fn.fit(henon_network(), {"a": a, "b": b, "x": a**2 + b}, bases=Polynomial(2),
                    constraints=["g(0)"])
    return json.loads(fitted.to_json())


_FITTED_BASE = _fitted_base()


# The failures hypothesis found are pinned with @example, so they stay covered on every run.
@SETTINGS
@given(mutated_json(_FITTED_BASE))
@example(json.dumps({**_FITTED_BASE, "bases": None}))
@example(json.dumps(_FITTED_BASE))  # unedited: the checks of an accepted file run every time
def test_edited_fitted_network_json_raises_only_funcnet_errors(text):
    a, b = np.linspace(-0.5, 0.5, 3), np.zeros(3)
    try:
        fitted = fn.FittedNetwork.from_json(text)
        prediction = fitted.predict(a=a, b=b)
    except fn.FuncNetError:
        event("refused")
        return
    event("accepted")
    # (the edits may put NaN or inf into the coefficients: JSON text allows them)
    assert np.shape(prediction) == (3,)
    back = fn.FittedNetwork.from_json(fitted.to_json())
    np.testing.assert_array_equal(back.predict(a=a, b=b), prediction)


def test_fitted_json_with_a_non_numeric_gauge_is_refused():
    text = json.dumps({**_FITTED_BASE, "spec": {**_FITTED_BASE["spec"], "gauge": {"a": [1]}}})
    with pytest.raises(fn.FileFormatError, match=r"field 'spec.gauge.a' must be a finite number \(or null\)"):
        fn.FittedNetwork.from_json(text)


COEFFICIENTS = st.tuples(st.floats(-10, 10), st.integers(-20, 3)).map(lambda m_e: m_e[0] * 10.0 ** m_e[1])


@SETTINGS
@given(st.lists(COEFFICIENTS, min_size=6, max_size=6))
@example([1.0, -2.5e-16, 3.0, 0.0, 1e-12, 1.0])  # at the tolerance: 1e-12 * max is dropped
def test_fitted_functions_leave_out_only_negligible_terms(values):
    from funcnets.learn.fitted import NEGLIGIBLE_COEFFICIENT

    fitted = fn.FittedNetwork.from_json(
        json.dumps({**_FITTED_BASE, "coefficients": [[v] for v in values]}))
    x = sympy.Symbol("x")
    grid = np.linspace(-1, 1, 9)
    for name in ("f", "g"):
        coef = fitted.coefficients(name)  # for the basis 1, x, x**2
        expr = fitted.functions[name]
        largest = np.max(np.abs(coef))
        kept = {k for k, c in enumerate(coef) if abs(c) > NEGLIGIBLE_COEFFICIENT * largest}
        terms = sympy.Poly(expr, x).as_dict() if expr != 0 else {}
        assert {k for (k,) in terms} == kept
        for (k,), c in terms.items():
            assert float(c) == coef[k]  # the kept coefficients are the fitted ones, unrounded
        value = sympy.lambdify(x, expr, "numpy")(grid) * np.ones_like(grid)
        np.testing.assert_allclose(value, fitted.function(name)(grid), rtol=0,
                                   atol=3 * NEGLIGIBLE_COEFFICIENT * largest + 1e-300)


@SETTINGS
@given(st.data())
def test_edited_surface_json_raises_only_funcnet_errors(data):
    from funcnets.surface import BSplineSurface

    text = data.draw(mutated_json(_SURFACE_BASE))
    if not text.lstrip().startswith("{"):
        text = "{" + text
    try:
        surface = BSplineSurface.from_json(text)
    except fn.FileFormatError:
        return
    assert_usable_surface(surface)



#: Valid inputs, pinned as examples below so that the checks of an accepted call run every time.
_GOOD_X = np.random.default_rng(1).uniform(-1, 1, (20, 2))
_S, _T = np.meshgrid(np.linspace(0, 1, 8), np.linspace(0, 1, 8))
_GOOD_POINTS = np.column_stack([_S.ravel(), _T.ravel(), np.sin(_S + _T).ravel()])
RAGGED_OR_NOT = st.one_of(
    NUMERIC_ENTRIES, st.lists(st.lists(st.floats(-1, 1), max_size=3), max_size=6))


@SETTINGS
@given(RAGGED_OR_NOT, RAGGED_OR_NOT, RAGGED_OR_NOT)
@example([[0.0], []], [1.0, 2.0], [[0.0, 0.0]])
@example(_GOOD_X, _GOOD_X[:, 0] ** 2 + _GOOD_X[:, 1], _GOOD_X[:5])
@example(_GOOD_X, (_GOOD_X[:, 0] + _GOOD_X[:, 1])[:, None], _GOOD_X[:3])  # a 2-D y
def test_estimator_bad_arrays_raise_only_funcnet_errors(X, y, X_new):
    from funcnets.bases import Polynomial

    model = fn.FunctionalNetworkRegressor(henon_network(), bases=Polynomial(2), constraints=["g(0)"])
    try:
        model.fit(X, y)
        prediction = model.predict(X_new)
    except fn.FuncNetError:
        event("refused")
        return
    event("accepted")
    X_new = np.asarray(X_new, dtype=float)
    assert prediction.shape == X_new.shape[:1] + np.shape(y)[1:]
    for name in ("f", "g"):
        assert np.all(np.isfinite(model.fitted_.coefficients(name)))
    if np.all(np.abs(X_new) <= 1):  # a quadratic of moderate inputs with finite coefficients
        assert np.all(np.isfinite(prediction))


@SETTINGS
@given(RAGGED_OR_NOT, RAGGED_OR_NOT, RAGGED_OR_NOT,
       st.sampled_from([None, (4, 4), 3, (2, 5)]), st.sampled_from([None, "plane", "chord"]))
@example(np.zeros((3, 3)), [[], [0.5, 0.2]], [0.1, 0.2, 0.3], 3, None)
@example(_GOOD_POINTS, None, None, (4, 4), "plane")
@example(_GOOD_POINTS, _GOOD_POINTS[:, 0], _GOOD_POINTS[:, 1], (4, 4), None)
def test_fit_surface_bad_arrays_raise_only_funcnet_errors(points, s, t, size, method):
    from funcnets.surface import fit_surface

    try:
        surface = fit_surface(points, params=method if method else (s, t), size=size)
    except fn.FuncNetError:
        return
    assert_usable_surface(surface, size)


# ---------------------------------------------------------------------- CLI

MODEL_SPECS = st.one_of(
    st.sampled_from(["associative", "additive:2", "separable:1,1", "tensor_product_surface:1,1",
                     "tensor_prodct_surface:1,1", "additive:x", "additive:-1", "additive",
                     "additive:1,2,3", "separable:1", ":", "", "net.json", "bad.json",
                     "points.csv", "missing.json"]),
    st.text(alphabet="abc:,-1.json", max_size=8),
)
OPTION_VALUES = st.sampled_from(["4x4", "3x5", "4", "0x0", "x", "4:5", "5:3", "-1", "0", "2", "3",
                                 "out.json", "out.png", "out.bmpx", "no/such/out.json",
                                 "points.csv", "bad.csv", "empty.csv"])


@st.composite
def command_lines(draw):
    command = draw(st.sampled_from(["equations", "simplify", "fit-surface"]))
    first = draw(OPTION_VALUES if command == "fit-surface" else MODEL_SPECS)
    options = {"equations": ["--latex"], "simplify": ["-o", "--latex", "--verify"],
               "fit-surface": ["--size", "--select", "--degree", "--cv", "-o"]}[command]
    if command == "fit-surface" and draw(st.booleans()):
        first = "points.csv"  # mostly a good file, so that the options get exercised
    argv = [command, first]
    chosen = draw(st.lists(st.sampled_from(options), max_size=3, unique=True))
    if command == "fit-surface" and draw(st.booleans()):
        chosen = [draw(st.sampled_from(["--size", "--select"]))] + [
            o for o in chosen if o not in ("--size", "--select")]
    for option in chosen:
        argv.append(option)
        if option not in ("--latex", "--verify"):
            argv.append(draw(OPTION_VALUES))
    return argv


@pytest.fixture(scope="module")
def cli_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli")
    s, t = np.meshgrid(np.linspace(0, 1, 6), np.linspace(0, 1, 6))
    np.savetxt(folder / "points.csv", np.column_stack([s.ravel(), t.ravel(), (s * t).ravel()]),
               delimiter=",")
    (folder / "bad.csv").write_text("0,0,1\n1,2\n")
    (folder / "empty.csv").write_text("")
    (folder / "net.json").write_text(fn.models.associative().to_json())
    (folder / "bad.json").write_text(fn.models.associative().to_json()[:50])
    return folder


@settings(SETTINGS, max_examples=max(20, SETTINGS.max_examples // 5))  # each runs a command
@given(command_lines())
def test_random_command_lines_end_with_a_status_never_a_traceback(cli_folder, argv):
    import contextlib
    import io

    from funcnets.cli import main

    cwd = os.getcwd()
    err, out = io.StringIO(), io.StringIO()
    os.chdir(cli_folder)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                status = main(argv)
            except SystemExit as stop:  # argparse's usage errors
                status = stop.code
    finally:
        os.chdir(cwd)
    event(f"{argv[0]} -> status {status}")
    assert isinstance(status, int)
    assert "Traceback" not in err.getvalue()
    if status != 0:
        assert err.getvalue().strip(), "a failing command must say why"
