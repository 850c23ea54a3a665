"""The one rule that writes names and formulas in LaTeX (funcnets.network.mathtext).

Oracles: sympy's own LaTeX printer for formulas it can state, exact LaTeX of
small cases for the notations sympy has no object for (``f^-1``, sets of
members), and the LaTeX of the equations of the same derivation.
"""

import pickle

import pytest
import sympy

import funcnets as fn
from funcnets.network.mathtext import MathText, latex_math, latex_name

a, b, d, x0, u0, u1, alpha_k = sympy.symbols("a b d x_0 u_0 u_1 alpha_k")


@pytest.mark.parametrize("text, expr", [
    ("a != 0", sympy.Ne(a, 0)),
    ("x_0 > 0", sympy.Gt(x0, 0)),
    ("u_0 <= u_1", sympy.Le(u0, u1)),
    ("a**2", a**2),
    ("alpha_k", alpha_k),
    ("a = -sqrt(d)", sympy.Eq(a, -sympy.sqrt(d))),
])
def test_formulas_sympy_can_state_are_written_as_sympy_writes_them(text, expr):
    assert latex_math(text) == sympy.latex(expr)


@pytest.mark.parametrize("text, latex", [
    ("f^-1", "f^{-1}"),
    ("f*_k", "f^{*}_{k}"),
    ("{f_k : k = 0..79}", r"\{f_{k} : k = 0, \ldots, 79\}"),
    ("f(x_0) = a", "f(x_{0}) = a"),
    ("a*b", "a b"),
    ("f = cos(a t)", r"f = \cos(a t)"),
    ("A B^T = 0", "A B^{T} = 0"),
])
def test_notations_sympy_has_no_object_for(text, latex):
    assert latex_math(text) == latex


def test_an_unreadable_formula_is_refused_and_a_condition_then_keeps_it_as_text():
    with pytest.raises(ValueError, match="cannot write"):
        latex_math("a ~ b")
    cond = MathText("$a ~ b$ and $a != 0$")
    assert cond.latex() == r"a ~ b and $a \neq 0$"


def test_a_condition_reads_as_plain_text_and_keeps_its_formulas_when_copied():
    cond = MathText("fix $f(x_0) = a$ with $a != 0$")
    assert cond == "fix f(x_0) = a with a != 0" and repr(cond) == repr("fix f(x_0) = a with a != 0")
    again = pickle.loads(pickle.dumps(cond))
    assert isinstance(again, MathText) and again.marked == cond.marked


def test_names_in_conditions_are_the_names_of_the_equations():
    """f*_k in a condition is the f^{*}_{k} of the equation above it, the same for every name."""
    result = fn.simplify(fn.models.tensor_product_surface(79, 79))
    tex = result.to_latex()
    assert r"f^{*}_{k}\left(t\right)" in tex
    assert r"-- $\{f^{*}_{k} : k = 0, \ldots, 79\}$ linearly independent functions of $t$" in tex
    assert latex_name("f*_k") in tex.split("Conditions:")[0]
    tex = fn.simplify(fn.models.associative()).to_latex()
    assert r"(so $f^{-1}$ exists)" in tex and r"with $a \neq 0$" in tex
    assert "!=" not in tex and "^-1" not in tex
