"""The learner's reach beyond linear outputs (issue 13, item 2): known outer functions,
one-parameter families of Cauchy's and Pexider's equations, composite unknowns.

Every network is typed here by hand, with other names and construction orders than the
examples; exact data must give back the generating functions to 1e-8 at held-out points.
"""

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets.bases import Polynomial
from funcnets.errors import FitError, ParameterError
from funcnets.learn import FittedNetwork
from funcnets.learn.nonlinear import refine
from funcnets.simplify import simplify

T = sympy.Symbol("t")


def rng(seed=0):
    return np.random.default_rng(seed)


def exp_of_sum():
    """w = exp(v(q) + u(p)) through a storing unit and a concrete exp neuron."""
    net = fn.Network("exp of a sum")
    q, p = net.inputs("q", "p")
    u, v = net.function("u"), net.function("v")
    e = net.function("expo", known=sympy.Lambda(T, sympy.exp(T)))
    s = net.unit("s", net.neuron(fn.SUM, net.neuron(v, q), net.neuron(u, p)))
    net.output("w", net.neuron(e, s))
    return net


def test_known_exp_outside_a_sum_is_learned_through_the_log():
    p, q = rng(1).uniform(-1, 1, (2, 150))
    data = {"q": q, "p": p, "w": np.exp(np.cos(p) + q**3)}
    fitted = fn.fit(exp_of_sum(), data, bases=Polynomial(14), constraints=["v(0)"])
    assert "learned as log(w)" in repr(fitted._form.outputs[0])
    pt, qt = rng(2).uniform(-0.9, 0.9, (2, 40))
    np.testing.assert_allclose(fitted.predict(p=pt, q=qt), np.exp(np.cos(pt) + qt**3), rtol=1e-8)
    np.testing.assert_allclose(fitted.function("v")(qt), qt**3, atol=1e-8)
    # the errors are those of the predictions, in the output's own units
    assert fitted.training_errors["w"]["max"] < 1e-9


def test_a_constant_factor_and_offset_around_the_exp_are_undone_too():
    x, y = sympy.symbols("a b")
    f, g = sympy.Function("phi"), sympy.Function("psi")
    spec = fn.learn.ModelSpec.from_expressions({"out": 3 * sympy.exp(f(x) + g(y)) - 2}, inputs=["a", "b"])
    a, b = rng(3).uniform(0, 1, (2, 100))
    data = {"a": a, "b": b, "out": 3 * np.exp(a**2 + 2 * b) - 2}
    fitted = fn.fit(spec, data, bases=Polynomial(2), constraints=["psi(0)"])
    at, bt = rng(4).uniform(0, 1, (2, 30))
    np.testing.assert_allclose(fitted.predict(a=at, b=bt), 3 * np.exp(at**2 + 2 * bt) - 2, rtol=1e-9)


def test_an_output_outside_the_range_of_the_outer_function_is_refused():
    p, q = rng(5).uniform(-1, 1, (2, 50))
    data = {"q": q, "p": p, "w": np.sin(3 * p)}
    with pytest.raises(FitError, match=r"learned through log\(w\).*> 0"):
        fn.fit(exp_of_sum(), data, bases=Polynomial(3), constraints=["v(0)"])


def cauchy_exponential_net():
    """phi(b + a) = phi(b) * phi(a), links in the other order."""
    net = fn.Network("mine exp")
    b, a = net.inputs("b", "a")
    phi = net.function("phi")
    net.output("y", net.neuron(fn.PRODUCT, net.neuron(phi, a), net.neuron(phi, b)),
               net.neuron(phi, net.neuron(fn.SUM, b, a)))
    return net


def pexider_power_net():
    """k(s t) = m(s) n(t), right-hand side first."""
    net = fn.Network("mine power")
    s, t = net.inputs("s", "t")
    k, m, n = net.function("n"), net.function("m"), net.function("k")
    net.output("o", net.neuron(fn.PRODUCT, net.neuron(m, s), net.neuron(n, t)),
               net.neuron(k, net.neuron(fn.PRODUCT, t, s)))
    return net


def test_cauchy_exponential_family_is_learned():
    result = simplify(cauchy_exponential_net())
    assert [s.theorem for s in result.steps] == ["cauchy_exponential"]
    a, b = rng(6).uniform(-1, 1, (2, 80))
    fitted = fn.fit(result, {"a": a, "b": b, "y": np.exp(-0.8 * (a + b))}, bases=Polynomial(1))
    (c,) = result.network.constants
    assert abs(float(fitted.coefficients(c)) + 0.8) < 1e-10
    xt = rng(7).uniform(-1, 1, 20)
    np.testing.assert_allclose(fitted.function("phi")(xt), np.exp(-0.8 * xt), rtol=1e-9)
    again = FittedNetwork.from_json(fitted.to_json())
    np.testing.assert_array_equal(again.predict(a=xt, b=xt), fitted.predict(a=xt, b=xt))


