"""fit on a tensor-product model: the structured path against dense oracles, with penalty and constraints."""

import numpy as np
import pytest
from scipy.interpolate import BSpline as SciBSpline

import funcnets as fn
from funcnets.bases import BSpline
from funcnets.errors import DataError, ParameterError, SingularSystemError
from funcnets.learn import fit
from funcnets.learn.constraints import CoefficientConstraints
from funcnets.learn.roughness import thin_plate_penalty


def rng(seed=0):
    return np.random.default_rng(seed)


def _surface_data(n=600, seed=7):
    s, t = rng(seed).random((2, n))
    P = np.column_stack([s, t, np.sin(2 * s) * np.cos(3 * t)])
    return {"s": s, "t": t, "P": P}


def dense_design(fitted_bases, s, t):
    Bs = fitted_bases["f"].design_matrix(s)
    Bt = fitted_bases["f*"].design_matrix(t)
    Bs = Bs.toarray() if hasattr(Bs, "toarray") else Bs
    Bt = Bt.toarray() if hasattr(Bt, "toarray") else Bt
    return (Bs[:, :, None] * Bt[:, None, :]).reshape(len(s), -1)


def fitted_bases(data, M=5, N=6):
    return {"f": BSpline(M).fitted(data["s"]), "f*": BSpline(N).fitted(data["t"])}


def test_tensor_fast_path_equals_the_dense_lstsq_oracle():
    net = fn.models.tensor_product_surface(4, 5)
    data = _surface_data()
    bases = fitted_bases(data)
    fast = fit(net, data, bases=bases)
    assert fast.diagnostics["solver"].startswith("tensor")
    A = dense_design(bases, data["s"], data["t"])
    ref = np.linalg.lstsq(A, data["P"], rcond=None)[0]
    np.testing.assert_allclose(fast.coefficients("P").reshape(30, 3), ref, atol=1e-10)
    r = data["P"] - A @ ref
    assert fast.training_errors["P"]["rmse"] == pytest.approx(np.sqrt(np.mean(r**2)), rel=1e-9)
    assert fast.training_errors["P"]["max"] == pytest.approx(np.abs(r).max(), rel=1e-9)
    s, t = rng(8).random((2, 50))  # x = s and y = t are reproduced exactly by the tensor B-splines
    np.testing.assert_allclose(fast.predict(s=s, t=t)[:, :2], np.column_stack([s, t]), atol=1e-12)


def test_tensor_grid_solve_equals_the_grid_normal_equations():
    net = fn.models.tensor_product_surface(3, 3)
    s, t = np.linspace(0, 1, 12), np.linspace(0, 1, 9)
    Z = np.sin(s)[:, None] * np.exp(t)[None, :]
    qr = fit(net, {"s": s, "t": t, "P": Z}, bases=BSpline(4), grid=True)
    normal = fit(net, {"s": s, "t": t, "P": Z}, bases=BSpline(4), grid=True, penalty=0.0)
    assert qr.diagnostics["solver"] in ("tensor-grid-qr", "tensor-grid-cholesky")
    assert "penalty" in normal.diagnostics["solver"]
    np.testing.assert_allclose(qr.coefficients("P"), normal.coefficients("P"), atol=1e-10)
    S, T = np.meshgrid(s, t, indexing="ij")
    residual = Z.ravel() - qr.predict(s=S.ravel(), t=T.ravel()).ravel()
    assert qr.training_errors["P"]["max"] == pytest.approx(np.abs(residual).max(), rel=1e-9)


def test_penalized_tensor_fit_equals_the_dense_thin_plate_oracle():
    net = fn.models.tensor_product_surface(6, 6)
    data = _surface_data(400)
    data["P"] = data["P"] + 0.05 * rng(3).standard_normal(data["P"].shape)
    bases = fitted_bases(data, 7, 7)
    fitted = fit(net, data, bases=bases, penalty=1e-3)
    A = dense_design(bases, data["s"], data["t"])
    P = thin_plate_penalty(bases["f"], bases["f*"]).toarray()
    ref = np.linalg.solve(A.T @ A + 1e-3 * P, A.T @ data["P"])
    np.testing.assert_allclose(fitted.coefficients("P").reshape(49, 3), ref, atol=1e-10)
    assert fitted.diagnostics["penalty"] == 1e-3
    assert 3 < fitted.diagnostics["edf"] < 49


def test_gcv_on_the_tensor_path_reports_its_choice_and_curve():
    net = fn.models.tensor_product_surface(9, 9)
    data = _surface_data(800)
    data["P"] = data["P"][:, 2] + 0.1 * rng(4).standard_normal(800)
    fitted = fit(net, data, bases=BSpline(10), penalty="gcv")
    d = fitted.diagnostics
    assert d["penalty"] > 0 and d["gcv"] > 0 and 3 <= d["edf"] < 100
    curve = d["gcv_curve"]
    finite = [v for v in curve["scores"] if v is not None]
    assert len(curve["weights"]) == len(curve["scores"]) and d["gcv"] <= min(finite) * (1 + 1e-9)


