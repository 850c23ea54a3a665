"""The general Step 4: linear models that no uniqueness theorem covers fit, their gauge found from
the null space of the normal equations (funcnets.learn.form.step4).

Oracles: the true functions (held-out errors), numpy's rank of the assembled design (the number
of free directions), and the fitted network's own predictions (everything it hands out).
"""

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets import bases
from funcnets.learn.form import step4
from funcnets.learn.form.linear_form import LinearForm


def _ffg():
    net = fn.Network("f twice")
    x, y, w = net.inputs("x", "y", "w")
    f, g = net.function("f"), net.function("g")
    net.output("z", net.neuron(fn.SUM, net.neuron(f, x), net.neuron(f, y), net.neuron(g, w)))
    return net, lambda x, y, w: x**2 + y**2 + 1.0 + w**3 - w, ("x", "y", "w"), bases.Polynomial(3)


def _fgh():
    net = fn.Network("computed argument")
    x, y = net.inputs("x", "y")
    f, g, h = net.function("f"), net.function("g"), net.function("h")
    net.output("z", net.neuron(fn.SUM, net.neuron(f, x), net.neuron(g, y), net.neuron(h, net.neuron(fn.SUM, x, y))))
    return net, lambda x, y: x**3 + 2 * y - y**2 + (x + y) ** 3 / 4, ("x", "y"), bases.Polynomial(3)


def _known_terms():
    net = fn.Network("additive with known terms")
    x, y = net.inputs("x", "y")
    f, g = net.function("f"), net.function("g")
    net.output("z", net.neuron(fn.SUM, net.neuron(f, x), net.neuron(g, y), x, y, weights=[1, 1, "c", 3]))
    return net, lambda x, y: x**2 - 0.5 * x + y**3 + 1.0 + 3 * y, ("x", "y"), bases.Polynomial(3)


def _inverse_of_sum():
    net = fn.Network("inverse of a sum")
    x, y = net.inputs("x", "y")
    f, g, k = net.function("f"), net.function("g"), net.function("k")
    net.output("u", net.neuron(k.inverse, net.neuron(fn.SUM, net.neuron(f, x), net.neuron(g, y))))
    return net, lambda x, y: np.cbrt(x**2 + y + 1.0), ("x", "y"), {
        "f": bases.Polynomial(2), "g": bases.Polynomial(1), "k": bases.Polynomial(3)}


#: model -> the dimension of the null space its constraints must fill (levels, the linear gauge of
#: h(x + y), the known term's constant; the inverse's levels and its scale)
CASES = {_ffg: 1, _fgh: 3, _known_terms: 2, _inverse_of_sum: 3}


def _data(truth, names, n, seed, noise=0.0, low=0.5, high=1.5):
    rng = np.random.default_rng(seed)
    inputs = dict(zip(names, rng.uniform(low, high, (len(names), n))))
    out = truth(*inputs.values())
    return inputs, out + noise * rng.standard_normal(n)


def _fit(model, noise=0.0, constraints=None, seed=0):
    net, truth, names, basis = model()
    inputs, out = _data(truth, names, 300, seed, noise)
    fitted = fn.fit(net, {**inputs, net.output_names[0]: out}, bases=basis, constraints=constraints)
    return fitted, truth, names


def _held_out(fitted, truth, names):
    inputs, _ = _data(truth, names, 200, 99, low=0.6, high=1.4)
    return np.max(np.abs(fitted.predict(**inputs) - truth(*inputs.values())))


@pytest.mark.parametrize("model", list(CASES), ids=lambda m: m.__name__)
def test_a_model_no_theorem_covers_fits_exact_data(model):
    assert not fn.simplify(model()[0]).constraints  # no uniqueness theorem matches
    fitted, truth, names = _fit(model)
    assert _held_out(fitted, truth, names) < 1e-8


@pytest.mark.parametrize("model", list(CASES), ids=lambda m: m.__name__)
def test_noisy_data_fit_within_the_noise(model):
    fitted, truth, names = _fit(model, noise=1e-3, seed=3)
    assert _held_out(fitted, truth, names) < 5e-3


