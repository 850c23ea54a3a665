"""The pictures of docs/design.md are the code's: docs/design_pictures.py checked against it.

Oracles: the compiled bytecode of every file (its ``IMPORT_NAME`` instructions, read with
:mod:`dis`, independently of the generator's :mod:`ast` walk) for the import graph; the
layer orders of tests/test_import_order.py and tests/test_package.py for the arrows that
must not exist; a real ``fit_surface`` traced for the path, whose stages docs/design.md lists.
The committed pictures keep, as PNG text, what they show (``drawn_data``), compared here
with what the code gives now.
Regenerate the pictures with ``python docs/design_pictures.py docs/img``.
"""

import dis
import importlib.util
import re
from pathlib import Path

import pytest
from matplotlib.patches import FancyArrowPatch

ROOT = Path(__file__).resolve().parent.parent
DESIGN = ROOT / "docs" / "design.md"
HINT = "regenerate with: python docs/design_pictures.py docs/img"


def _load(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


pictures = _load(ROOT / "docs" / "design_pictures.py", "docs_design_pictures")


def _code_objects(code):
    yield code
    for const in code.co_consts:
        if hasattr(const, "co_code"):
            yield from _code_objects(const)


def _bytecode_imports():
    """``{module: {imported module}}`` from the IMPORT_NAME instructions of every compiled file."""
    package = ROOT / "funcnets"
    files = {}
    for path in package.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        files[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path

    def existing(name):
        while name and name not in files:
            name = name.rpartition(".")[0]
        return name

    graph = {}
    for module, path in files.items():
        here = module if path.name == "__init__.py" else module.rpartition(".")[0]
        found = set()
        code = compile(path.read_text(encoding="utf-8"), str(path), "exec")
        for obj in _code_objects(code):
            ops = list(dis.get_instructions(obj))
            for k, op in enumerate(ops):
                if op.opname != "IMPORT_NAME":
                    continue
                level, fromlist = ops[k - 2].argval, ops[k - 1].argval
                name = importlib.util.resolve_name("." * level + op.argval, here) if level else op.argval
                if not name.startswith("funcnets"):
                    continue
                found |= {existing(f"{name}.{entry}") for entry in fromlist or ()} or {existing(name)}
        graph[module] = found - {"", module}
    return graph


@pytest.fixture(scope="module")
def graph():
    return pictures.package_graph()


def test_the_parsed_imports_are_the_compiled_ones():
    assert pictures.module_imports() == _bytecode_imports()


def test_the_arrows_drawn_are_the_imports_between_the_boxes(graph):
    expected = set()
    for module, imported in _bytecode_imports().items():
        for other in imported:
            a, b = pictures.package_of(module), pictures.package_of(other)
            reexport = module.count(".") and other.startswith(f"{module}.") and (
                ROOT / module.replace(".", "/") / "__init__.py").is_file()
            if a != b and not reexport and module != "funcnets":
                expected.add((a, b))
    fig = pictures.draw_packages(graph)
    drawn = {tuple(p.get_gid().split("->")) for p in fig.axes[0].patches if isinstance(p, FancyArrowPatch)}
    assert drawn == expected == set(graph.edges)
    assert ("learn.solvers", "learn.tensor") in drawn and ("surface", "learn.tensor") in drawn


def test_no_arrow_runs_up_the_layers_the_tests_hold(graph):
    order = _load(ROOT / "tests" / "test_import_order.py", "order_of_test_import_order").LEARN_ORDER
    stages = _load(ROOT / "tests" / "test_package.py", "stages_of_test_package").STAGES
    assert [b for b in pictures.LEARN_ORDER if b in order] == sorted(order, key=order.get)
    wrong = []
    for a, b in graph.edges:
        head_a, _, sub_a = a.partition(".")
        head_b, _, sub_b = b.partition(".")
        if head_a == head_b == "learn" and sub_a in order and sub_b in order and order[sub_b] > order[sub_a]:
            wrong.append((a, b))
        if head_b in stages.get(head_a, ()):
            wrong.append((a, b))
    assert not wrong and not pictures.upward_edges(graph), wrong


def test_every_box_has_its_place_in_the_layers(graph):
    pictures.draw_packages(graph)  # raises naming a box no layer holds
    graph = graph.copy()
    graph.add_edge("learn.new_idea", "learn.tensor", count=1)
    with pytest.raises(ValueError, match="new_idea"):
        pictures.draw_packages(graph)


@pytest.fixture(scope="module")
def calls():
    return pictures.trace_fit_surface(pictures.cloud())


def _documented_stages():
    section = DESIGN.read_text(encoding="utf-8").split("### The path of a point through `fit_surface`")[1]
    return re.findall(r"^\d+\. \*\*(.+?)\*\*", section.split("\n## ")[0], re.M)


def test_the_traced_path_runs_the_stages_design_md_names_in_order(calls):
    first, rounds, n_rounds = pictures.stage_path(calls)
    traced = [step.stage for step in first + rounds]
    documented = _documented_stages()
    assert documented and set(documented) == set(traced), (documented, traced)
    assert set(documented) <= set(pictures.STAGE_NAMES)
    rest = iter(traced)
    assert all(stage in rest for stage in documented), f"design.md lists {documented}, the fit runs {traced}"
    assert n_rounds == 4 and rounds[0].stage == "foot-point rounds"


def test_a_fit_surface_builds_its_linear_form_once_and_its_rounds_reuse_the_solve(calls):
    entered = [(c.module, c.function) for c in calls]
    assert entered.count(("funcnets.learn.form.linear_form", "LinearForm.__init__")) == 1
    assert entered.count(("funcnets.surface.problem", "prepare_data")) == 1
    assert ("funcnets.learn.solvers._fit", "fit") not in entered  # no round goes through fn.fit
    _, rounds, _ = pictures.stage_path(calls)
    assert {"linear form, bases, penalties", "network simplification (cached)"}.isdisjoint(
        step.stage for step in rounds)


def test_every_rule_names_a_module_of_the_package():
    for rule in pictures.STAGES:
        assert importlib.util.find_spec(rule.module) is not None, f"{rule} names no module; {HINT}"


def test_the_committed_pictures_show_the_code_and_design_md_shows_them(graph, calls):
    from PIL import Image

    for name, data in pictures.drawn_data(graph, calls).items():
        path = ROOT / "docs" / "img" / name
        assert path.is_file(), f"{name} is missing; {HINT}"
        with Image.open(path) as image:
            assert image.format == "PNG"
            assert image.text.get("Description") == data, f"{name} shows other imports or stages; {HINT}"
        assert f"(img/{name})" in DESIGN.read_text(encoding="utf-8")
