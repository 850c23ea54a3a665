"""Tests of funcnets.bases: one contract for every registered family, then family specifics.

Oracles: sympy (symbolic forms, derivatives, integrals), a naive Cox-de Boor
recursion for B-splines, and exact polynomial reproduction.
"""

import numpy as np
import pytest
import scipy.sparse as sp
import sympy

from funcnets import bases
from funcnets.bases import BSpline, Custom, Exponential, Fourier, Polynomial
from funcnets.errors import BasisError, DataError, FileFormatError, NotFittedError, ParameterError

FAMILIES = sorted(bases.FAMILIES)
X = sympy.Symbol("x")


def _fitted(family):
    rng = np.random.default_rng(3)
    train = np.concatenate([[0.2, 1.7], rng.uniform(0.2, 1.7, 200)])
    return bases.FAMILIES[family].example().fitted(train)


def _sympy_matrix(exprs, x, order=0):
    funcs = [sympy.lambdify(X, sympy.diff(e, X, order) if order else e, "mpmath") for e in exprs]
    return np.array([[float(f(v)) for f in funcs] for v in x])


# -- the contract, for every family ---------------------------------------------------
@pytest.mark.parametrize("family", FAMILIES)
def test_design_matrix_matches_symbolic_form(family):
    basis = _fitted(family)
    x = np.linspace(0.25, 1.65, 9)
    matrix = basis.design_matrix(x)
    dense = matrix.toarray() if sp.issparse(matrix) else matrix
    assert dense.shape == (9, basis.n_basis)
    np.testing.assert_allclose(dense, _sympy_matrix(basis.symbolic(X), x), atol=1e-12, rtol=1e-10)


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("order", [1, 2])
def test_derivative_matrix_matches_sympy_diff(family, order):
    basis = _fitted(family)
    x = np.linspace(0.26, 1.64, 7)
    expected = _sympy_matrix(basis.symbolic(X), x, order)
    np.testing.assert_allclose(basis.derivative_matrix(x, order), expected, atol=1e-9, rtol=1e-8)


@pytest.mark.parametrize("family", FAMILIES)
def test_fitted_learns_domain_and_is_idempotent(family):
    basis = _fitted(family)
    assert basis.is_fitted and basis.domain == (0.2, 1.7)
    inside = np.array([0.5, 1.0])
    again = basis.fitted(np.array([5.0, 6.0]) if basis.extrapolates else inside)
    assert again.domain == basis.domain and again == basis
    if not basis.extrapolates:  # tangent lines beyond the domain are for prediction, not for fitting
        with pytest.raises(DataError, match=r"is defined on \[0.2, 1.7\] but the training values reach"):
            basis.fitted(np.array([5.0, 6.0]))
    assert bases.FAMILIES[family].example().domain is None  # fitted() returned a copy


@pytest.mark.parametrize("family", FAMILIES)
def test_to_dict_round_trip_keeps_the_functions(family):
    basis = _fitted(family)
    rebuilt = bases.from_dict(basis.to_dict())
    x = np.linspace(0.2, 1.7, 11)
    a, b = basis.design_matrix(x), rebuilt.design_matrix(x)
    a = a.toarray() if sp.issparse(a) else a
    b = b.toarray() if sp.issparse(b) else b
    np.testing.assert_array_equal(a, b)
    assert rebuilt == basis


@pytest.mark.parametrize("family", FAMILIES)
def test_penalty_is_symmetric_positive_semidefinite(family):
    K = _fitted(family).penalty(2)
    np.testing.assert_allclose(K, K.T, atol=1e-9 * max(1.0, np.abs(K).max()))
    assert np.linalg.eigvalsh(K).min() >= -1e-8 * max(1.0, np.abs(K).max())


@pytest.mark.parametrize("family", FAMILIES)
def test_evaluate_rejects_wrong_coefficient_count(family):
    basis = _fitted(family)
    with pytest.raises(ParameterError, match="must have"):
        basis.evaluate(np.zeros(basis.n_basis + 1), np.array([0.5]))