@pytest.mark.parametrize("model", list(CASES), ids=lambda m: m.__name__)
def test_the_constraints_added_are_as_many_as_the_free_directions(model):
    fitted, _, _ = _fit(model)
    added = fitted._form.general_constraints
    assert len(added) == CASES[model]
    if fitted._form.outputs[0].outer is None:  # explicit: numpy's rank of the assembled design
        form = LinearForm(fitted.spec)
        net, truth, names, basis = model()
        inputs, out = _data(truth, names, 300, 0)
        data = {**inputs, net.output_names[0]: out}
        form.attach_bases(basis, data)
        A, _ = form.assemble(data)
        assert A.shape[1] - np.linalg.matrix_rank(A) == len(added)
    points = [s for rel in added for s in rel.free_symbols]
    assert {str(s) for s in points} <= set(fitted.diagnostics["gauge"])
    assert not fitted.diagnostics.get("dropped_constraints")
    text = fitted.summary()
    assert "Step 4" in text and str(added[0].lhs) in text
    assert fitted.diagnostics["step4"] == [f"{rel.lhs} = {rel.rhs}" for rel in added]
    # a saved fit keeps them: its summary says which constraints fixed the gauge
    again = type(fitted).from_json(fitted.to_json())
    assert again.diagnostics["step4"] == fitted.diagnostics["step4"]
    assert [line for line in again.summary().splitlines() if "Step 4" in line] == \
        [line for line in text.splitlines() if "Step 4" in line]


@pytest.mark.parametrize("model", list(CASES), ids=lambda m: m.__name__)
def test_the_added_constraints_hold_and_change_no_prediction(model):
    fitted, truth, names = _fit(model)
    for rel in fitted._form.general_constraints:
        values = {sympy.Symbol(k): v for k, v in fitted.diagnostics["gauge"].items()}
        expr = (rel.lhs - rel.rhs).xreplace(values)
        total = 0.0
        for term in sympy.Add.make_args(expr):
            coeff, app = term.as_coeff_Mul()
            if isinstance(app, sympy.core.function.AppliedUndef):
                total += float(coeff) * float(fitted.function(app.func.__name__)(np.array([float(app.args[0])]))[0])
            else:
                total += float(term.xreplace({sympy.Symbol(c): fitted.coefficients(c) for c in fitted.spec.constants}))
        assert abs(total) < 1e-9


def test_a_users_constraints_replace_the_general_ones():
    fitted, truth, names = _fit(_fgh, constraints=["g(1)", "h(2)", "h(2.5) - 1"])
    assert fitted._form.general_constraints == ()
    assert abs(fitted.function("g")(np.array([1.0]))[0]) < 1e-10
    assert abs(fitted.function("h")(np.array([2.5]))[0] - 1.0) < 1e-10
    assert _held_out(fitted, truth, names) < 1e-8
    partial, _, _ = _fit(_fgh, constraints=["g(1)"])  # the general step fills the rest
    assert len(partial._form.general_constraints) == 2
    assert _held_out(partial, truth, names) < 1e-8


def test_theorem_constraints_stay_where_they_apply():
    rng = np.random.default_rng(0)
    x1, x2 = rng.random((2, 100))
    fitted = fn.fit(fn.models.additive(2), {"x_1": x1, "x_2": x2, "z": x1**2 + x2}, bases=bases.Polynomial(2))
    assert fitted._form.general_constraints == ()
    assert [str(r) for r in fitted.spec.constraints] == ["Eq(f_1(x_1_0), 0)"]


@pytest.mark.parametrize("model", list(CASES), ids=lambda m: m.__name__)
def test_everything_a_fitted_network_hands_out_agrees_with_its_predictions(model):
    fitted, truth, names = _fit(model, noise=1e-3, seed=5)
    net = model()[0]
    inputs, _ = _data(truth, names, 50, 7, low=0.6, high=1.4)
    predicted = fitted.predict(**inputs)
    f = {name: fitted.function(name) for name in fitted._form.functions}
    c = {name: float(fitted.coefficients(name)) for name in fitted.spec.constants}
    if net.name == "f twice":
        by_hand = f["f"](inputs["x"]) + f["f"](inputs["y"]) + f["g"](inputs["w"])
    elif net.name == "computed argument":
        by_hand = f["f"](inputs["x"]) + f["g"](inputs["y"]) + f["h"](inputs["x"] + inputs["y"])
    elif net.name == "additive with known terms":
        by_hand = f["f"](inputs["x"]) + f["g"](inputs["y"]) + c["c"] * inputs["x"] + 3 * inputs["y"]
    else:
        by_hand = fitted.function("k^-1")(f["f"](inputs["x"]) + f["g"](inputs["y"]))
        assert np.allclose(f["k"](by_hand), f["f"](inputs["x"]) + f["g"](inputs["y"]), atol=1e-9)
    assert np.allclose(by_hand, predicted, atol=1e-9)


