"""Write the gallery (``docs/gallery/generated/``): one page per example, with its pictures.

Every ``examples/*.py`` gets a page: its docstring, its pictures and its code.
The pictures are drawn at build time by the recipe :data:`PICTURES` keeps for
the example: the network the example builds, drawn by :func:`funcnets.draw`,
with its simplification when a theorem changed it, and the pictures the example
itself writes. An example without a recipe shows the pictures committed in
``docs/img/`` that its code names (those it writes); tests/test_sphinx.py checks
that every example has a picture. ``examples/tutorial.ipynb`` is copied beside the pages (myst-nb runs
it). :func:`write_gallery` is run by ``docs/conf.py`` before every build and
rewrites a file only when its contents change.
"""

import ast
import contextlib
import importlib.util
import io
import os
import shutil
import tempfile
from pathlib import Path

import funcnets as fn

#: The width of a picture on an example's page.
WIDTH = "600px"


def _network(net):
    """The network drawn, and its simplification when a Step-3 theorem changed it."""
    pictures = [("network", f"The network, ``{net.name}``.", fn.draw(net))]
    result = fn.simplify(net)
    if result.simplified:
        pictures.append(("simplified", "The network after ``fn.simplify``.", fn.draw(result.network)))
    return pictures


def _jacksboro(example):
    with tempfile.TemporaryDirectory() as folder:
        example.main(folder)
        return [(name, caption, (Path(folder) / f"jacksboro_{name}.png").read_bytes())
                for name, caption in (("surface", "The surface of the best size over the heights."),
                                      ("selection", "The error tables; the chosen size boxed."))]


def _reproduction(example):
    from funcnets.surface.report_html import reproduction_figures
    from funcnets.surface.reproduce import reproduce

    figures = {figure.name: figure for figure in reproduction_figures(reproduce(seed=0))}
    return [(name, figures[name].caption, figures[name].figure) for name in ("fig2", "fig3")]


def _separable(example):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "selection.png"
        example.main(plot=str(path))
        tables = ("selection", "The training, testing, cross-validation and MDL tables over (m, n).",
                  path.read_bytes())
    return _network(fn.models.separable(2, 3)) + [tables]


#: Example name -> recipe ``recipe(module) -> [(name, caption, Figure or PNG bytes), ...]``.
PICTURES = {
    "associative_operator": lambda example: _network(fn.models.associative()),
    "damped_oscillator": lambda example: _network(example.recursion_network()),
    "generalized_associativity": lambda example: _network(fn.models.generalized_associative()),
    "henon_map": lambda example: _network(example.henon_network()),
    "jacksboro_fault": _jacksboro,
    "reproduce_iglesias2004": _reproduction,
    "separable_selection": _separable,
    "user_network": lambda example: _network(example.build()),
}


def committed(docs, script):
    """The pictures committed in ``docs/img/`` that ``script`` names (their paths)."""
    code = script.read_text(encoding="utf-8")
    return [path for path in sorted((docs / "img").glob("*.png")) if path.name in code]


def _load(script):
    spec = importlib.util.spec_from_file_location(f"gallery_{script.stem}", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _png(picture):
    if isinstance(picture, bytes):
        return picture
    buffer = io.BytesIO()
    picture.savefig(buffer, format="png", dpi=100)
    return buffer.getvalue()


def _write_if_changed(path, data):
    data = data.encode("utf-8") if isinstance(data, str) else data
    if path.exists() and path.read_bytes() == data:
        return
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _after_docstring(script):
    """The first line of ``script`` after its docstring (the page shows the docstring above the code)."""
    body = ast.parse(script.read_text(encoding="utf-8")).body
    docstring = body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
    return body[0].end_lineno + 1 if docstring else 1


def title_and_text(script):
    """The first line of the script's docstring (without its full stop) and the rest."""
    doc = ast.get_docstring(ast.parse(script.read_text(encoding="utf-8"))) or script.stem
    first, _, rest = doc.partition("\n")
    return first.strip().rstrip("."), rest.strip("\n")


def example_page(script, figures, explained):
    """The reST page of one example: ``figures`` ``[(image, caption), ...]`` (paths from docs/);
    ``explained``: its page in docs/examples/ exists."""
    title, text = title_and_text(script)
    lines = [title, "=" * len(title), "", f"Script: ``examples/{script.name}``.", ""]
    if explained:
        lines += [f"The example explained step by step: :doc:`/examples/{script.stem}`.", ""]
    lines += [".. code-block:: text", ""] + [f"   {line}".rstrip() for line in text.splitlines()] + [""]
    for image, caption in figures:
        lines += [f".. figure:: {image}", f"   :width: {WIDTH}", ""]
        lines += [f"   {caption}", ""] if caption else []
    lines += [".. rubric:: The script", "", f".. literalinclude:: ../../../examples/{script.name}",
              "   :language: python", f"   :lines: {_after_docstring(script)}-", ""]
    return "\n".join(lines)


def thumbnails(entries):
    """The gallery's grid: ``entries`` ``[(example, title, image or None), ...]``."""
    lines = []
    for stem, title, image in entries:
        link = f":doc:`{title} <generated/{stem}>`"
        if image is None:
            lines += [f"- {link}", ""]
            continue
        lines += [f".. figure:: {image}", "   :figclass: funcnets-thumb",
                  f"   :target: generated/{stem}.html", "", f"   {link}", ""]
    return "\n".join(lines)


def _figures(script, docs, out):
    """Draw (or find) the pictures of ``script``: ``([(image, caption), ...], files written)``."""
    if script.stem not in PICTURES:
        return [(f"/{path.relative_to(docs).as_posix()}", "") for path in committed(docs, script)], []
    with contextlib.redirect_stdout(io.StringIO()):
        pictures = PICTURES[script.stem](_load(script))
    figures, files = [], []
    for name, caption, picture in pictures:
        files.append(f"{script.stem}_{name}.png")
        _write_if_changed(out / files[-1], _png(picture))
        figures.append((f"/{(out / files[-1]).relative_to(docs).as_posix()}", caption))
    return figures, files


def write_gallery(examples, docs):
    """Write a page and the pictures of every script in ``examples`` into ``docs/gallery/generated``.

    Returns
    -------
    list of str
        The examples, by file stem.
    """
    examples, docs = Path(examples), Path(docs)
    out = docs / "gallery" / "generated"
    out.mkdir(parents=True, exist_ok=True)
    keep, entries = {"thumbnails.inc"}, []
    for script in sorted(examples.glob("*.py")):
        figures, files = _figures(script, docs, out)
        keep.update(files)
        explained = (docs / "examples" / f"{script.stem}.md").exists()
        _write_if_changed(out / f"{script.stem}.rst", example_page(script, figures, explained))
        keep.add(f"{script.stem}.rst")
        entries.append((script.stem, title_and_text(script)[0], figures[-1][0] if figures else None))
    for notebook in sorted(examples.glob("*.ipynb")):
        _write_if_changed(out / notebook.name, notebook.read_bytes())
        keep.add(notebook.name)
    _write_if_changed(out / "thumbnails.inc", thumbnails(entries))
    for old in out.iterdir():
        if old.name not in keep and not old.name.startswith("."):  # another build's temporary file
            old.unlink() if old.is_file() else shutil.rmtree(old)
    return [stem for stem, _, _ in entries]
