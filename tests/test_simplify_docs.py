"""The theory pages are generated from, and checked against, the registry.

Every registered theorem has docs/theory/<name>.md, exactly what
``render_page`` gives (so equation, solution, conditions and reference match
the class docstring), with its before / after pictures on disk; there is no
page for a theorem that is not registered; docs/simplify.md links every page.
Regenerate with ``python docs/theory/theory_pages.py docs/theory``.
"""

import importlib.util
import re
from pathlib import Path

import pytest

from funcnets.simplify import REGISTRY

THEORY = Path(__file__).resolve().parent.parent / "docs" / "theory"
HINT = "regenerate with: python docs/theory/theory_pages.py docs/theory"


def _generator():
    spec = importlib.util.spec_from_file_location("docs_theory_pages", THEORY / "theory_pages.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_PAGES = _generator()
page_name, render_index, render_page = _PAGES.page_name, _PAGES.render_index, _PAGES.render_page


@pytest.mark.parametrize("theorem", REGISTRY, ids=lambda t: t.name)
def test_every_registered_theorem_has_its_generated_page(theorem):
    page = THEORY / page_name(theorem)
    assert page.is_file(), f"no theory page for {theorem.name}; {HINT}"
    assert page.read_text(encoding="utf-8") == render_page(theorem), f"{page.name} is stale; {HINT}"
    for picture in re.findall(r"\]\((img/[^)]+)\)", page.read_text(encoding="utf-8")):
        assert (THEORY / picture).is_file(), f"{picture} is missing; {HINT}"


def test_index_and_no_orphan_pages():
    assert (THEORY / "index.md").read_text(encoding="utf-8") == render_index(), HINT
    expected = {page_name(t) for t in REGISTRY} | {"index.md"}
    assert {p.name for p in THEORY.glob("*.md")} == expected


def test_user_guide_links_every_theory_page():
    guide = (THEORY.parent / "simplify.md").read_text(encoding="utf-8")
    for theorem in REGISTRY:
        assert f"(theory/{page_name(theorem)})" in guide, f"docs/simplify.md does not list {theorem.name}"
