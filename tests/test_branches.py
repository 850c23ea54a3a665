"""The branches of a general solution, fitted and chosen by the data (issue 26).

Typed as a new user would from docs/simplify.md: the equation as text,
``fn.simplify``, ``fn.fit`` on the result.  Checked against the true function
on held-out points and against scipy's ``least_squares`` fit of each branch's
full model (the oracle of the residual, the constants and the BIC choice).
"""

import numpy as np
import pytest
import scipy.optimize
import sympy

import funcnets as fn
from funcnets.bases import Polynomial
from funcnets.learn.fitted import FittedNetwork
from funcnets.learn.solvers.branches import TIE
from funcnets.simplify import Simplification, Step

DALEMBERT = "f(x + y) + f(x - y) = 2*f(x)*f(y)"
LEVI_CIVITA = "f(s + t) = a(s)*b(t) + c(s)*d(t)"
MAX_STABLE = "F(x)**n = F(a(n)*x + b(n))"

COSINES = {  # d'Alembert's four branches, each with its true f
    "cos": lambda u: np.cos(1.3 * u),
    "cosh": lambda u: np.cosh(0.9 * u),
    "one": lambda u: np.ones_like(u),
    "zero": lambda u: np.zeros_like(u),
}
EXPONENTIALS = {  # Levi-Civita's with n = 2
    "exp + exp": lambda u: 1.5 * np.exp(0.7 * u) - 0.8 * np.exp(-1.1 * u),
    "poly1*exp": lambda u: (1.2 + 0.9 * u) * np.exp(0.6 * u),
    "exp*cos": lambda u: np.exp(0.4 * u) * (1.1 * np.cos(1.7 * u) + 0.6 * np.sin(1.7 * u)),
    "exp": lambda u: 2.0 * np.exp(-0.5 * u),
}


def _dalembert_data(f, seed, n=400, noise=0.0):
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(-1, 1, (2, n))
    return {"x": x, "y": y, "z": f(x + y) + f(x - y) + noise * rng.standard_normal(n)}


def _levi_civita_data(f, seed, n=400, noise=0.0):
    rng = np.random.default_rng(seed)
    s, t = rng.uniform(-1, 1, (2, n))
    return {"s": s, "t": t, "z": f(s + t) + noise * rng.standard_normal(n)}


def _held_out_error(fitted, data):
    inputs = {k: v for k, v in data.items() if k != "z"}
    return float(np.max(np.abs(fitted.predict(**inputs) - data["z"])))


def _bic(residual, k):
    """The documented criterion for noisy data (far above its floor), written out independently."""
    n = len(residual)
    return n * np.log(np.sum(residual**2) / n) + k * np.log(n)


# ----------------------------------------------------------- d'Alembert
@pytest.mark.parametrize("name", COSINES)
def test_dalembert_exact_data_from_each_branch_choose_it_and_predict_below_1e_8(name):
    result = fn.simplify(DALEMBERT)
    fitted = fn.fit(result, _dalembert_data(COSINES[name], 1), bases=Polynomial(1))
    assert fitted.diagnostics["branch"]["chosen"] == name
    assert _held_out_error(fitted, _dalembert_data(COSINES[name], 2, n=300)) < 1e-8
    grid = np.linspace(-2, 2, 41)
    assert np.max(np.abs(fitted.function("f")(grid) - COSINES[name](grid))) < 1e-8
    constants = {"cos": ("a", 1.3), "cosh": ("b", 0.9)}
    if name in constants:
        key, value = constants[name]
        assert abs(float(fitted.coefficients(key)) - value) < 1e-10


@pytest.mark.parametrize("name", COSINES)
def test_dalembert_noisy_data_choose_the_branch_and_predict_within_the_noise(name):
    noise = 0.02
    fitted = fn.fit(fn.simplify(DALEMBERT), _dalembert_data(COSINES[name], 3, noise=noise), bases=Polynomial(1))
    assert fitted.diagnostics["branch"]["chosen"] == name
    assert _held_out_error(fitted, _dalembert_data(COSINES[name], 4, n=300)) < noise


def test_dalembert_choice_and_constants_agree_with_scipy_least_squares_of_each_branch():
    """The oracle: scipy fits each branch's full model z = g(k (x + y)) + g(k (x - y)) from
    several starts; the branch of smallest BIC (the same formula) is ours, with its constant."""
    data = _dalembert_data(COSINES["cosh"], 5, noise=0.02)
    x, y, z = data["x"], data["y"], data["z"]
    oracle = {}
    for name, g in (("cos", np.cos), ("cosh", np.cosh)):
        ends = [scipy.optimize.least_squares(lambda p: g(p[0] * (x + y)) + g(p[0] * (x - y)) - z, [start],
                                             xtol=1e-15, ftol=1e-15, gtol=1e-15) for start in (0.5, 1.5)]
        best = min(ends, key=lambda e: e.cost)
        oracle[name] = (_bic(best.fun, 1), abs(float(best.x[0])))
    oracle["one"] = (_bic(2 - z, 0), None)
    oracle["zero"] = (_bic(-z, 0), None)
    chosen = min(oracle, key=lambda k: oracle[k][0])
    fitted = fn.fit(fn.simplify(DALEMBERT), data, bases=Polynomial(1))
    assert fitted.diagnostics["branch"]["chosen"] == chosen == "cosh"
    assert abs(float(fitted.coefficients("b")) - oracle["cosh"][1]) < 1e-7
    scores = fitted.diagnostics["branch"]["scores"]
    assert abs(scores["cosh"]["bic"] - oracle["cosh"][0]) < 1e-6 * abs(oracle["cosh"][0])
    assert abs(scores["one"]["bic"] - oracle["one"][0]) < 1e-9 * abs(oracle["one"][0])


