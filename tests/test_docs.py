"""The docs' code runs: every ```python block of README.md and docs/**/*.md, and the docstring examples.

Also: every funcnets path the theory pages name (``funcnets.simplify.aczel.AczelBilinear``)
imports, and every funcnets path and file that the layout pages (design.md, surface.md,
reproduction.md) name exists.
"""

import doctest
import importlib
import importlib.util
import pkgutil
import re
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

import funcnets  # noqa: E402

DOCS = Path(__file__).resolve().parent.parent / "docs"
README = DOCS.parent / "README.md"
BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)
PAGES = sorted(p for p in DOCS.rglob("*.md"))
THEORY_PAGES = sorted((DOCS / "theory").glob("*.md"))
#: A dotted funcnets path, looked for inside the `code spans` of a page.
DOTTED = re.compile(r"\bfuncnets(?:\.\w+)+")
CODE_SPAN = re.compile(r"`([^`\n]+)`")


def _modules():
    for info in pkgutil.walk_packages(funcnets.__path__, "funcnets."):
        if not info.name.endswith("__main__"):
            yield info.name


#: ``<!-- requires: OCP rasterio -->``: the page's code needs these optional modules (else skipped).
REQUIRES = re.compile(r"<!--\s*requires:\s*([\w. ]+?)\s*-->")


def _run_python_blocks(page, tmp_path, monkeypatch):
    """Run the ```python blocks of ``page`` in order, in one namespace, in ``tmp_path``.

    A page that declares ``<!-- requires: module ... -->`` (an optional extra) is
    skipped, by the module's name, where one of them is not installed.
    """
    text = page.read_text(encoding="utf-8")
    for declared in REQUIRES.findall(text):
        for module in declared.split():
            pytest.importorskip(module, reason=f"{page.name} needs the optional module {module}")
    blocks = BLOCK.findall(text)
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": f"docs_{page.stem}"}
    for i, code in enumerate(blocks):
        try:
            exec(compile(code, f"{page.name}[block {i}]", "exec"), namespace)
        except Exception as err:  # pragma: no cover - report which block failed
            raise AssertionError(f"{page.name}, python block {i} failed: {err!r}") from err
    import matplotlib.pyplot as plt

    plt.close("all")
    return blocks


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(DOCS)) for p in PAGES])
def test_doc_page_code_runs(page, tmp_path, monkeypatch):
    _run_python_blocks(page, tmp_path, monkeypatch)


def test_readme_code_runs(tmp_path, monkeypatch):
    blocks = _run_python_blocks(README, tmp_path, monkeypatch)
    assert blocks, "README.md has no ```python block to run"


@pytest.mark.parametrize("module", sorted(_modules()))
def test_docstring_examples(module, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    mod = importlib.import_module(module)
    if mod.__name__ != module:  # an old path naming a moved module: its examples run under its name
        pytest.skip(f"{module} is {mod.__name__}")
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in finder.find(mod, module):
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} docstring example(s) failed in {module}"


def _resolve(path):
    """The object ``path`` names, as ``from <module> import <name>`` (or the module itself)."""
    parts = path.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for attribute in parts[cut:]:
            obj = getattr(obj, attribute)
        return obj
    raise ModuleNotFoundError(path)


#: The pages that describe the layout: every funcnets path and every file they name exists.
LAYOUT_PAGES = [DOCS / name for name in ("design.md", "surface.md", "reproduction.md")]
#: A file a page names (``learn/tensor/_solve.py``, ``scipy/interpolate/_bsplines.py``); a name
#: that continues a path or a pattern (``../tools/x.py``, ``cli/*_args.py``) is not one.
FILE_PATH = re.compile(r"(?<![\w/.*])((?:[\w-]+/)*[\w-]+\.py)\b")


def _file_exists(path, files):
    """``path`` is a file of the checkout (or ends one), or one of an installed package it starts with."""
    if any(f == path or f.endswith(f"/{path}") for f in files):
        return True
    head, _, rest = path.partition("/")
    spec = importlib.util.find_spec(head) if rest and head.isidentifier() and head != "funcnets" else None
    return bool(spec and spec.submodule_search_locations
                and any((Path(d) / rest).is_file() for d in spec.submodule_search_locations))


@pytest.mark.parametrize("page", LAYOUT_PAGES, ids=[p.name for p in LAYOUT_PAGES])
def test_layout_pages_name_paths_that_exist(page):
    text = page.read_text(encoding="utf-8")
    files = {p.relative_to(DOCS.parent).as_posix() for p in DOCS.parent.rglob("*.py")}
    wrong = []
    for path in sorted(set(DOTTED.findall(text))):
        try:
            _resolve(path)
        except (ImportError, AttributeError):
            wrong.append(path)
    wrong += [path for path in sorted(set(FILE_PATH.findall(text))) if not _file_exists(path, files)]
    assert not wrong, f"{page.name} names paths that do not exist: {wrong}"


@pytest.mark.parametrize("page", THEORY_PAGES, ids=[p.name for p in THEORY_PAGES])
def test_theory_page_names_import_paths_that_work(page):
    text = page.read_text(encoding="utf-8")
    paths = sorted({p for span in CODE_SPAN.findall(text) for p in DOTTED.findall(span)})
    assert paths, f"{page.name} names no funcnets path"
    for path in paths:
        try:
            _resolve(path)
        except (ImportError, AttributeError) as err:
            raise AssertionError(f"{page.name} names {path}, which does not import: {err}") from err


def test_every_theorem_page_names_its_class():
    from funcnets.simplify import REGISTRY

    for theorem in REGISTRY:
        text = (DOCS / "theory" / f"{theorem.name}.md").read_text(encoding="utf-8")
        named = {_resolve(p) for span in CODE_SPAN.findall(text) for p in DOTTED.findall(span)}
        assert type(theorem) in named, f"{theorem.name}.md does not name its class"
