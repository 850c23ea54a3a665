"""The classical equations of issue 26 (d'Alembert's, the quadratic, reproductive families)
and simplify's equation entry point, matching whatever the notation.

Fits are made as a new user would: the equation typed as text, ``fn.simplify`` on it,
``fn.fit`` on the result, checked against the true function on held-out points.
"""

import numpy as np
import pytest
import sympy
from sympy.core.function import AppliedUndef

import funcnets as fn
from funcnets.bases import Polynomial
from funcnets.simplify import REGISTRY, get
from funcnets.simplify.equation import equation_network

NEW = ("dalembert_equation", "quadratic_equation", "reproductive_family", "levi_civita_equation")


# ----------------------------------------------------------- notation independence
def _equations():
    """(theorem, equation) for every example that states one equation in unknown functions only."""
    cases = []
    for theorem in REGISTRY:
        for k, net in enumerate(theorem.examples()):
            equations = net.equations()
            if len(equations) == 1 and all(f.is_unknown for f in net.neural_functions.values()):
                cases.append(pytest.param(theorem, equations[0], id=f"{theorem.name}-{k}"))
    return cases


def _renamed(equation, swap):
    """The equation with new names for its variables and functions, and its sides swapped."""
    symbols = sorted(equation.free_symbols, key=str)
    names = {s: sympy.Symbol(f"v{len(symbols) - k}") for k, s in enumerate(symbols)}  # reversed order
    renamed = equation.xreplace(names)
    functions = {a.func for a in renamed.atoms(AppliedUndef)}
    for k, func in enumerate(sorted(functions, key=str)):
        renamed = renamed.replace(func, sympy.Function(f"q{k}w"))
    return sympy.Eq(renamed.rhs, renamed.lhs, evaluate=False) if swap else renamed


@pytest.mark.parametrize("theorem, equation", _equations())
@pytest.mark.parametrize("swap", [False, True], ids=["sides", "swapped"])
def test_an_equation_typed_in_other_names_and_sides_is_solved_by_its_theorem(theorem, equation, swap):
    variant = _renamed(equation, swap)
    for typed in (variant, str(variant.lhs) + " = " + str(variant.rhs)):
        result = fn.simplify(typed)
        assert theorem.name in [s.theorem for s in result.steps], (typed, result.message)
        assert result.verify(n_points=20).ok


def test_the_new_theorems_have_equations_that_the_generated_test_covers():
    covered = {p.values[0].name for p in _equations()}
    assert set(NEW) <= covered


@pytest.mark.parametrize("text, theorem", [
    ("f(x + y) + f(x - y) = 2*f(x)*f(y)", "dalembert_equation"),
    ("2*h(q)*h(p) = h(q - p) + h(p + q)", "dalembert_equation"),
    ("(k(a + b) + k(a - b))/2 = k(a)*k(b)", "dalembert_equation"),
    ("f(x + y) = 2*f(x)*f(y) - f(x - y)", "dalembert_equation"),
    ("g(s + t) + g(t - s) == 2*g(t) + 2*g(s)", "quadratic_equation"),
    ("Eq(2*(f(u) + f(v)), f(u - v) + f(v + u))", "quadratic_equation"),
    ("Phi(s + t, x) = Phi(t, x)*Phi(s, x)", "reproductive_family"),
    ("F(y, b)*F(y, a) = F(y, a + b)", "reproductive_family"),
])
def test_typed_variants_of_the_new_equations(text, theorem):
    result = fn.simplify(text)
    assert [s.theorem for s in result.steps][0] == theorem
    assert result.verify(n_points=30).ok


@pytest.mark.parametrize("text", [
    "f(x + y) - f(x - y) = 2*f(x)*f(y)",   # a minus between the values
    "f(x + y) + f(x - y) = f(x)*f(y)",     # factor 1 (solved by 2 cos(a x), not registered)
    "f(x + y) + f(x - y) = 2*f(x)*g(y)",   # Wilson's equation
    "f(x + y) + f(x - y) = 2*f(x)*f(x)",   # one variable on the right
    "f(x + y) + f(x - y) = 2*f(x) + f(y)",  # not the quadratic equation
    "f(x + y) + f(x - y) = 2*f(x) + 2*f(y) + 1",
    "f(x + y) + f(x - y) + f(y) = 2*f(x)*f(y)",
    "F(x, s + t) = F(x, s) + F(x, t)",     # additive in the parameter
    "F(x, s*t) = F(x, s)*F(x, t)",
    "F(x, s + t) = F(x, s)*F(y, t)",
    "F(s, x + t) = F(s, x)*F(s, t)*F(s, s)",
])
def test_lookalikes_are_declined_with_the_equation_left_unsolved(text):
    result = fn.simplify(text)
    assert not result.simplified
    assert "No theorem of the registry applies" in result.message
    assert len(result.unsolved) == 1


