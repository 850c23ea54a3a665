"""The learner registry (funcnets.learn.registry) and the checked problem (funcnets.learn.problem).

Which learner each model gets, the documented order, one validation of the
data per fit, and fits that agree with an independent least-squares oracle.
"""

import re
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import sympy

import funcnets as fn
from funcnets import bases
from funcnets.learn import problem as problem_module
from funcnets.learn.learners import Learner
from funcnets.learn.problem import check_problem
from funcnets.learn.registry import REGISTRY, learner_for
from funcnets.learn.solvers.projection import projected_constants
from funcnets.learn.spec import ModelSpec
from funcnets.simplify import REGISTRY as THEOREMS, get, simplify

ROOT = Path(__file__).resolve().parents[1]
ORDER = ["rank_limited", "variable_projection", "tensor_block", "homogeneous_tensor", "linear_program",
         "general_least_squares"]

# the learner of each theorem's first example (docs/catalogue.md's last column), by least squares
EXPECTED = {"tensor_product": "tensor_block", "separable_uniqueness": "tensor_block",
            "aczel_bilinear": "rank_limited", "bisymmetry": "variable_projection",
            # constants inside known functions: projected (what is left is linear, or empty)
            "dalembert_equation": "variable_projection",  # cos(a (x + y)) + cos(a (x - y))
            "levi_civita_equation": "variable_projection",  # c_k exp(lambda_k u): the lambda_k
            "max_stability": "variable_projection"}  # exp(-n (c + d x)^r): r
MODELS = {"additive": (fn.models.additive(2), "general_least_squares"),
          "separable": (fn.models.separable(3, 3), "tensor_block"),
          "tensor_product_surface": (fn.models.tensor_product_surface(3, 3), "tensor_block"),
          "associative": (fn.models.associative(), "general_least_squares"),
          "generalized_associative": (fn.models.generalized_associative(), "general_least_squares"),
          "parametric_curve": (fn.models.parametric_curve(3), "general_least_squares")}


def _problem(model, method="lstsq", penalty=None):
    return check_problem(model, None, bases.Polynomial(2), method, penalty, streamed=True)


def _theorem_examples():
    return [(t.name, simplify(t.examples()[0])) for t in THEOREMS if t.examples()]


def test_the_registry_order_is_the_documented_one():
    assert [learner.name for learner in REGISTRY] == ORDER
    assert all(isinstance(learner, Learner) for learner in REGISTRY)
    design = (ROOT / "docs" / "design.md").read_text()
    listed = re.findall(r"^\d\. `(\w+)`", design, re.M)
    assert listed == ORDER  # docs/design.md lists them in the order they are tried
    import funcnets.learn.registry as registry

    assert re.findall(r"^\d\. ``(\w+)``", registry.__doc__, re.M) == ORDER


@pytest.mark.parametrize("name, model", _theorem_examples(), ids=lambda v: v if isinstance(v, str) else "")
def test_each_theorem_example_gets_its_learner_and_only_the_specific_learner_matches_it(name, model):
    expected = EXPECTED.get(name, "general_least_squares")
    problem = _problem(model)
    assert learner_for(problem).name == expected
    structural = [learner.name for learner in REGISTRY[:2] if learner.matches(problem)]
    assert structural == ([expected] if expected in ORDER[:2] else [])  # rank, projection: theirs only
    if expected not in ORDER[:2]:  # the others have a linear form: the tensor learner takes only blocks
        assert REGISTRY[2].matches(problem) == (expected == "tensor_block")
    # minimax / L1: the linear program, except where variable projection refuses them itself
    lp = learner_for(_problem(model, "l1")).name
    assert lp == ("variable_projection" if expected == "variable_projection" else "linear_program")