def test_the_gram_matrix_alone_gives_the_same_constraints():
    """A streamed fit holds only the summed normal equations: complete_gauge from G, as in memory."""
    net, truth, names, basis = _fgh()
    inputs, out = _data(truth, names, 300, 0)
    data = {**inputs, "z": out}
    memory = fn.fit(net, data, bases=basis)
    form = LinearForm(fn.simplify(net))
    form.attach_bases(basis, data)
    A, _ = form.assemble(data)
    G = sum(A[k:k + 70].T @ A[k:k + 70] for k in range(0, len(A), 70))  # chunk by chunk
    values = form.argument_values(data)
    points = {n: step4.data_points(values[n], form.bases[n].n_basis + 2) for n in form.functions}
    added = form.complete_gauge(step4.free_directions(G), points)
    assert [str(r) for r in added] == [str(r) for r in memory._form.general_constraints]


def test_the_streamed_entry_point_fixes_the_same_freedom_from_ranges():
    """complete_streamed: the summed normal matrix and the scanned ranges suffice."""
    from types import SimpleNamespace

    net, truth, names, basis = _fgh()
    inputs, out = _data(truth, names, 300, 0)
    data = {**inputs, "z": out}
    form = LinearForm(fn.simplify(net))
    form.attach_bases(basis, data)
    A, b = form.assemble(data)
    values = form.argument_values(data)
    ranges = {n: SimpleNamespace(lo=v.min(), hi=v.max()) for n, v in values.items()}
    added = form.complete_streamed(A.T @ A, ranges)
    assert len(added) == 3
    C, d = form.constraint_system(None)
    Z = np.linalg.svd(C)[2][len(C):].T  # the constraints' null space: the fit is unique there
    assert np.linalg.matrix_rank(A @ Z) == Z.shape[1]


def test_an_ill_conditioned_direction_is_not_taken_for_the_gauge():
    """Polynomial(8) on [0.3, 1.3]: the normal matrix cannot tell its small directions from free
    ones, the rows can; fixing them would over-constrain the fit (an error of 0.5)."""
    net, _, names, _ = _ffg()
    truth = lambda x, y, w: np.log(x) + np.log(y) + w**2
    inputs, out = _data(truth, names, 400, 0, low=0.3, high=1.3)
    fitted = fn.fit(net, {**inputs, "z": out}, bases=bases.Polynomial(8))
    assert len(fitted._form.general_constraints) == 1
    own = fn.fit(net, {**inputs, "z": out}, bases=bases.Polynomial(8), constraints=["f(1)"])  # the same fit
    held, _ = _data(truth, names, 200, 1, low=0.4, high=1.2)
    assert np.max(np.abs(fitted.predict(**held) - own.predict(**held))) < 1e-8
    assert np.max(np.abs(fitted.predict(**held) - truth(*held.values()))) < 1e-4  # log by degree 8


def test_free_directions_do_not_depend_on_column_units():
    rng = np.random.default_rng(1)
    A = rng.standard_normal((50, 4))
    A[:, 3] = A[:, 0] - A[:, 1]  # one free direction
    for scale in (1.0, 1e-7, 1e7):
        B = A * np.array([1.0, 1.0, scale, 1.0])
        for N in (step4.free_directions(B.T @ B), step4.free_rows(B)):
            assert N.shape == (4, 1) and np.allclose(B @ N, 0, atol=1e-9 * np.abs(B).max())


def test_a_model_with_no_freedom_gets_no_general_constraint():
    net = fn.Network("determined")
    x, y = net.inputs("x", "y")
    f = net.function("f")
    net.output("z", net.neuron(fn.SUM, net.neuron(f, x), y))
    rng = np.random.default_rng(0)
    xv, yv = rng.random((2, 60))
    fitted = fn.fit(net, {"x": xv, "y": yv, "z": xv**2 + yv}, bases=bases.Polynomial(2))
    assert fitted._form.general_constraints == ()


def test_a_streamed_fit_finds_the_general_constraints_too():
    from funcnets.learn.chunked import fit_streamed

    net, truth, names, basis = _ffg()
    inputs, out = _data(truth, names, 400, 0)
    data = {**inputs, "z": out}
    chunks = [{k: v[i:i + 100] for k, v in data.items()} for i in range(0, 400, 100)]
    streamed = fit_streamed(net, chunks, bases=basis)
    assert len(streamed._form.general_constraints) == 1
    direct = fn.fit(net, data, bases=basis)  # another gauge point maybe, the same predictions
    np.testing.assert_allclose(streamed.predict(**inputs), direct.predict(**inputs), atol=1e-8)


@pytest.mark.parametrize("method", ["minimax", "l1"])
def test_the_linear_programs_get_the_same_gauge(method):
    fitted, truth, names = _fit(_fgh)
    net, _, _, basis = _fgh()
    inputs, out = _data(truth, names, 300, 0)
    other = fn.fit(net, {**inputs, "z": out}, bases=basis, method=method)
    assert [str(r) for r in other._form.general_constraints] == [str(r) for r in fitted._form.general_constraints]
    assert _held_out(other, truth, names) < 1e-8