@pytest.mark.parametrize("d", [2.5, -0.4])
def test_pexider_power_family_is_learned_with_the_sign_of_its_factor(d):
    result = simplify(pexider_power_net())
    assert [s.theorem for s in result.steps] == ["pexider_power"]
    s, t = rng(8).uniform(0.2, 2, (2, 80))
    data = {"s": s, "t": t, "o": d * (s * t) ** 1.7}
    fitted = fn.fit(result, data, bases=Polynomial(1))
    st, tt = rng(9).uniform(0.3, 1.8, (2, 25))
    np.testing.assert_allclose(fitted.predict(s=st, t=tt), d * (st * tt) ** 1.7, rtol=1e-9)
    np.testing.assert_allclose(fitted.function("n")(st), d * st**1.7, rtol=1e-9)
    assert fitted.diagnostics["output_signs"] == {"o": 1 if d > 0 else -1}


def test_an_output_of_both_signs_cannot_be_learned_as_log_abs():
    result = simplify(pexider_power_net())
    s, t = rng(10).uniform(0.2, 2, (2, 40))
    with pytest.raises(FitError, match="one sign"):
        fn.fit(result, {"s": s, "t": t, "o": s - t}, bases=Polynomial(1))


def test_refine_minimizes_the_error_in_the_output_units_and_keeps_exact_fits():
    result = simplify(cauchy_exponential_net())
    a, b = rng(11).uniform(-1, 1, (2, 300))
    y = np.exp(0.6 * (a + b))
    exact = fn.fit(result, {"a": a, "b": b, "y": y}, bases=Polynomial(1))
    assert refine(exact, {"a": a, "b": b, "y": y}).training_errors["y"]["max"] < 1e-10
    noisy = y + 0.05 * rng(12).standard_normal(300)
    refined = fn.fit(result, {"a": a, "b": b, "y": noisy}, bases=Polynomial(1))  # fit refines itself
    c = result.network.constants[0]
    # the refined constant is the least-squares one in y's units: no other c does better
    def rss(value):
        return float(np.sum((np.exp(value * (a + b)) - noisy) ** 2))
    best = float(refined.coefficients(c))
    log_linear = float(np.linalg.lstsq((a + b)[:, None], np.log(noisy), rcond=None)[0][0])
    assert rss(best) < rss(log_linear)
    assert rss(best) <= min(rss(best + 1e-4), rss(best - 1e-4))
    assert "refined" in refined.diagnostics
    assert refine(refined, {"a": a, "b": b, "y": noisy}).coefficients(c) == pytest.approx(best, abs=1e-8)


def associativity_after_h():
    """G(G(h(a), b), c) = G(h(a), G(b, c)): an unknown upstream of the associative operator."""
    net = fn.Network("assoc after h")
    c, b, a = net.inputs("c", "b", "a")
    h = net.function("h")
    G = net.function("G", arity=2)
    ha = net.neuron(h, a)
    net.output("u", net.neuron(G, ha, net.neuron(G, b, c)), net.neuron(G, net.neuron(G, ha, b), c))
    return net


def test_an_unknown_inside_an_unknown_is_a_new_function_of_its_input():
    result = simplify(associativity_after_h())
    A, B, C = rng(13).uniform(0.5, 1.5, (3, 300))
    truth = lambda a, b, c: np.sqrt((a**2 + 1) ** 2 + b**2 + c**2)  # noqa: E731
    data = {"a": A, "b": B, "c": C, "u": truth(A, B, C)}
    fitted = fn.fit(result, data, bases=Polynomial(4))
    (composite,) = [n for n in fitted.functions if "(" in n]
    assert composite == "f(h(a))"
    At, Bt, Ct = rng(14).uniform(0.6, 1.4, (3, 40))
    np.testing.assert_allclose(fitted.predict(a=At, b=Bt, c=Ct), truth(At, Bt, Ct), rtol=1e-8)
    # G is not identifiable: h absorbs the level of f; function('G') says so
    with pytest.raises(ParameterError, match="level of f was fixed by convention"):
        fitted.function("G")
    # fixing f's level yourself determines G (f(0) = 0 for G(x, y) = sqrt(x^2 + y^2))
    fixed = fn.fit(result, data, bases={"G": Polynomial(4), "h": Polynomial(4)}, constraints=["f(0)"])
    np.testing.assert_allclose(fixed.function("G")(Bt, Ct), np.hypot(Bt, Ct), rtol=1e-8)
    again = FittedNetwork.from_json(fitted.to_json())
    np.testing.assert_array_equal(again.predict(a=At, b=Bt, c=Ct), fitted.predict(a=At, b=Bt, c=Ct))