def test_a_branch_the_data_do_not_determine_is_reported_with_its_reason_not_chosen():
    fitted = fn.fit(fn.simplify(DALEMBERT), _dalembert_data(COSINES["one"], 6), bases=Polynomial(1))
    scores = fitted.diagnostics["branch"]["scores"]
    assert fitted.diagnostics["branch"]["chosen"] == "one"
    assert "bic" not in scores["cos"] and scores["cos"]["error"]  # a -> 0: the frequency is free
    assert scores["one"]["parameters"] == 0 and scores["zero"]["bic"] > scores["one"]["bic"]


def test_the_summary_and_a_saved_file_show_the_chosen_branch_and_the_others_scores():
    fitted = fn.fit(fn.simplify(DALEMBERT), _dalembert_data(COSINES["cosh"], 7), bases=Polynomial(1))
    loaded = FittedNetwork.from_json(fitted.to_json())
    assert loaded.diagnostics["branch"] == fitted.diagnostics["branch"]
    for text in (fitted.summary(), loaded.summary()):
        assert "Branch:" in text and "Branches of the general solution" in text
        rows = {line.split()[0]: line for line in text.splitlines()
                if line.split() and line.split()[0] in COSINES}
        assert "chosen" in rows["cosh"] and "not fitted" in rows["cos"]
        assert f"{fitted.diagnostics['branch']['scores']['zero']['bic']:.1f}" in rows["zero"]
    held = _dalembert_data(COSINES["cosh"], 8, n=50)
    assert np.allclose(loaded.predict(x=held["x"], y=held["y"]), fitted.predict(x=held["x"], y=held["y"]),
                       rtol=1e-12, atol=1e-12)


def test_one_branch_is_fitted_alone_through_result_branches():
    result = fn.simplify(DALEMBERT)
    assert list(result.branches) == ["cos", "cosh", "one", "zero"]
    alone = fn.fit(result.branches["cosh"], _dalembert_data(COSINES["cosh"], 9), bases=Polynomial(1))
    assert "branch" not in alone.diagnostics and abs(float(alone.coefficients("b")) - 0.9) < 1e-10


def test_rows_of_weight_zero_are_no_data_for_the_choice():
    """Corrupted rows of weight 0 change neither the choice nor n; the others decide."""
    data = _dalembert_data(COSINES["cos"], 10, noise=0.01)
    weights = np.ones(400)
    weights[:100] = 0.0
    data["z"][:100] = 5.0  # what these rows say must not count
    fitted = fn.fit(fn.simplify(DALEMBERT), data, bases=Polynomial(1), weights=weights)
    assert fitted.diagnostics["branch"]["chosen"] == "cos"
    assert fitted.diagnostics["branch"]["scores"]["cos"]["n"] == 300
    assert abs(float(fitted.coefficients("a")) - 1.3) < 0.01


def test_verify_checks_every_branch_and_catches_a_wrong_one():
    result = fn.simplify(DALEMBERT)
    report = result.verify()
    for name in ("cosh", "one", "zero"):
        assert f"branch {name}: step 1 (dalembert_equation): the solution satisfies the equation" in str(report)
    step = result.steps[0]
    wrong = step.branches[1]
    t = sympy.Symbol("t")
    b = sympy.Symbol(wrong.parameters[0])
    bad = type(wrong)(wrong.name, {"f": sympy.Lambda(t, sympy.cosh(b * t) + 1)}, wrong.result, wrong.network)
    broken = Simplification(result.network, result.original,
                            (Step(**{**step.__dict__, "branches": (step.branches[0], bad)}),))
    with pytest.raises(fn.VerificationError, match="branch cosh"):
        broken.verify()


# ----------------------------------------------------------- Levi-Civita
@pytest.mark.parametrize("noise", [0.0, 0.01], ids=["exact", "noisy"])
@pytest.mark.parametrize("name", EXPONENTIALS)
def test_levi_civita_data_from_each_exponential_polynomial_choose_its_branch(name, noise):
    fitted = fn.fit(fn.simplify(LEVI_CIVITA), _levi_civita_data(EXPONENTIALS[name], 11, noise=noise),
                    bases=Polynomial(1))
    assert fitted.diagnostics["branch"]["chosen"] == name
    error = _held_out_error(fitted, _levi_civita_data(EXPONENTIALS[name], 12, n=300))
    assert error < (1e-8 if noise == 0 else 3 * noise)  # 2 to 4 constants from 400 points
    if noise == 0:
        grid = np.linspace(-2, 2, 41)
        assert np.max(np.abs(fitted.function("f")(grid) - EXPONENTIALS[name](grid))) < 1e-8


