"""Rich display in notebooks (funcnets.display), asked for the way IPython asks for it.

Every check goes through ``IPython.core.formatters.DisplayFormatter().format``,
which calls the objects' ``_repr_*_`` methods as a notebook does.
"""

import subprocess
import sys
import warnings
from html.parser import HTMLParser

import numpy as np
import pytest
import sympy
from IPython.core.formatters import DisplayFormatter

import funcnets as fn
from funcnets import display
from funcnets.bases import BSpline, Polynomial
from funcnets.learn import FittedNetwork
from funcnets.network import Network
from funcnets.simplify.tensor import TensorSolutions

SVG, PNG, LATEX, MARKDOWN, HTML = "image/svg+xml", "image/png", "text/latex", "text/markdown", "text/html"


def shown(obj, **kwargs):
    """The mime bundle IPython makes of ``obj`` (its format dict)."""
    data, _ = DisplayFormatter().format(obj, **kwargs)
    return data


class _Cells(HTMLParser):
    """The texts of an HTML page's table cells and captions, in order."""

    def __init__(self):
        super().__init__()
        self.cells, self._open = [], False

    def handle_starttag(self, tag, attrs):
        self._open = tag in ("td", "th", "caption")
        if self._open:
            self.cells.append("")

    def handle_endtag(self, tag):
        self._open = False

    def handle_data(self, data):
        if self._open:
            self.cells[-1] += data


def cells(page):
    parser = _Cells()
    parser.feed(page)
    return parser.cells


def _raise_unless_indexed(method):
    def guarded(self, indexed=False):
        if not indexed:
            raise AssertionError(f"display wrote out {method.__name__}() of a large network")
        return method(self, indexed)

    return guarded


@pytest.fixture
def only_indexed(monkeypatch):
    """A call that makes written-out equations, expressions, tensor solutions or ``Sum.doit()`` fail."""

    def refuse(*args, **kwargs):
        raise AssertionError("display wrote out a family-level object member by member")

    def arm():
        monkeypatch.setattr(Network, "equations", _raise_unless_indexed(Network.equations))
        monkeypatch.setattr(Network, "expressions", _raise_unless_indexed(Network.expressions))
        monkeypatch.setattr(TensorSolutions, "__getitem__", refuse)
        monkeypatch.setattr(TensorSolutions, "__iter__", refuse)
        monkeypatch.setattr(sympy.Sum, "doit", refuse)

    return arm


@pytest.fixture(scope="module")
def additive_fit():
    rng = np.random.default_rng(0)
    x1, x2 = rng.random(50), rng.random(50)
    data = {"x_1": x1, "x_2": x2, "z": x1**2 + 3 * x2}
    return fn.fit(fn.models.additive(2), data, bases=Polynomial(2), constraints=["f_2(0)"])


@pytest.fixture(scope="module")
def tensor_fit():
    u = np.linspace(0, 1, 40)
    s, t = (a.ravel() for a in np.meshgrid(u, u, indexing="ij"))
    net = fn.simplify(fn.models.tensor_product_surface(9, 9))
    return fn.fit(net, {"s": s, "t": t, "P": np.sin(3 * s) * np.cos(2 * t)},
                  bases={"f": BSpline(10, domain=(0, 1)), "f*": BSpline(10, domain=(0, 1))})


# ------------------------------------------------------------------ import
def test_import_funcnets_does_not_import_ipython():
    code = ("import sys, funcnets; assert 'IPython' not in sys.modules, 'funcnets'; "
            "import funcnets.display; assert 'IPython' not in sys.modules, 'funcnets.display'")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


# ----------------------------------------------------------------- Network
def test_network_shows_its_drawing_and_its_equations():
    net = fn.models.associative()
    data = shown(net)
    assert "<svg" in data[SVG]
    assert data[LATEX] == display.network_latex(net)
    (eq,) = net.equations()
    assert sympy.latex(eq.lhs) in data[LATEX] and sympy.latex(eq.rhs) in data[LATEX]
    assert data[MARKDOWN].startswith("![") and "data:image/svg+xml;base64," in data[MARKDOWN]
    assert data[MARKDOWN].endswith(data[LATEX])


def test_network_without_equations_shows_its_output_expressions():
    data = shown(fn.models.additive(2))
    assert r"z &= f_{1}{\left(x_{1} \right)} + f_{2}{\left(x_{2} \right)}" in data[LATEX]


def test_network_being_built_shows_what_it_has_and_does_not_warn():
    net = fn.Network("being built")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert set(shown(net)) == {"text/plain"}
        x, _ = net.inputs("x", "y")
        net.neuron(net.function("f"), x)
        assert set(shown(net)) == {"text/plain", SVG, MARKDOWN}  # no output yet: no equations


def test_network_bundle_makes_only_the_types_asked_for(monkeypatch):
    def no_drawing(*args, **kwargs):
        raise AssertionError("drew a picture nobody asked for")

    monkeypatch.setattr(fn.display, "draw", no_drawing)
    data = shown(fn.models.associative(), include={LATEX})
    assert set(data) == {LATEX}


@pytest.mark.parametrize("simplified", [False, True], ids=["Fig. 1", "Fig. 2"])
def test_large_network_is_shown_at_family_level(only_indexed, simplified):
    net = fn.models.tensor_product_surface(79, 79)
    net = fn.simplify(net).network if simplified else net
    only_indexed()
    data = shown(net)
    assert {SVG, LATEX, MARKDOWN} <= set(data)
    assert r"\sum_{k=0}^{79}" in data[LATEX] or r"0 \leq i \leq 79" in data[LATEX]
    assert len(data[LATEX]) < 500