def test_a_negative_scaled_exponential_round_trips_through_json():
    x, c, d = sympy.symbols("x c d")
    spec = fn.learn.ModelSpec.from_expressions({"z": d * sympy.exp(c * x)}, inputs=["x"])
    xs = rng(15).uniform(-1, 1, 60)
    fitted = fn.fit(spec, {"x": xs, "z": -3.0 * np.exp(0.25 * xs)}, bases=Polynomial(1))
    assert abs(float(fitted.coefficients("d")) + 3.0) < 1e-12
    again = FittedNetwork.from_json(fitted.to_json())
    assert abs(float(again.coefficients("d")) + 3.0) < 1e-12
    np.testing.assert_array_equal(again.predict(x=xs), fitted.predict(x=xs))


def pexider_additive_net():
    """r(v + w) = p(w) + q(v)."""
    net = fn.Network("mine pexider")
    w, v = net.inputs("w", "v")
    r, p, q = net.function("r"), net.function("p"), net.function("q")
    net.output("z", net.neuron(fn.SUM, net.neuron(q, v), net.neuron(p, w)),
               net.neuron(r, net.neuron(fn.SUM, v, w)))
    return net


def test_function_of_an_original_function_says_what_is_not_identifiable():
    result = simplify(pexider_additive_net())
    w, v = rng(16).uniform(-1, 1, (2, 50))
    fitted = fn.fit(result, {"w": w, "v": v, "z": 2 * (w + v) + 1}, bases=Polynomial(1))
    xt = rng(17).uniform(-1, 1, 10)
    np.testing.assert_allclose(fitted.function("r")(xt), 2 * xt + 1, atol=1e-12)
    with pytest.raises(ParameterError, match=r"constant a is not identifiable.*constraint p\(0\) = "):
        fitted.function("p")
    (free,) = {str(s) for s in result.solutions["p"].expr.free_symbols} - set(result.network.constants) - {"t"}
    p = fitted.function("p", values={free: 0.25})
    q = fitted.function("q", values={free: 0.25})
    np.testing.assert_allclose(p(xt) + q(-xt / 2), 2 * (xt / 2) + 1, atol=1e-12)


def test_function_of_generalized_associativity_names_the_arbitrary_function():
    result = simplify(fn.models.generalized_associative())
    X, Y, Z = rng(18).uniform(0.5, 1.5, (3, 300))
    fitted = fn.fit(result, {"x": X, "y": Y, "z": Z, "u": X + Y + Z}, bases=Polynomial(2))
    with pytest.raises(ParameterError, match=r"function f is arbitrary.*values=\{'f': <callable>\}"):
        fitted.function("F")
    with pytest.raises(ParameterError, match=r"'f\^-1'"):
        fitted.function("G")


def aczel_all_unknown():
    """a_0(u) b_0(v) + a_1(u) b_1(v) = c_0(v) d_0(u) + c_1(v) d_1(u) + c_2(v) d_2(u), typed by hand."""
    net = fn.Network("all unknown")
    v, u = net.inputs("v", "u")
    a, b = net.functions("a", 2), net.functions("b", 2)
    c, d = net.functions("c", 3), net.functions("d", 3)
    left = [net.neuron(fn.PRODUCT, net.neuron(b[k], v), net.neuron(a[k], u)) for k in range(2)]
    right = [net.neuron(fn.PRODUCT, net.neuron(d[k], u), net.neuron(c[k], v)) for k in range(3)]
    net.output("Q", net.neuron(fn.SUM, *right), net.neuron(fn.SUM, *left))
    return net


def test_aczel_all_unknown_sum_is_fitted_as_a_rank_limited_model():
    from funcnets.learn.rank import fit_rank

    result = simplify(aczel_all_unknown())
    assert [s.theorem for s in result.steps] == ["aczel_bilinear"]
    truth = lambda u, v: (1 + u**2) * v + (u - 2 * u**3) * (v**2 - 1)  # noqa: E731 (rank 2)
    u, v = rng(19).uniform(0, 1, (2, 300))
    with pytest.raises(FitError, match="fit_rank"):  # the LP solvers do not take it
        fn.fit(result, {"u": u, "v": v, "Q": truth(u, v)}, bases=Polynomial(3), method="minimax")
    fitted = fit_rank(result, {"u": u, "v": v, "Q": truth(u, v)}, bases=Polynomial(3))
    ut, vt = rng(20).uniform(0.05, 0.95, (2, 40))
    via_fit = fn.fit(aczel_all_unknown(), {"u": u, "v": v, "Q": truth(u, v)}, bases=Polynomial(3))
    np.testing.assert_allclose(via_fit.predict(u=ut, v=vt), truth(ut, vt), atol=1e-8)
    assert via_fit.diagnostics["rank_limited"]["rank"] == 2
    np.testing.assert_allclose(fitted.predict(u=ut, v=vt), truth(ut, vt), atol=1e-8)
    p, q = fitted._p_names, fitted._q_names
    points = fitted.diagnostics["rank_limited"]["gauge_points"]
    # the gauge p_k(s_l) = delta_kl makes q_l(t) = Q(s_l, t): an oracle independent of the fit
    assert fitted.rank_inputs == ("v", "u")  # the first input carries the p_k
    for k in range(2):
        np.testing.assert_allclose(fitted.function(p[k])(np.array(points)), np.eye(2)[k], atol=1e-9)
        np.testing.assert_allclose(fitted.function(q[k])(ut), truth(ut, points[k]), atol=1e-8)
    # the original functions come from the step's solutions: the sums still agree
    left = sum(fitted.function(f"a_{k}")(ut) * fitted.function(f"b_{k}")(vt) for k in range(2))
    np.testing.assert_allclose(left, truth(ut, vt), atol=1e-8)
    assert fitted.diagnostics["rank_limited"]["rank"] == 2