def test_levi_civita_cosines_agree_with_scipy_least_squares_of_the_full_model():
    """exp(alpha u) (c_1 cos(beta u) + c_2 sin(beta u)) with 4 constants fitted by scipy alone:
    the same constants, beta > 0 (beta and -beta fit the same with c_2 changing sign)."""
    data = _levi_civita_data(EXPONENTIALS["exp*cos"], 13, noise=0.01)
    u, z = data["s"] + data["t"], data["z"]
    model = lambda p: np.exp(p[0] * u) * (p[2] * np.cos(p[1] * u) + p[3] * np.sin(p[1] * u))  # noqa: E731
    oracle = scipy.optimize.least_squares(lambda p: model(p) - z, [0.3, 1.5, 1.0, 0.5],
                                          xtol=1e-15, ftol=1e-15, gtol=1e-15)
    fitted = fn.fit(fn.simplify(LEVI_CIVITA), data, bases=Polynomial(1))
    got = [float(fitted.coefficients(k)) for k in ("alpha_1", "beta_1", "c_1", "c_2")]
    assert np.allclose(got, oracle.x, rtol=1e-6, atol=1e-7)
    assert "beta_1" in fitted.diagnostics["projected"]["signs"]


def test_levi_civita_branch_factors_satisfy_the_equation_and_verify():
    result = fn.simplify(LEVI_CIVITA)
    assert list(result.branches) == list(EXPONENTIALS)
    s, t = sympy.symbols("s t")
    for name, branch in result.branches.items():
        sol = branch.solutions
        residual = sol["f"](s + t) - sol["a"](s) * sol["b"](t) - sol["c"](s) * sol["d"](t)
        assert sympy.simplify(sympy.expand(sympy.expand_trig(residual))) == 0, name
    assert result.verify().ok


# ----------------------------------------------------------- max-stability
def _stable(F, seed, n=400, noise=0.0):
    """Values of the CDF of the maximum of k draws, kept where they lie in [0.05, 0.95] (noise
    does not push them out of (0, 1), where the model's outer function is defined)."""
    rng = np.random.default_rng(seed)
    x, k = rng.uniform(-1.0, 4.0, 4 * n), rng.integers(1, 6, 4 * n).astype(float)
    inside = np.flatnonzero((F(x, k) > 0.05) & (F(x, k) < 0.95))[:n]
    x, k = x[inside], k[inside]
    return {"x": x, "n": k, "z": F(x, k) + noise * rng.standard_normal(len(x))}


FRECHET = lambda x, n: np.exp(-n * np.abs(1.5 + 0.8 * x) ** -2.0)  # noqa: E731 (x > -1: 1.5 + 0.8 x > 0)
GUMBEL = lambda x, n: np.exp(-n * np.exp(-1.2 * x + 1.5))  # noqa: E731


@pytest.mark.parametrize("noise", [0.0, 0.003], ids=["exact", "noisy"])
@pytest.mark.parametrize("name, F", [("gev", FRECHET), ("gumbel", GUMBEL)])
def test_max_stability_chooses_gev_or_gumbel_by_the_data(name, F, noise):
    fitted = fn.fit(fn.simplify(MAX_STABLE), _stable(F, 14, noise=noise), bases=Polynomial(1))
    assert fitted.diagnostics["branch"]["chosen"] == name
    error = _held_out_error(fitted, _stable(F, 15, n=300))
    assert error < (1e-8 if noise == 0 else noise)


def test_a_shape_near_zero_goes_to_the_simpler_gumbel_branch():
    """GEV data of shape kappa = 1/2000 with noise: the GEV's third constant does not earn its
    log(n) (its BIC is not lower by more than TIE), so the Gumbel branch (2 constants) is kept
    and predicts within the noise."""
    near = lambda x, n: np.exp(-n * (1 - (-1.2 * x + 1.5) / 2000) ** 2000)  # noqa: E731
    noise = 0.003
    fitted = fn.fit(fn.simplify(MAX_STABLE), _stable(near, 16, noise=noise), bases=Polynomial(1))
    choice = fitted.diagnostics["branch"]
    assert choice["chosen"] == "gumbel"
    assert choice["scores"]["gev"]["bic"] > choice["scores"]["gumbel"]["bic"] - TIE
    assert _held_out_error(fitted, _stable(near, 17, n=300)) < noise


def test_the_near_tie_rule_prefers_fewer_constants_then_the_first_stated():
    from funcnets.learn.solvers.branches import choose

    scores = {"a": {"bic": -100.0, "parameters": 3}, "b": {"bic": -100.0 + 0.9 * TIE, "parameters": 2},
              "c": {"bic": -100.0 + 0.9 * TIE, "parameters": 2}, "d": {"error": "not determined"}}
    assert choose(scores) == "b"
    scores["b"]["bic"] = scores["c"]["bic"] = -100.0 + 1.1 * TIE
    assert choose(scores) == "a"
