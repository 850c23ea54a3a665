"""The documentation site builds with warnings as errors, and lists every public name and example.

``sphinx-build -W --keep-going`` builds docs/ once per session into a temporary
folder; the tests read the HTML it wrote. The oracle for the API reference is
the ``__all__`` of every public funcnets module, found here by walking the
package, independently of docs/api/apidoc.py.
"""

import importlib
import importlib.util
import inspect
import os
import pkgutil
import re
import subprocess
import sys
import types
from collections import Counter
from pathlib import Path

import pytest

pytest.importorskip("sphinx", reason="sphinx is not installed: pip install '.[docs]' to build the site")

import funcnets  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
ANCHOR = re.compile(r'\bid="(funcnets[\w.]*)"')
#: A link to a documented object (same page or another), or to a module's page.
LINK = re.compile(r'href="(?:funcnets[\w.]*\.html)?#(funcnets[\w.]*)"|href="(funcnets[\w.]*)\.html(?:#[^"]*)?"')


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, MPLBACKEND="Agg")
    run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                          "-d", str(out / "doctrees"), str(DOCS), str(out / "html")],
                         cwd=ROOT, env=env, capture_output=True, text=True)
    warnings = [line for line in run.stderr.splitlines() if "WARNING" in line or "ERROR" in line]
    assert run.returncode == 0, "sphinx-build -W failed:\n" + "\n".join(warnings or [run.stderr[-3000:]])
    return out / "html"


def _public_modules():
    names = ["funcnets"] + [i.name for i in pkgutil.walk_packages(funcnets.__path__, "funcnets.")]
    public = [n for n in names if not any(p.startswith("_") for p in n.split("."))]
    # an old path that names a moved module (funcnets.learn.tensor_block is learn.tensor._block)
    # is documented where the module now is
    modules = [m for n in public if (m := importlib.import_module(n)).__name__ == n]
    return [m for m in modules if hasattr(m, "__all__")]


def _documented_as(obj, name, modules):
    """Every ``module.name`` under which ``obj`` is exported (one of them is its anchor)."""
    return {f"{m.__name__}.{name}" for m in modules if name in m.__all__ and getattr(m, name) is obj}


def test_the_site_builds_with_warnings_as_errors(site):
    for page in ("index", "api/index", "gallery/index", "gallery/generated/tutorial", "tutorial"):
        assert (site / f"{page}.html").is_file(), page


def test_the_api_reference_lists_every_name_of_every_all(site):
    modules = _public_modules()
    assert {"funcnets", "funcnets.network", "funcnets.simplify", "funcnets.bases", "funcnets.learn",
            "funcnets.surface"} <= {m.__name__ for m in modules}
    pages = {p.stem: p.read_text(encoding="utf-8") for p in (site / "api" / "generated").glob("*.html")}
    anchors = {a for text in pages.values() for a in ANCHOR.findall(text)}
    missing = []
    for module in modules:
        page = pages.get(module.__name__)
        if page is None:
            missing.append(f"{module.__name__} (no page)")
            continue
        linked = {a or b for a, b in LINK.findall(page)}
        for name in module.__all__:
            obj = getattr(module, name)
            if isinstance(obj, types.ModuleType):
                ok = obj.__name__ in linked and obj.__name__ in pages
            else:
                where = _documented_as(obj, name, modules)
                ok = bool(where & anchors) and bool(where & linked)
            if not ok:
                missing.append(f"{module.__name__}.{name}")
    assert not missing, f"{len(missing)} public names not in the API reference: {missing}"


def test_a_reference_by_an_exported_path_links_to_where_the_name_is_documented(site):
    # funcnets/display.py's docstring says :class:`~funcnets.Network`; Network is documented
    # as funcnets.network.Network
    page = (site / "api" / "generated" / "funcnets.display.html").read_text(encoding="utf-8")
    assert 'href="funcnets.network.html#funcnets.network.Network"' in page


def test_every_name_is_documented_once(site):
    ids = [a for p in (site / "api" / "generated").glob("*.html")
           for a in ANCHOR.findall(p.read_text(encoding="utf-8"))]
    repeated = sorted({a for a in ids if ids.count(a) > 1})
    assert not repeated, f"documented more than once: {repeated}"


@pytest.mark.parametrize("script", EXAMPLES, ids=[s.stem for s in EXAMPLES])
def test_the_gallery_shows_every_example_with_its_pictures_and_its_code(site, script):
    gallery = _module(DOCS / "gallery" / "gallery.py")
    page = (site / "gallery" / "generated" / f"{script.stem}.html").read_text(encoding="utf-8")
    if script.stem in gallery.PICTURES or gallery.committed(DOCS, script):
        assert "<img" in page, f"the gallery page of {script.name} has no picture"
    last_def = [line for line in script.read_text(encoding="utf-8").splitlines() if line.startswith("def ")][-1]
    assert re.sub(r"\W", "", last_def) in re.sub(r"<[^>]+>|\W", "", page), "the page lacks the script's code"
    assert f"generated/{script.stem}.html" in (site / "gallery" / "index.html").read_text(encoding="utf-8")


def test_the_examples_that_draw_networks_or_write_pictures_have_pictures():
    gallery = _module(DOCS / "gallery" / "gallery.py")
    for script in EXAMPLES:
        code = script.read_text(encoding="utf-8")
        if re.search(r"fn\.Network\(|fn\.models\.|savefig|save_figure|plot_\w+\(", code):
            assert script.stem in gallery.PICTURES or gallery.committed(DOCS, script), (
                f"{script.name} builds a network or writes a picture, and the gallery shows none: give it "
                f"a recipe in docs/gallery/gallery.py's PICTURES, or commit its picture in docs/img/")


def test_the_notebook_tutorial_is_on_the_site_with_its_displays(site):
    page = (site / "gallery" / "generated" / "tutorial.html").read_text(encoding="utf-8")
    assert page.count("<img") >= 3, "the network drawings and fn.draw's picture"
    assert "FittedNetwork" in page and "<table" in page, "the fitted network's summary table"


def _module(path):
    spec = importlib.util.spec_from_file_location(f"docs_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _conf():
    return _module(DOCS / "conf.py")


def test_a_page_added_later_is_put_in_a_toctree():
    conf = _conf()
    docs = {"index", "concepts", "gordon", "api/index", "theory/index", "theory/cauchy_additive",
            "newdir/index", "newdir/page", "loose/page"}
    assert conf._unlisted(docs, "```{toctree}\nconcepts\n```\n") == ["gordon", "loose/page", "newdir/index"]


def test_a_theorem_docstring_keeps_its_sections():
    from funcnets.simplify.cauchy import CauchyAdditive

    original = inspect.getdoc(CauchyAdditive).splitlines()
    lines = list(original)
    _conf().theorem_sections(None, "class", "CauchyAdditive", CauchyAdditive, {}, lines)
    rubrics = [line for line in lines if line.startswith(".. rubric::")]
    assert rubrics == [".. rubric:: Equation", ".. rubric:: General solution", ".. rubric:: Conditions",
                       ".. rubric:: Reference"]
    headers = {"Equation", "General solution", "Conditions", "Reference"}
    kept = [line for i, line in enumerate(original)
            if line not in headers and not (i and original[i - 1] in headers and set(line) == {"-"})]
    assert not Counter(kept) - Counter(lines), "a line of the docstring was lost"
