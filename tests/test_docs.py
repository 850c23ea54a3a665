"""The docs' code runs: every ```python block of docs/**/*.md, and the docstring examples."""

import doctest
import importlib
import pkgutil
import re
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

import funcnets  # noqa: E402

DOCS = Path(__file__).resolve().parent.parent / "docs"
BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)
PAGES = sorted(p for p in DOCS.rglob("*.md"))


def _modules():
    for info in pkgutil.walk_packages(funcnets.__path__, "funcnets."):
        if not info.name.endswith("__main__"):
            yield info.name


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(DOCS)) for p in PAGES])
def test_doc_page_code_runs(page, tmp_path, monkeypatch):
    blocks = BLOCK.findall(page.read_text(encoding="utf-8"))
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": f"docs_{page.stem}"}
    for i, code in enumerate(blocks):
        try:
            exec(compile(code, f"{page.name}[block {i}]", "exec"), namespace)
        except Exception as err:  # pragma: no cover - report which block failed
            raise AssertionError(f"{page.name}, python block {i} failed: {err!r}") from err
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.mark.parametrize("module", sorted(_modules()))
def test_docstring_examples(module, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    mod = importlib.import_module(module)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in finder.find(mod, module):
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} docstring example(s) failed in {module}"