def test_rank_fit_refuses_data_of_lower_rank_and_other_models():
    from funcnets.learn.rank import fit_rank

    result = simplify(aczel_all_unknown())
    u, v = rng(21).uniform(0, 1, (2, 100))
    with pytest.raises(FitError, match="rank below 2"):
        fit_rank(result, {"u": u, "v": v, "Q": u * v}, bases=Polynomial(3))
    with pytest.raises(FitError, match="sum_k p_k"):
        fit_rank(exp_of_sum(), {"p": u, "q": v, "w": u}, bases=Polynomial(3))


def test_a_storing_unit_fed_to_a_known_doubling_is_learned():
    net = fn.Network("doubled")
    y, x = net.inputs("y", "x")
    g, f = net.function("g"), net.function("f")
    twice = net.function("twice", known=sympy.Lambda(T, 2 * T))
    s = net.unit("s", net.neuron(fn.SUM, net.neuron(f, x), net.neuron(g, y)))
    net.output("z", net.neuron(twice, s))
    x_, y_ = rng(22).uniform(-1, 1, (2, 80))
    fitted = fn.fit(net, {"x": x_, "y": y_, "z": 2 * (x_**2 + np.sin(1.0) * y_)}, bases=Polynomial(2))
    xt, yt = rng(23).uniform(-1, 1, (2, 20))
    np.testing.assert_allclose(fitted.predict(x=xt, y=yt), 2 * (xt**2 + np.sin(1.0) * yt), atol=1e-10)


def test_a_noisy_rank_limited_fit_minimizes_the_data_error():
    """On noisy data the truncated SVD is refined by alternating least squares: its residual
    equals that of a general optimizer over the rank-2 factors (an independent oracle)."""
    import scipy.optimize

    from funcnets.learn.rank import fit_rank

    result = simplify(aczel_all_unknown())
    r = rng(23)
    u, v = r.uniform(0, 1, (2, 400))
    truth = (1 + u**2) * v + (u - 2 * u**3) * (v**2 - 1)
    Q = truth + 0.05 * r.standard_normal(400)
    weights = r.integers(1, 4, 400).astype(float)
    fitted = fit_rank(result, {"u": u, "v": v, "Q": Q}, bases=Polynomial(3), weights=weights)
    info = fitted.diagnostics["rank_limited"]
    assert info["rss"] < info["rss_truncated"] and info["als_rounds"] >= 1
    residual = Q - fitted.predict(u=u, v=v)
    assert np.sum(weights * residual**2) == pytest.approx(info["rss"], rel=1e-9)
    # the oracle: least_squares over the factors (p on the first input, v), from the fit's own start
    Phi, Psi = np.vander(v, 4, increasing=True), np.vander(u, 4, increasing=True)
    B0, D0 = fitted.coefficients(fitted._p_names[0]), fitted.coefficients(fitted._q_names[0])
    start = np.r_[np.c_[B0, fitted.coefficients(fitted._p_names[1])].ravel(),
                  np.c_[D0, fitted.coefficients(fitted._q_names[1])].ravel()]
    start = start + 0.01 * r.standard_normal(start.size)  # perturbed: it must come back

    def residuals(x):
        B, D = x[:8].reshape(4, 2), x[8:].reshape(4, 2)
        return np.sqrt(weights) * (Q - np.sum((Phi @ B) * (Psi @ D), axis=1))

    oracle = scipy.optimize.least_squares(residuals, start, xtol=1e-14, ftol=1e-14, gtol=1e-14)
    assert info["rss"] == pytest.approx(2 * oracle.cost, rel=1e-6)  # the truncation alone: 170x more