@pytest.mark.parametrize("family", FAMILIES)
def test_non_finite_and_2d_values_are_data_errors(family):
    basis = _fitted(family)
    with pytest.raises(DataError, match="non-finite"):
        basis.design_matrix(np.array([0.5, np.nan]))
    with pytest.raises(DataError, match="shape"):
        basis.design_matrix(np.ones((2, 2)))


def test_from_dict_rejects_unknown_family():
    with pytest.raises(FileFormatError, match="family"):
        bases.from_dict({"family": "wavelet"})


# -- Polynomial --------------------------------------------------------------------------
def test_polynomial_penalty_equals_integral_of_squared_second_derivative():
    basis = Polynomial(4, domain=(-1.0, 2.0))
    a = np.array([0.3, -1.0, 2.0, 0.5, -0.25])
    f = sum(c * X**k for k, c in enumerate(a))
    exact = float(sympy.integrate(sympy.diff(f, X, 2) ** 2, (X, -1, 2)))
    assert a @ basis.penalty(2) @ a == pytest.approx(exact, rel=1e-12)


def test_polynomial_without_constant():
    assert Polynomial(2, constant=False).symbolic(X) == [X, X**2]
    np.testing.assert_array_equal(Polynomial(2, constant=False).design_matrix([3.0]), [[3.0, 9.0]])


def test_polynomial_parameter_errors_use_the_standard_format():
    with pytest.raises(ParameterError, match=r"The 'degree' parameter of Polynomial must be an int >= 0\. Got -1 instead\."):
        Polynomial(-1)


# -- Fourier / Exponential / Custom --------------------------------------------------------
def test_fourier_is_periodic_on_its_domain():
    basis = Fourier(3, domain=(1.0, 3.0))
    np.testing.assert_allclose(basis.design_matrix([1.0]), basis.design_matrix([3.0]), atol=1e-12)


def test_fourier_needs_a_domain_before_use():
    with pytest.raises(NotFittedError, match="domain"):
        Fourier(1).design_matrix([0.5])


def test_exponential_rejects_repeated_rates():
    with pytest.raises(ParameterError, match="distinct"):
        Exponential([1.0, 1.0])


def test_custom_infers_its_symbol_and_rejects_two():
    assert Custom(["t", "t**2"]).symbol == sympy.Symbol("t")
    with pytest.raises(ParameterError, match="symbol"):
        Custom(["x*y"])


# -- BSpline --------------------------------------------------------------------------
def _cox_de_boor(t, k, j, x):
    """Naive recursion for B_{j,k}(x) on knots t (right end of the domain included)."""
    if k == 0:
        last = t[j + 1] == t[-1] and t[j] < t[j + 1]
        return 1.0 if (t[j] <= x < t[j + 1]) or (last and x == t[-1]) else 0.0
    left = 0.0 if t[j + k] == t[j] else (x - t[j]) / (t[j + k] - t[j]) * _cox_de_boor(t, k - 1, j, x)
    right = 0.0 if t[j + k + 1] == t[j + 1] else (
        (t[j + k + 1] - x) / (t[j + k + 1] - t[j + 1]) * _cox_de_boor(t, k - 1, j + 1, x))
    return left + right


@pytest.mark.parametrize("degree", [0, 1, 2, 3, 5])
def test_bspline_design_matrix_matches_cox_de_boor(degree):
    basis = BSpline(degree + 4, degree=degree, domain=(0.0, 2.0))
    x = np.linspace(0.0, 2.0, 17)
    expected = np.array([[_cox_de_boor(basis.knots, degree, j, v) for j in range(basis.n_basis)] for v in x])
    matrix = basis.design_matrix(x)
    assert isinstance(matrix, sp.csr_array)
    np.testing.assert_allclose(matrix.toarray(), expected, atol=1e-13)


def test_bspline_uniform_knots_are_the_clamped_vector():
    basis = BSpline(6, degree=3, domain=(0.0, 1.0))
    np.testing.assert_allclose(basis.knots, [0, 0, 0, 0, 1 / 3, 2 / 3, 1, 1, 1, 1])