# ---------------------------------------------------------- Simplification
def test_simplification_shows_its_derivation():
    result = fn.simplify(fn.models.associative())
    data = shown(result)
    assert data[LATEX] == result.to_latex()
    markdown = data[MARKDOWN]
    step = result.steps[0]
    for piece in ("associativity", "Equation", "General solution", "Conditions", "Uniqueness constraints"):
        assert piece in markdown
    lam = step.solution["F"]
    assert f"$$ {sympy.latex(sympy.Function('F')(*lam.variables))} = {sympy.latex(lam.expr)} $$" in markdown
    assert markdown.count("$$") % 2 == 0


def test_small_tensor_simplification_writes_its_solutions_out():
    markdown = shown(fn.simplify(fn.models.tensor_product_surface(2, 2)))[MARKDOWN]
    assert r"\alpha_{2}{\left(s \right)} =" in markdown and r"\beta_{0}{\left(t \right)} =" in markdown


def test_large_simplification_is_shown_at_family_level(only_indexed):
    result = fn.simplify(fn.models.tensor_product_surface(79, 79))
    only_indexed()
    data = shown(result)
    for text in (data[MARKDOWN], data[LATEX]):
        assert r"\alpha_{k}{\left(s \right)} = \sum_{i=0}^{79}" in text
        assert r"\beta_{k}{\left(t \right)} = \sum_{j=0}^{79}" in text
        assert r"0 \leq i \leq 79" in text  # the result, one double Sum
        assert "P_{0 0}" not in text and "P_0_0" not in text


# ----------------------------------------------------------- FittedNetwork
def test_fitted_network_shows_a_summary_table(additive_fit, monkeypatch):
    monkeypatch.setattr(FittedNetwork, "functions", property(lambda self: 1 / 0))  # slow for splines
    data = shown(additive_fit)
    page = data[HTML]
    texts = cells(page)
    assert {"f_1", "f_2", "z"} <= set(texts)
    for value in additive_fit.training_errors["z"].values():
        assert f"{value:.4g}" in texts
    diagnostics = additive_fit.diagnostics
    assert diagnostics["method"] in texts and f"{diagnostics['condition']:.4g}" in texts
    assert f"{diagnostics['rank']} of {diagnostics['n_free']}" in texts


def test_summary_text_holds_the_cells_of_the_html_table(additive_fit, tensor_fit):
    for fitted in (additive_fit, tensor_fit):
        text = fitted.summary()
        assert isinstance(text, str) and repr(text) == text
        missing = [c for c in cells(fitted._repr_html_()) if c not in text]
        assert not missing


def test_summary_of_a_tensor_model_gives_the_shape_and_range_of_its_coefficients(tensor_fit):
    text = tensor_fit.summary()
    P = tensor_fit.coefficients("P")
    assert f"10 x 10 values in [{P.min():.4g}, {P.max():.4g}]" in text
    assert "P_0_0" not in text and len(text.splitlines()) < 40


def test_summary_keeps_few_coefficients_and_lists_the_constants():
    rng = np.random.default_rng(1)
    x, y, w = rng.random((3, 200)) + 0.5
    fitted = fn.fit(fn.models.associative(), {"x": x, "y": y, "w": w, "u": x + y + w},
                    bases=Polynomial(3))
    text = fitted.summary()
    coef = fitted.coefficients("f")
    assert "[" + ", ".join(f"{c:.4g}" for c in coef) + "]" in text
    assert "Gauge:" in text


# ---------------------------------------------------------- BSplineSurface
def test_surface_shows_a_picture_and_its_size_degree_and_errors():
    u = np.linspace(0, 1, 20)
    S, T = np.meshgrid(u, u, indexing="ij")
    surf = fn.surface.fit_surface(np.stack([S, T, S * T**2], axis=-1), params="uniform", size=(5, 6))
    data = shown(surf)
    assert data[PNG][:8] == b"\x89PNG\r\n\x1a\n"
    texts = cells(data[HTML])
    assert {"5 x 6 control points", "(3, 3)", f"{surf.metadata['rms_error']:.4g}",
            f"{surf.metadata['max_error']:.4g}"} <= set(texts)
    assert "data:image/png;base64," in data[HTML]
    assert set(shown(surf, include={HTML})) == {HTML}


def test_the_latex_of_large_families_uses_greek_letters_stars_and_indexed_conditions():
    import re

    import funcnets as fn

    result = fn.simplify(fn.models.tensor_product_surface(79, 79))
    for text in (result.to_latex(), result._repr_markdown_()):
        assert r"\alpha_{k}\left(s\right)" in text and r"\beta_{k}\left(t\right)" in text
        assert r"f^{*}_{k}\left(t\right)" in text and r"f^{*}_{j}\left(t\right)" in text
        assert not re.search(r"(?<!\\)\b(alpha|beta)_\{", text) and "f*_{" not in text
        assert "f\\_79" not in text and "f\\_10, f" not in text  # no member written out, none in string order
    conditions = [line for line in result.to_latex().splitlines() if "linearly independent" in line]
    assert r"$\{f_{k} : k = 0, \ldots, 79\}$ linearly independent functions of $s$" in conditions[-2]
    assert r"$\{f^{*}_{k} : k = 0, \ldots, 79\}$ linearly independent functions of $t$" in conditions[-1]
    markdown = [line for line in result._repr_markdown_().splitlines() if "linearly independent" in line]
    assert markdown[-1] == r"- $\{f^{*}_{k} : k = 0, \ldots, 79\}$ linearly independent functions of $t$"
    assert "{f*_k : k = 0..79} linearly independent functions of t" in str(result)  # plain text stays plain
    small = fn.simplify(fn.models.tensor_product_surface(2, 2)).to_latex()
    assert r"$\{f_{0}, f_{1}, f_{2}\}$ linearly independent functions of $s$" in small  # small families written out