def test_many_samples_look_at_a_subsample_first():
    """Beyond 2 SUBSAMPLE samples the gauge is first looked for on a subsample: where the theorems'
    constraints fix it there they fix it on all data (additive); else all data are read (f twice)."""
    from funcnets.learn.form.linear_form import SUBSAMPLE

    n = 2 * SUBSAMPLE + 500
    net, truth, names, basis = _ffg()
    inputs, out = _data(truth, names, n, 8)
    twice = fn.fit(net, {**inputs, "z": out}, bases=basis)
    assert [str(r) for r in twice._form.general_constraints] == ["Eq(f(x_g0), 0)"]
    assert _held_out(twice, truth, names) < 1e-8
    rng = np.random.default_rng(9)
    x = rng.uniform(0, 1, (3, n))
    additive = fn.fit(fn.models.additive(3), {"x_1": x[0], "x_2": x[1], "x_3": x[2], "z": x[0] + x[1]**2 + x[2]**3},
                      bases=bases.Polynomial(3))
    assert additive._form.general_constraints == () and len(additive.spec.constraints) == 2


def _switched():
    """z = f(x) + s g(y): g is seen only where the switch s is 1."""
    net = fn.Network("switched")
    x, y, s = net.inputs("x", "y", "s")
    f, g = net.function("f"), net.function("g")
    net.output("z", net.neuron(fn.SUM, net.neuron(f, x), net.neuron(fn.PRODUCT, s, net.neuron(g, y))))
    rng = np.random.default_rng(4)
    x_, y_ = rng.uniform(-1, 1, (2, 300))
    s_ = (np.arange(300) % 3 == 0).astype(float)
    return net, {"x": x_, "y": y_, "s": s_, "z": x_**2 - x_ + s_ * (1 + y_)}


@pytest.mark.parametrize("how", ["lstsq", "minimax"])
def test_rows_of_weight_zero_are_no_data_for_the_general_step_4(how):
    """The rows with s = 1, the only ones that pin g, weigh 0: g is then free as on the other rows
    alone, and fixed as an unweighted fit of those rows fixes it (it raised SingularSystemError)."""
    net, data = _switched()
    kept = data["s"] == 0
    weights = np.where(kept, np.random.default_rng(5).uniform(0.5, 2.0, 300), 0.0)
    weighted = fn.fit(net, data, bases=bases.Polynomial(2), weights=weights, method=how)
    alone = fn.fit(net, {k: v[kept] for k, v in data.items()}, bases=bases.Polynomial(2), method=how)
    assert weighted.diagnostics["step4"] == alone.diagnostics["step4"]
    assert len(weighted.diagnostics["step4"]) == 3  # g's three coefficients (data values of y)
    grid = np.linspace(-1, 1, 21)
    assert np.max(np.abs(weighted.function("f")(grid) - (grid**2 - grid))) < 1e-10  # the true f
    assert np.max(np.abs(weighted.function("g")(grid))) < 1e-10  # what no data determine: the gauge
    probe = {"x": grid, "y": grid, "s": np.zeros(21)}
    assert np.allclose(weighted.predict(**probe), alone.predict(**probe), rtol=1e-10, atol=1e-10)


def test_a_streamed_weighted_fit_sees_the_rows_of_weight_zero_as_no_data():
    """The streamed Step 4 reads the free directions of the rows of positive weight, as the
    in-memory fit does: the permuted chunks' normal matrices leave out rows of weight 0
    (they raised SingularSystemError: the permuted rows took the weights of others)."""
    from funcnets.learn.chunked import fit_streamed

    net, data = _switched()
    kept = data["s"] == 0
    weights = np.where(kept, np.random.default_rng(5).uniform(0.5, 2.0, 300), 0.0)
    chunks = [{k: v[i:i + 100] for k, v in data.items()} for i in range(0, 300, 100)]
    streamed = fit_streamed(net, chunks, bases=bases.Polynomial(2), weights=[weights[i:i + 100] for i in (0, 100, 200)])
    grid = np.linspace(-1, 1, 21)
    assert np.max(np.abs(streamed.function("f")(grid) - (grid**2 - grid))) < 1e-8  # the true f
    alone = fn.fit(net, {k: v[kept] for k, v in data.items()}, bases=bases.Polynomial(2))
    probe = {"x": grid, "y": grid, "s": np.zeros(21)}
    np.testing.assert_allclose(streamed.predict(**probe), alone.predict(**probe), atol=1e-8)