def test_constants_inside_known_functions_are_projected_only_while_at_most_three_leave_it_linear():
    x, y = sympy.symbols("x y")
    a, b, c, d = sympy.symbols("a b c d")
    three = sympy.cos(a * x) + sympy.cos(b * y) + sympy.cos(c * x * y)
    spec = ModelSpec.from_expressions({"z": three}, inputs=["x", "y"])
    assert learner_for(_problem(spec)).name == "variable_projection"
    assert REGISTRY[1].matches(_problem(spec)) and projected_constants(spec) == ("a", "b", "c")
    four = ModelSpec.from_expressions({"z": three + sympy.cos(d * (x + y))}, inputs=["x", "y"])
    with pytest.raises(fn.FitError, match="nonlinear function cos"):
        learner_for(_problem(four))  # four constants: more than MAX_PROJECTED, refused as before
    r = sympy.Symbol("r")
    power = ModelSpec.from_expressions({"z": x**r + c * y}, inputs=["x", "y"])  # an exponent: r alone
    assert projected_constants(power) == ("r",)
    u, v = np.random.default_rng(2).uniform(0.5, 2, (2, 200))
    fitted = fn.fit(power, {"x": u, "y": v, "z": u**1.7 + 0.3 * v}, bases.Polynomial(1))
    assert abs(float(fitted.coefficients("r")) - 1.7) < 1e-8 and abs(float(fitted.coefficients("c")) - 0.3) < 1e-8


@pytest.mark.parametrize("name", sorted(MODELS))
def test_the_library_models_get_their_learners(name):
    model, expected = MODELS[name]
    assert learner_for(_problem(model)).name == expected


def test_a_penalty_takes_the_rank_model_off_the_rank_learner_which_alone_can_fit_it():
    model = simplify(get("aczel_bilinear").examples()[0])
    assert learner_for(_problem(model)).name == "rank_limited"
    with pytest.raises(fn.FitError, match="is fitted by funcnets.learn.rank.fit_rank"):
        learner_for(_problem(model, penalty=0.1))  # no linear form: the linear learners name fit_rank


def test_the_problem_is_frozen_and_its_data_checked():
    x = np.linspace(0, 1, 30)
    problem = check_problem(fn.models.additive(2), {"x_1": x, "x_2": [float(v) for v in x], "z": x},
                            bases.Polynomial(2))
    assert problem.data["x_2"].dtype == float and problem.vector == {"z": False}
    with pytest.raises(AttributeError):
        problem.data = {}
    with pytest.raises(fn.DataError, match="non-finite"):
        check_problem(fn.models.additive(2), {"x_1": x, "x_2": x, "z": np.full(30, np.nan)},
                      bases.Polynomial(2))


def _rank_data(rng):
    s, t = rng.uniform(0, 1, (2, 200))
    return {"s": s, "t": t, "P": (1 + s) * t**2 + s**2 * (1 - t)}


def _pinned_projection():
    x, y = sympy.symbols("x y")
    f, g = sympy.Function("f"), sympy.Function("g")
    spec = ModelSpec.from_expressions({"z": sympy.Symbol("a") * f(x) + g(y)}, inputs=["x", "y"],
                                      constraints=(sympy.Eq(f(0), 0), sympy.Eq(g(0), 0)))
    u, v = np.random.default_rng(1).uniform(-1, 1, (2, 100))
    return spec, {"x": u, "y": v, "z": 2 * u + v**2}


def _fits():
    rng = np.random.default_rng(3)
    x1, x2 = rng.uniform(0, 1, (2, 300))
    additive = {"x_1": x1, "x_2": x2, "z": np.exp(x1) + x2**2}
    spec, pinned = _pinned_projection()
    surface = fn.models.tensor_product_surface(3, 3)
    names = ModelSpec.coerce(simplify(surface))
    s, t = rng.uniform(0, 1, (2, 300))
    surface_data = {names.inputs[0]: s, names.inputs[1]: t, names.outputs[0]: np.sin(s) * t}
    return [
        ("general", lambda: fn.fit(fn.models.additive(2), additive, bases.Polynomial(4), constraints=["f_2(0)"])),
        ("l1", lambda: fn.fit(fn.models.additive(2), additive, bases.Polynomial(3), method="l1",
                              constraints=["f_2(0)"])),
        ("tensor", lambda: fn.fit(surface, surface_data, bases.Polynomial(3))),
        ("rank", lambda: fn.fit(simplify(get("aczel_bilinear").examples()[0]), _rank_data(rng),
                                bases.Polynomial(2))),
        ("pinned projection", lambda: fn.fit(spec, pinned, bases.Polynomial(2), constraints=["a - 2", "f(0)", "g(0)"])),
    ]


@pytest.mark.parametrize("name, run", _fits(), ids=[n for n, _ in _fits()])
def test_a_fit_checks_its_data_once(name, run, monkeypatch):
    calls = []
    real = problem_module.check_data
    monkeypatch.setattr(problem_module, "check_data", lambda *a: calls.append(1) or real(*a))
    fitted = run()
    assert len(calls) == 1
    assert fitted.diagnostics["rss"][0] >= 0