@pytest.mark.parametrize("bad, fragment", [
    ("f(x) + 1", "has no '='"),
    ("f(x) = f(x)", "holds trivially"),
    ("x = y", "has no unknown function"),
    ("f(x) = f(x, y)", "with 2 arities"),
    ("f(x) = 1 = 2", "more than one '='"),
    ("f(x) = 1", "the constant side 1"),
    ("f(x) = tan(x)", "cannot be stated by a network"),
    ("f(x = 2", "cannot be read"),
    ("associative", "Got the name 'associative'"),
])
def test_what_is_not_a_functional_equation_is_refused_clearly(bad, fragment):
    with pytest.raises(fn.ParameterError, match=fragment.replace("(", r"\(")):
        fn.simplify(bad)


def test_the_equation_network_states_the_equation_and_simplify_caches_nothing_wrong():
    net = equation_network("f(b + a) + f(a - b) = 2*f(a)*f(b)")
    assert net.input_names == ("a", "b")
    x, y = sympy.symbols("a b")
    f = sympy.Function("f")
    (eq,) = net.equations()
    assert sympy.expand(eq.lhs - eq.rhs - (f(x + y) + f(x - y) - 2 * f(x) * f(y))) == 0
    first, second = fn.simplify("g(x + y) = g(x)*g(y)"), fn.simplify("g(x + y) = g(x) + g(y)")
    assert first.solutions["g"] != second.solutions["g"]


# ----------------------------------------------------------- solutions, checked by sympy
def test_the_general_solutions_satisfy_their_equations_by_substitution():
    x, y, s, t, b = sympy.symbols("x y s t b")
    g = sympy.Function("g")
    cos = fn.simplify("f(x + y) + f(x - y) = 2*f(x)*f(y)").solutions["f"]
    (frequency,) = cos.expr.free_symbols - set(cos.variables)
    hyperbolic = sympy.Lambda(cos.variables, cos.expr.subs(frequency, sympy.I * b))  # a = i b
    assert hyperbolic(x) == sympy.cosh(b * x)
    for branch in (cos, hyperbolic, sympy.Lambda(x, cos.expr.subs(frequency, 0))):  # f = 1 at a = 0
        residual = branch(x + y) + branch(x - y) - 2 * branch(x) * branch(y)
        assert sympy.simplify(sympy.expand_trig(residual.rewrite(sympy.exp))) == 0
    square = fn.simplify("f(x + y) + f(x - y) = 2*f(x) + 2*f(y)").solutions["f"]
    assert sympy.expand(square(x + y) + square(x - y) - 2 * square(x) - 2 * square(y)) == 0
    F = fn.simplify("F(x, s + t) = F(x, s)*F(x, t)").solutions["F"]
    assert sympy.simplify(F(x, s + t) - F(x, s) * F(x, t)) == 0
    assert F(x, s).has(g(x))


# ----------------------------------------------------------- fits, as a new user would
def _split(rng, n, columns, truth):
    values = dict(zip(columns, rng.uniform(-1, 1, (len(columns), n))))
    return values, truth(**values)


def _fit_and_check(text, truth, inputs, bases, noise, n=400):
    rng = np.random.default_rng(7)
    result = fn.simplify(text)
    train, z = _split(rng, n, inputs, truth)
    out = result.network.output_names[0]
    fitted = fn.fit(result, {**train, out: z + noise * rng.standard_normal(n)}, bases=bases)
    test, z_test = _split(rng, 300, inputs, truth)
    return fitted, float(np.max(np.abs(fitted.predict(**test) - z_test)))  # one output: an array


def test_quadratic_fit_exact_and_noisy():
    def truth(x, y):
        return 1.7 * (x + y) ** 2 + 1.7 * (x - y) ** 2

    fitted, error = _fit_and_check("f(x + y) + f(x - y) = 2*f(x) + 2*f(y)", truth, ("x", "y"),
                                   Polynomial(1), noise=0.0)
    assert error < 1e-8
    assert abs(float(fitted.coefficients("c")) - 1.7) < 1e-10
    noisy, error = _fit_and_check("f(x + y) + f(x - y) = 2*f(x) + 2*f(y)", truth, ("x", "y"),
                                  Polynomial(1), noise=0.05)
    assert error < 0.05  # one constant from 400 points: far inside the noise
    assert abs(float(noisy.coefficients("c")) - 1.7) < 0.02


def test_reproductive_family_fit_exact_and_noisy():
    """F(x, s) = exp(s (1 + x - x^2 / 2)): a rate g of degree 2, learned in log scale."""
    def truth(x, s, t):
        return np.exp((s + t) * (1 + x - 0.5 * x**2))

    text = "F(x, s + t) = F(x, s)*F(x, t)"
    fitted, error = _fit_and_check(text, truth, ("x", "s", "t"), Polynomial(2), noise=0.0)
    assert error < 1e-8
    assert abs(fitted.function("g")(0.5) - (1 + 0.5 - 0.125)) < 1e-8
    noisy, error = _fit_and_check(text, truth, ("x", "s", "t"), Polynomial(2), noise=0.01)
    assert error < 0.02
    grid = np.linspace(-1, 1, 21)
    assert np.max(np.abs(noisy.function("g")(grid) - (1 + grid - 0.5 * grid**2))) < 0.05


