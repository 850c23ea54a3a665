"""The theory pages of docs/theory/, generated from the registry.

One page per registered theorem: its equation, general solution,
conditions and reference (from the class docstring), its first example
network with the simplification funcnets finds, and pictures of the network
before and after.  The test suite checks that every page in docs/theory/ is
exactly what :func:`render_page` gives, so the docs cannot drift from the
registry.  Regenerate them (and the pictures) with::

    python docs/theory/theory_pages.py docs/theory

A script of the docs, as ``docs/api/apidoc.py`` and ``docs/gallery/gallery.py`` are: it
writes documentation, which no user of the library needs, so it is not in the package.

Examples
--------
>>> from funcnets.simplify import get
>>> page = render_page(get("associativity"))
>>> page.splitlines()[0]
'# The associativity equation (`associativity`)'
>>> "## General solution" in page
True
"""

import sys
from pathlib import Path

import sympy

from funcnets.files import atomic_write
from funcnets.simplify import REGISTRY, simplify

__all__ = ["render_page", "render_index", "write_pages", "page_name"]

_KIND = {3: "Step 3 of the method (simplification)", 4: "Step 4 of the method (uniqueness of representation)"}


#: Docstring sections a theorem may add to its page: how its solution is derived, how fit learns it.
_OPTIONAL = ("Derivation", "Learning")


def page_name(theorem):
    """The file name of the theorem's page: ``<name>.md``."""
    return f"{theorem.name}.md"


def _title(theorem):
    summary = theorem.summary()
    return summary.split(" (", 1)[0].rstrip(".") if summary else theorem.name


def _class_path(theorem):
    """The import path of the theorem's class, ``module.Class`` (``from module import Class``)."""
    cls = type(theorem)
    return f"{cls.__module__}.{cls.__qualname__}"


def _text_block(text):
    return f"```text\n{text}\n```"


def render_page(theorem):
    """The Markdown of the theorem's theory page."""
    net = theorem.examples()[0]
    index = REGISTRY.index(theorem)
    result = simplify(net)
    lines = [
        f"# {_title(theorem)} (`{theorem.name}`)",
        "",
        theorem.summary(),
        "",
        f"{_KIND[theorem.step]}; registry position {index + 1} of {len(REGISTRY)} "
        f"(`{_class_path(theorem)}`).",
    ]
    for section in ("Equation", "General solution", "Conditions", "Derivation", "Learning", "Reference"):
        body = theorem.section(section)
        if section in _OPTIONAL and not body:
            continue
        lines += ["", f"## {section}", ""]
        lines.append(_text_block(body) if section in ("Equation", "General solution") else body)
    lines += _branch_lines(result)
    lines += [
        "",
        "## Example",
        "",
        f"The example network `{net.name}`, simplified:",
        "",
        "```python",
        "from funcnets.simplify import get, simplify",
        "",
        f'theorem = get("{theorem.name}")',
        "net = theorem.examples()[0]",
        "result = simplify(net)",
        f'assert "{theorem.name}" in [step.theorem for step in result.steps]',
        "print(net.equations())",
        "print(result.expressions)",
        "print(result.constraints)",
        "result.verify()",
        "```",
        "",
        _text_block("\n".join([
            sympy.sstr(net.equations()),
            sympy.sstr(result.expressions),
            sympy.sstr(result.constraints),
        ])),
        "",
        "## Before and after",
        "",
        f"![{net.name}, before](img/{theorem.name}_before.png)",
        "",
    ]
    if theorem.step == 3:
        lines += [f"![{net.name}, after](img/{theorem.name}_after.png)", ""]
    else:
        lines += ["The theorem leaves the network as it is; it only adds the conditions above.", ""]
    return "\n".join(lines)


def _branch_lines(result):
    """The section "Branches" where the example's step states several families of solutions."""
    if not result.branches:
        return []
    lines = ["", "## Branches", "",
             "The step states every branch of the general solution (`result.branches`); `fn.fit` fits "
             "each and keeps the one the data choose (`funcnets.learn.solvers.branches`, by BIC).", "",
             "| branch | solution | output | constants |", "| --- | --- | --- | --- |"]
    for name, branch in result.branches.items():
        solution = "; ".join(f"{k} = {sympy.sstr(v.expr)}" for k, v in branch.steps[-1].solution.items()
                             if v is not None and v.expr != 0 or len(branch.steps[-1].solution) == 1)
        output = "; ".join(f"{k} = {sympy.sstr(v)}" for k, v in branch.expressions.items())
        constants = ", ".join(branch.network.constants) or "none"
        lines.append(f"| {name} | `{solution}` | `{output}` | {constants} |")
    return lines


def render_index():
    """The Markdown of docs/theory/index.md: the registry as a table."""
    lines = [
        "# Theory: the registered theorems",
        "",
        "Generated from `funcnets.simplify.REGISTRY` (in the order `simplify` tries them) by",
        "`python docs/theory/theory_pages.py docs/theory`.",
        "",
        "| # | theorem | step | equation |",
        "| --- | --- | --- | --- |",
    ]
    for k, theorem in enumerate(REGISTRY, start=1):
        equation = " ".join(theorem.section("Equation").split())
        lines.append(f"| {k} | [{_title(theorem)}]({page_name(theorem)}) | {theorem.step} | `{equation}` |")
    return "\n".join(lines) + "\n"


def write_pages(directory, pictures=True):
    """Write every theory page (and, with ``pictures``, the before / after PNGs) into ``directory``."""
    from funcnets import draw

    directory = Path(directory)
    (directory / "img").mkdir(parents=True, exist_ok=True)
    atomic_write(directory / "index.md", render_index())
    for theorem in REGISTRY:
        atomic_write(directory / page_name(theorem), render_page(theorem))
        if pictures:
            net = theorem.examples()[0]
            draw(net, directory / "img" / f"{theorem.name}_before.png")
            if theorem.step == 3:
                draw(simplify(net), directory / "img" / f"{theorem.name}_after.png")  # titled "..., simplified"


if __name__ == "__main__":  # pragma: no cover
    write_pages(sys.argv[1] if len(sys.argv) > 1 else "docs/theory")