def test_least_squares_fits_equal_the_lstsq_oracle_on_the_design():
    """Predictions do not depend on the basis or the gauge: compare them with scipy's lstsq
    on a monomial design spanning the same functions."""
    rng = np.random.default_rng(5)
    x1, x2 = rng.uniform(0, 1, (2, 400))
    z = np.exp(x1) + np.sin(3 * x2) + 0.01 * rng.standard_normal(400)
    w = rng.uniform(0.5, 2.0, 400)
    fitted = fn.fit(fn.models.additive(2), {"x_1": x1, "x_2": x2, "z": z}, bases.Polynomial(4),
                    constraints=["f_2(0)"], weights=w)
    design = lambda a, b: np.column_stack([a**k for k in range(5)] + [b**k for k in range(1, 5)])
    coef = scipy.linalg.lstsq(design(x1, x2) * np.sqrt(w)[:, None], z * np.sqrt(w))[0]
    u1, u2 = rng.uniform(0, 1, (2, 50))
    np.testing.assert_allclose(fitted.predict(x_1=u1, x_2=u2), design(u1, u2) @ coef, rtol=0, atol=1e-8)
    # a tensor block (the structured solver): the products s^i t^j
    surface = fn.models.tensor_product_surface(3, 3)
    spec = ModelSpec.coerce(simplify(surface))
    (a, b), out = spec.inputs, spec.outputs[0]
    s, t = rng.uniform(0, 1, (2, 400))
    zs = np.cos(2 * s) * np.exp(t) + 0.01 * rng.standard_normal(400)
    tensor = fn.fit(surface, {a: s, b: t, out: zs}, bases.Polynomial(3))
    rows = lambda p, q: np.column_stack([p**i * q**j for i in range(4) for j in range(4)])
    oracle = scipy.linalg.lstsq(rows(s, t), zs)[0]
    sp, tp = rng.uniform(0, 1, (2, 50))
    assert tensor.diagnostics["solver"].startswith("tensor")
    np.testing.assert_allclose(np.ravel(tensor.predict(**{a: sp, b: tp})), rows(sp, tp) @ oracle,
                               rtol=0, atol=1e-8)


def test_a_streamed_rank_model_is_refused_by_its_learner():
    chunks = [_rank_data(np.random.default_rng(k)) for k in range(2)]
    with pytest.raises(fn.DataError, match="rank-limited model .* needs its data in memory"):
        fn.fit(simplify(get("aczel_bilinear").examples()[0]), chunks, bases.Polynomial(2))


@pytest.mark.parametrize("model", ["additive", "separable"])
def test_arrays_and_streamed_data_take_the_one_learner_path(model, monkeypatch, tmp_path):
    """fn.fit on arrays and on chunks of them is the same learner step (fit_form) with
    another source: None (the arrays in memory) or a chunk source; same coefficients."""
    from funcnets.learn.solvers import learners
    from funcnets.learn.sources.protocol import ChunkSource

    spec, _ = MODELS[model]
    rng = np.random.default_rng(3)
    s, t = rng.random((2, 3000))
    names = list(check_problem(spec, None, bases.Polynomial(2), streamed=True).spec.inputs)
    data = {names[0]: s, names[1]: t, "z": np.exp(s) * (1 + t**2) + 0.01 * rng.standard_normal(3000)}
    np.save(tmp_path / "z.npy", data["z"])
    mapped = {**data, "z": np.load(tmp_path / "z.npy", mmap_mode="r")}
    real, sources = learners.fit_form, []
    monkeypatch.setattr(learners, "fit_form", lambda p, source, structured: sources.append(source)
                        or real(p, source, structured))
    options = {"constraints": ["f_2(0)"]} if model == "additive" else {}
    direct = fn.fit(spec, data, bases.Polynomial(3), **options)
    streamed = fn.fit(spec, mapped, bases.Polynomial(3), chunk_rows=1000, **options)
    assert sources[0] is None and isinstance(sources[1], ChunkSource) and len(sources) == 2
    assert streamed.diagnostics["n_chunks"] == 3 and streamed.diagnostics["streamed"]
    np.testing.assert_allclose(streamed._coef, direct._coef, rtol=0, atol=1e-10)
    for key, value in direct.training_errors["z"].items():
        assert streamed.training_errors["z"][key] == pytest.approx(value, rel=1e-9)