def test_dalembert_fit_exact_and_noisy_learns_the_frequency():
    """z = f(x + y) + f(x - y) with f = cos(1.3 u): the frequency a by variable projection (nothing
    linear is left); a and -a fit the same, a > 0 is reported and the other offered."""
    def truth(x, y):
        return np.cos(1.3 * (x + y)) + np.cos(1.3 * (x - y))

    text = "f(x + y) + f(x - y) = 2*f(x)*f(y)"
    fitted, error = _fit_and_check(text, truth, ("x", "y"), Polynomial(1), noise=0.0)
    assert error < 1e-8
    assert abs(float(fitted.coefficients("a")) - 1.3) < 1e-10
    assert "negatives fit the same" in fitted.diagnostics["projected"]["sign"]
    grid = np.linspace(-1, 1, 21)
    assert np.max(np.abs(fitted.function("f")(grid) - np.cos(1.3 * grid))) < 1e-10
    noisy, error = _fit_and_check(text, truth, ("x", "y"), Polynomial(1), noise=0.02)
    assert error < 0.02  # one constant from 400 points: inside the noise
    assert abs(float(noisy.coefficients("a")) - 1.3) < 0.01


# d'Alembert's other branches (cosh, 1, 0) are fitted and chosen by the data: tests/test_branches.py.


def test_the_new_theorems_come_before_the_step_4_theorems():
    names = [t.name for t in REGISTRY]
    for name in NEW:
        assert get(name).step == 3 and names.index(name) < names.index("additive_uniqueness")


def test_a_function_of_three_variables_split_into_a_sum_fits_exact_and_noisy_data():
    """F(x, y, w) = G(x) + H(y) + K(w) typed as an equation: F is learned through G, H, K."""
    def truth(x, y, w):
        return x**2 + (y**3 - y) + 2 * w

    text = "F(x, y, w) = G(x) + H(y) + K(w)"
    assert [s.theorem for s in fn.simplify(text).steps] == ["additive_split", "additive_uniqueness"]
    fitted, error = _fit_and_check(text, truth, ("x", "y", "w"), Polynomial(3), noise=0.0)
    assert error < 1e-8
    F = fitted.function("F")
    assert abs(F(0.3, -0.2, 0.7) - truth(0.3, -0.2, 0.7)) < 1e-8
    noisy, error = _fit_and_check(text, truth, ("x", "y", "w"), Polynomial(3), noise=0.02)
    assert error < 0.03


# ----------------------------------------------------------- any bracketing of four or more inputs
BRACKETED = "F(G(x1, x2), H(x3, x4)) = K(L(x1, M(x2, x3)), x4)"


def _norm(*xs):
    return np.sqrt(sum(x**2 for x in xs))  # k^-1(f_1 + ... + f_4) with k(z) = z^2, f_i(x) = x^2


def test_two_bracketings_without_a_common_grouping_fit_exact_and_noisy_data():
    result = fn.simplify(BRACKETED)
    assert result.steps[0].theorem == "bracketed_associativity"
    rng = np.random.default_rng(11)
    names = ("x1", "x2", "x3", "x4")
    train = dict(zip(names, rng.uniform(0.2, 1.0, (4, 400))))
    held = dict(zip(names, rng.uniform(0.25, 0.95, (4, 100))))
    exact = fn.fit(result, {**train, "z": _norm(*train.values())}, bases=Polynomial(2))
    assert np.max(np.abs(exact.predict(**held) - _norm(*held.values()))) < 1e-8
    noise = 0.01
    z = _norm(*train.values()) + noise * rng.standard_normal(400)
    noisy = fn.fit(result, {**train, "z": z}, bases=Polynomial(2))
    assert np.sqrt(np.mean((noisy.predict(**held) - _norm(*held.values())) ** 2)) < noise


@pytest.mark.parametrize("text", [
    "F(G(x1, x2), H(x3, x4)) = K(L(M(x1, x2), x3), x4)",   # the grouping (x1, x2) in common
    "F(G(x1, x2), H(x3, x4)) = K(L(x1, M(x3, x2)), x4)",   # inputs in another order
    "F(G(x1, x2), H(x3, x4)) = K(G(x1, M(x2, x3)), x4)",   # a function in both trees
    "F(G(x1, x2), H(x3, x1)) = K(L(x1, M(x2, x3)), x1)",   # an input twice
])
def test_bracketings_that_are_not_irreducible_are_declined(text):
    result = fn.simplify(text)
    assert "bracketed_associativity" not in [s.theorem for s in result.steps]
    if result.simplified:
        assert result.verify(n_points=20).ok