@pytest.mark.parametrize("knots", ["uniform", "quantile"])
def test_bspline_reproduces_polynomials_of_its_degree(knots):
    rng = np.random.default_rng(0)
    x = np.sort(np.concatenate([[-1.0, 2.0], rng.uniform(-1, 2, 300)]))
    y = 1.0 - 2.0 * x + 0.5 * x**2 + 0.25 * x**3
    basis = BSpline(9, degree=3, knots=knots).fitted(x)
    A = basis.design_matrix(x).toarray()
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    xt = np.linspace(-1, 2, 50)
    yt = 1.0 - 2.0 * xt + 0.5 * xt**2 + 0.25 * xt**3
    np.testing.assert_allclose(basis.evaluate(coef, xt), yt, atol=1e-12)


def test_bspline_quantile_knots_balance_the_data():
    rng = np.random.default_rng(1)
    x = rng.exponential(size=4000)
    basis = BSpline(8, degree=1, knots="quantile").fitted(x)
    interior = basis.knots[2:-2]
    counts = np.histogram(x, bins=np.concatenate([[x.min()], interior, [x.max()]]))[0]
    assert counts.min() > 0.9 * counts.max()


def test_bspline_explicit_knot_arrays():
    full = BSpline(5, degree=2, knots=[0, 0, 0, 0.3, 0.6, 1, 1, 1])
    assert full.domain == (0.0, 1.0) and full.is_fitted
    interior = BSpline(5, degree=2, knots=[0.3, 0.6]).fitted(np.array([0.0, 1.0]))
    np.testing.assert_array_equal(interior.knots, full.knots)
    with pytest.raises(ParameterError, match="length n_basis"):
        BSpline(5, degree=2, knots=[0.1, 0.2, 0.3])


def test_bspline_difference_penalty_annihilates_linear_coefficients():
    basis = BSpline(8, degree=3, domain=(0.0, 1.0))
    K = basis.penalty(2)
    np.testing.assert_allclose(K @ np.arange(8.0), 0.0, atol=1e-12)
    np.testing.assert_allclose(K @ np.ones(8), 0.0, atol=1e-12)
    assert np.linalg.matrix_rank(K) == 6


def test_bspline_coverage_error_names_spans_and_gives_scipys_advice():
    basis = BSpline(8, degree=1, domain=(0.0, 1.0))
    x = np.concatenate([np.linspace(0.0, 0.4, 20), np.linspace(0.75, 1.0, 20)])
    with pytest.raises(BasisError) as info:
        basis.check_coverage(x)
    message = str(info.value)
    assert "[0.4286, 0.5714)" in message and "[0.5714, 0.7143)" in message
    assert "Add data points in the unsupported knot intervals, remove or move knots, reduce the " \
           "spline degree, or shrink the fitting domain." in message
    basis.check_coverage(np.linspace(0, 1, 50))  # full coverage passes


def test_bspline_continues_by_its_tangent_lines():
    """Oracle: scipy's spline and its derivative at the ends, f(b) + (x - b) f'(b)."""
    import scipy.interpolate

    basis = BSpline(6, domain=(-1.0, 1.0)).fitted(np.linspace(-1, 1, 20))
    c = np.random.default_rng(0).normal(size=(6, 2))
    spline = scipy.interpolate.BSpline(basis.knots, c, 3)
    x = np.array([-4.0, -1.05, -1.0, 0.3, 1.0, 1.01, 1.2, 7.5])
    end = np.clip(x, -1, 1)
    expected = spline(end) + (x - end)[:, None] * spline(end, 1)
    np.testing.assert_allclose(basis.design_matrix(x) @ c, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(basis.derivative_matrix(x, 1) @ c, spline(end, 1), rtol=0, atol=1e-12)
    second = basis.derivative_matrix(x, 2) @ c
    np.testing.assert_array_equal(second[[0, 1, 5, 6, 7]], 0.0)  # a line beyond the ends
    np.testing.assert_allclose(second[[2, 3, 4]], spline(end[[2, 3, 4]], 2), rtol=1e-12, atol=1e-12)


def test_bspline_parameter_errors():
    with pytest.raises(ParameterError, match=r"The 'n_basis' parameter of BSpline must be an int >= 4\. Got 3 instead\."):
        BSpline(3, degree=3)
    with pytest.raises(ParameterError, match="'knots'"):
        BSpline(5, knots="periodic")