def test_thin_plate_penalty_equals_numerical_quadrature():
    f, g = BSpline(6, domain=(0, 1)), BSpline(5, degree=2, domain=(0, 1))
    P = thin_plate_penalty(f, g).toarray()
    C = rng(1).standard_normal((6, 5))
    spline_s = SciBSpline(f.knots, np.eye(6), 3)
    spline_t = SciBSpline(g.knots, np.eye(5), 2)
    nodes, weights = np.polynomial.legendre.leggauss(8)
    spans = np.linspace(0, 1, 4)  # both families break at 1/3 and 2/3: exact per span
    x = np.concatenate([a + (b - a) * 0.5 * (nodes + 1) for a, b in zip(spans[:-1], spans[1:])])
    w = np.concatenate([(b - a) * 0.5 * weights for a, b in zip(spans[:-1], spans[1:])])
    D = {k: (spline_s.derivative(k)(x) if k else spline_s(x)) for k in range(3)}
    E = {k: (spline_t.derivative(k)(x) if k else spline_t(x)) for k in range(3)}

    def part(a, b):  # d^a/ds^a d^b/dt^b S on the tensor quadrature grid
        return D[a] @ C @ E[b].T

    energy = np.einsum("a,b,ab->", w, w, part(2, 0) ** 2 + 2 * part(1, 1) ** 2 + part(0, 2) ** 2)
    assert float(C.ravel() @ P @ C.ravel()) == pytest.approx(energy, rel=1e-10)


def test_equation_constraints_on_the_tensor_path_equal_the_kkt_oracle():
    net = fn.models.tensor_product_surface(4, 4)
    data = _surface_data(300)
    data["P"] = data["P"][:, 2]
    bases = fitted_bases(data, 5, 5)
    fitted = fit(net, data, bases=bases, constraints=["P_0_0 - 1", "P_4_4 + P_0_4 - 2"])
    assert fitted.diagnostics["solver"].startswith("tensor") and fitted.diagnostics["n_constraints"] == 2
    A = dense_design(bases, data["s"], data["t"])
    C = np.zeros((2, 25))
    C[0, 0] = 1
    C[1, 24] = C[1, 4] = 1
    kkt = np.block([[A.T @ A, C.T], [C, np.zeros((2, 2))]])
    ref = np.linalg.solve(kkt, np.r_[A.T @ data["P"], 1.0, 2.0])[:25]
    np.testing.assert_allclose(fitted.coefficients("P").ravel(), ref, atol=1e-9)


def test_coefficient_constraints_hold_vector_values_exactly():
    net = fn.simplify(fn.models.tensor_product_surface(5, 5))
    data = _surface_data(500)
    row = np.zeros((6, 36))
    row[np.arange(6), np.arange(6)] = 1.0  # the first row of the control net
    values = np.column_stack([np.zeros(6), np.linspace(0, 1, 6), np.zeros(6)])
    fitted = fit(net, data, bases=BSpline(6), constraints=CoefficientConstraints(row, values))
    np.testing.assert_allclose(fitted.coefficients("P")[0], values, atol=1e-10)


def test_coefficient_constraints_are_checked():
    net = fn.simplify(fn.models.tensor_product_surface(2, 2))
    data = _surface_data(200)
    quadratic = BSpline(3, degree=2)
    with pytest.raises(DataError, match="does not have"):
        fit(net, data, bases=quadratic, constraints=CoefficientConstraints([[1.0]], [0.0], constants=["Q_0_0"]))
    with pytest.raises(DataError, match="value columns"):
        fit(net, data, bases=quadratic, constraints=CoefficientConstraints(np.eye(9)[:2], np.zeros((2, 2))))
    additive = fn.models.additive(2)
    with pytest.raises(ParameterError, match="tensor-product"):
        fit(additive, {"x0": np.ones(3), "x1": np.ones(3), "z": np.ones(3)}, bases=quadratic,
            constraints=CoefficientConstraints([[1.0]], [0.0]))


def test_a_penalty_fills_a_hole_and_keeps_a_plane():
    net = fn.models.tensor_product_surface(19, 19)
    s, t = rng(5).random((2, 4000))
    keep = (s - 0.5) ** 2 + (t - 0.5) ** 2 > 0.06
    s, t = s[keep], t[keep]
    z = 1 + 2 * s - 3 * t
    with pytest.raises(SingularSystemError):
        fit(net, {"s": s, "t": t, "P": z}, bases=BSpline(20, domain=(0, 1)))
    fitted = fit(net, {"s": s, "t": t, "P": z}, bases=BSpline(20, domain=(0, 1)), penalty="gcv")
    g = np.linspace(0, 1, 11)
    S, T = np.meshgrid(g, g, indexing="ij")
    np.testing.assert_allclose(fitted.predict(s=S.ravel(), t=T.ravel()).ravel(), 1 + 2 * S.ravel() - 3 * T.ravel(),
                               atol=1e-8)


def test_too_few_points_for_the_penalty_null_space_is_an_error():
    net = fn.models.tensor_product_surface(3, 3)
    s = np.array([0.1, 0.5, 0.9])
    with pytest.raises(SingularSystemError, match="plane|determine"):
        fit(net, {"s": s, "t": s, "P": s}, bases=BSpline(4, domain=(0, 1)), penalty=1.0)
