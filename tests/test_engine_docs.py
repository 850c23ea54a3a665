"""docs/catalogue.md is generated from the registry (issue 13, item 7)."""

from pathlib import Path

from funcnets.learn.catalogue import learned, render_catalogue
from funcnets.simplify import REGISTRY, get

CATALOGUE = Path(__file__).resolve().parent.parent / "docs" / "catalogue.md"


def test_the_catalogue_is_what_the_registry_gives():
    assert CATALOGUE.read_text(encoding="utf-8") == render_catalogue(), (
        "regenerate with: python -m funcnets.learn.catalogue docs/catalogue.md")


def test_every_theorem_has_a_row_and_a_page_link():
    text = CATALOGUE.read_text(encoding="utf-8")
    for theorem in REGISTRY:
        assert f"| [`{theorem.name}`](theory/{theorem.name}.md) |" in text


def test_what_fit_learns_is_read_from_the_linear_form():
    assert learned(get("associativity")).endswith("(implicit in f)")
    assert "log(abs(d))" in learned(get("pexider_exponential"))
    assert learned(get("cauchy_additive")) == "linear least squares: z = c*x + c*y"
