"""The two pictures of docs/design.md, computed from the code: its packages and the path of a point.

``docs/img/design_packages.png``: every import statement of ``funcnets/**/*.py``
(at module level or inside a function, as the code can run it; :func:`module_imports`
of ``tests/package_imports.py``, the one reading of the package's imports, which
tests/test_package.py and tests/test_import_order.py use too), aggregated per package
(:func:`package_of`) and drawn in the layers of docs/design.md (:data:`LAYERS`), the
packages of ``funcnets.learn`` as boxes inside it; an arrow runs from the importing package to the imported one, red
where it runs up the layers.  ``docs/img/design_fit_surface.png``: the funcnets
functions that one real ``fit_surface`` of a small cloud enters
(:func:`sys.setprofile`), each given the stage of :data:`STAGES` that names its
module, collapsed to the stages in the order they run (:func:`stage_path`).
tests/test_design_pictures.py checks both against the code, so the pictures
cannot drift from it.  Regenerate them with::

    python docs/design_pictures.py docs/img

A script of the docs, as ``docs/theory/theory_pages.py`` is: it writes
documentation, which no user of the library needs, so it is not in the package.
"""

import ast
import json
import sys
import textwrap
import warnings
from collections import namedtuple
from pathlib import Path

import networkx as nx
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

from funcnets._figures import save_figure

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))  # run as a script, as in the tests
from package_imports import PACKAGE, module_files, module_imports  # noqa: E402  (the one reading of imports)

__all__ = ["LAYERS", "LEARN_ORDER", "STAGES", "STAGE_NAMES", "module_imports", "package_of", "package_graph",
           "upward_edges", "draw_packages", "cloud", "trace_fit_surface", "stage_path", "draw_path",
           "drawn_data", "write_pictures"]

#: The layers of docs/design.md from the first to the last (left to right), each with its boxes (:func:`package_of`;
#: ``"learn"`` holds every box of :data:`LEARN_ORDER`).
LAYERS = (("helpers", ("helpers",)),
          ("network", ("network", "models", "draw")),
          ("simplify", ("simplify",)),
          ("bases", ("bases",)),
          ("learn", ("learn",)),
          ("surface", ("surface", "files", "surface_plots")),
          ("display", ("display",)),
          ("cli", ("cli", "__main__")))

#: The boxes inside ``learn`` from the bottom up (tests/test_import_order.py holds the packages
#: to this order); ``old paths`` are the modules that only re-export a moved module's names.
LEARN_ORDER = ("solution", "_null_space", "smoothing", "tensor", "sources", "form", "invert", "fitted", "solvers",
               "_select", "estimator", "catalogue", "old paths", "__init__")


def _re_exports(path):
    """Whether the file defines nothing of its own (no function, no class): an old path."""
    return not any(isinstance(node, (ast.FunctionDef, ast.ClassDef))
                   for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))))


def package_of(module, files=None):
    """The box of ``module`` in the package picture: ``"network"``, ``"learn.tensor"``, ...

    Below ``funcnets`` a module is drawn as its first part (the private modules
    beside the packages and ``errors`` are one box, ``helpers``), except inside
    ``funcnets.learn``, where each subpackage and each module is a box of its
    own (:data:`LEARN_ORDER`) and the modules that only re-export a moved
    module are one box, ``learn.old paths``.
    """
    files = module_files() if files is None else files
    parts = module.split(".")[1:] or ["__init__"]
    if len(parts) == 1 and (parts[0] == "errors" or parts[0].startswith("_")) and not parts[0].endswith("__"):
        return "helpers"
    if parts[0] != "learn":
        return parts[0]
    if len(parts) == 1:
        return "learn.__init__"
    path = files[module]
    if len(parts) == 2 and path.name != "__init__.py" and _re_exports(path):
        return "learn.old paths"
    return f"learn.{parts[1]}"


def package_graph():
    """The imports between the boxes: a :class:`networkx.DiGraph` whose edges hold ``count``.

    Each node (box) holds ``modules``, the number of files it stands for.
    An edge ``a -> b`` with ``count`` k: k imports (module pairs) from a module of
    ``a`` to a module of ``b``.  A package's ``__init__`` re-exporting its own
    members is not an edge (every other import of it is).
    """
    files = module_files()
    graph = nx.DiGraph()
    for module in files:
        box = package_of(module, files)
        graph.add_node(box, modules=graph.nodes[box]["modules"] + 1 if box in graph else 1)
    for module, imported in sorted(module_imports().items()):  # sorted: the same picture every run
        a = package_of(module, files)
        for other in sorted(imported):
            b = package_of(other, files)
            if a == b or (files[module].name == "__init__.py" and other.startswith(f"{module}.")):
                continue
            count = graph.edges[a, b]["count"] + 1 if graph.has_edge(a, b) else 1
            graph.add_edge(a, b, count=count)
    graph.remove_nodes_from([n for n in list(graph) if graph.degree(n) == 0])  # funcnets/__init__.py
    return graph


def _layer_of():
    """``{box: (layer index, rank inside learn or 0)}``."""
    where = {box: (i, 0) for i, (_, boxes) in enumerate(LAYERS) for box in boxes if box != "learn"}
    learn = [name for name, _ in LAYERS].index("learn")
    where.update({f"learn.{box}": (learn, k) for k, box in enumerate(LEARN_ORDER)})
    return where


def upward_edges(graph):
    """The edges that run up :data:`LAYERS` (or up :data:`LEARN_ORDER` inside learn)."""
    where = _layer_of()
    return sorted((a, b) for a, b in graph.edges if where[b] > where[a])


def _box(ax, xy, size, text, **style):
    patch = FancyBboxPatch(xy, *size, boxstyle="round,pad=0.02,rounding_size=0.08", **style)
    ax.add_patch(patch)
    ax.text(xy[0] + size[0] / 2, xy[1] + size[1] / 2, text, ha="center", va="center", fontsize=9)
    return patch


def draw_packages(graph):
    """The package picture of ``graph`` (:func:`package_graph`): a Figure.

    Each arrow is a :class:`~matplotlib.patches.FancyArrowPatch` whose gid is
    ``"a->b"``, its width growing with the edge's ``count``; red where the edge
    runs up the layers (:func:`upward_edges`).
    """
    where = _layer_of()
    missing = sorted(set(graph) - set(where))
    if missing:
        raise ValueError(f"boxes {missing} are in no layer: add them to LAYERS or LEARN_ORDER")
    fig = Figure(figsize=(15, 9))
    ax = fig.add_axes([0, 0, 1, 1])
    width, height, gap = 1.5, 0.5, 0.18
    learn = [name for name, _ in LAYERS].index("learn")
    inside = [f"learn.{b}" for b in LEARN_ORDER if f"learn.{b}" in graph]
    top = len(inside) * (height + gap)
    patches = {}
    for i, (name, boxes) in enumerate(LAYERS):
        x = i * (width + 0.45)
        if name == "learn":
            _box(ax, (x - 0.12, -0.15), (width + 0.24, top + 0.55), "", facecolor="#f3efe0",
                 edgecolor="#9a8a50")
            ax.text(x + width / 2, top + 0.22, "learn", ha="center", fontsize=11, weight="bold")
            for k, box in enumerate(inside):
                patches[box] = _box(ax, (x, k * (height + gap)), (width, height),
                                    _label(graph, box.split(".", 1)[1], box), facecolor="white",
                                    edgecolor="#9a8a50")
            continue
        shown = [b for b in boxes if b in graph]
        y0 = top / 2 - len(shown) * (height + gap) / 2
        for k, box in enumerate(shown):
            patches[box] = _box(ax, (x, y0 + k * (height + gap)), (width, height), _label(graph, box, box),
                                facecolor="#e4ecf7", edgecolor="#4a6fa5")
        ax.text(x + width / 2, top + 0.22, name, ha="center", fontsize=11, color="#4a6fa5")
    upward = set(upward_edges(graph))
    for a, b, count in graph.edges(data="count"):
        span = where[a][1] - where[b][1] if where[a][0] == where[b][0] == learn else 0
        light = b == "helpers"  # every layer imports errors: drawn faint, so that the rest shows
        arrow = FancyArrowPatch(patchA=patches[a], patchB=patches[b], posA=_centre(patches[a]),
                                posB=_centre(patches[b]), arrowstyle="-|>", mutation_scale=9,
                                connectionstyle=f"arc3,rad={-(0.3 + 0.06 * span) if span else 0.12}",
                                linewidth=0.4 + 0.5 * np.log1p(count), alpha=0.2 if light else 0.6,
                                color="#c0392b" if (a, b) in upward else "#333333")
        arrow.set_gid(f"{a}->{b}")
        ax.add_patch(arrow)
    n = sum(count for _, _, count in graph.edges(data="count"))
    caption = (f"A box: a package or module (in brackets: its number of files).  An arrow: modules of one box "
               f"import modules of the other ({n} imports between {len(graph)} boxes, the width growing with "
               f"their number); {len(upward)} run up the layers (they would be red).  Computed from "
               "funcnets' own imports by docs/design_pictures.py.")
    ax.text(0, -0.3, textwrap.fill(caption, 170), fontsize=9, va="top")
    ax.set_xlim(-0.4, len(LAYERS) * (width + 0.45))
    ax.set_ylim(-0.9, top + 0.6)
    ax.axis("off")
    return fig


def _label(graph, text, box):
    count = graph.nodes[box].get("modules", 1)
    return text if count == 1 else f"{text} ({count})"


def _centre(patch):
    return (patch.get_x() + patch.get_width() / 2, patch.get_y() + patch.get_height() / 2)


#: A rule of the path picture: calls of ``module`` (a dotted prefix) -- of ``functions`` only (the
#: beginnings of their qualified names), where given -- belong to ``stage``; a call made inside
#: it belongs to it too, unless another rule gives that call one of the stages ``nests``.
Rule = namedtuple("Rule", "stage module functions nests", defaults=(None, ()))

_FORM, _BLOCK, _SOLVE = "linear form, bases, penalties", "tensor block accumulation", "solve"
_REGISTRY = "learner choice by the registry"

#: The stages of a ``fit_surface``, first rule first.  A call no rule names belongs to the stage it
#: is made from; the driver (``surface/api.py``, ``surface/learner.py``) has none and nests every stage.
STAGES = (
    Rule("foot-point rounds", "funcnets.surface.problem", ("SurfaceData.foot_pointed",)),
    Rule("foot-point rounds", "funcnets.surface.parameterize", ("foot_points",)),
    Rule("validation", "funcnets.surface.problem", ("prepare_data", "check_", "knot_specs", "curve_constraints"),
         nests=("parameterization",)),
    Rule("validation", "funcnets.surface.knots", ("resolve_knots",)),
    Rule("parameterization", "funcnets.surface.parameterize"),
    Rule("network simplification (cached)", "funcnets.surface.learner", ("surface_network",)),
    Rule(_REGISTRY, "funcnets.learn.solvers.registry", ("learner_for",), nests=()),  # the choice, with what it asks
    Rule(_REGISTRY, "funcnets.learn.solvers.registry", nests=(_FORM, _BLOCK, _SOLVE)),
    Rule(_REGISTRY, "funcnets.learn.solvers.problem", ("check_problem",), nests=()),
    Rule(_BLOCK, "funcnets.learn.solvers.learners", ("TensorBlockLeastSquares.solve",), nests=(_SOLVE,)),
    Rule(_BLOCK, "funcnets.learn.solvers.system", ("covered",), nests=(_SOLVE,)),  # the block's solve, checked
    Rule(_FORM, "funcnets.learn.form"),
    Rule(_FORM, "funcnets.learn.smoothing._penalty"),
    Rule(_FORM, "funcnets.bases"),
    Rule(_BLOCK, "funcnets.learn.tensor._block", nests=(_SOLVE,)),
    Rule(_BLOCK, "funcnets.learn.tensor._normal"),
    Rule(_BLOCK, "funcnets.learn.sources"),
    Rule(_SOLVE, "funcnets.learn.tensor", nests=(_BLOCK,)),
    Rule(_SOLVE, "funcnets.learn.solvers", nests=(_REGISTRY, _FORM, _BLOCK)),  # fn.fit's own stages
    Rule(_SOLVE, "funcnets.learn.smoothing"),
    Rule(_SOLVE, "funcnets.learn.solution"),
    Rule("fitted surface", "funcnets.surface.learner", ("SurfaceLearner._surface", "_diagnostics", "with_errors")),
    Rule("fitted surface", "funcnets.surface.bspline_surface"),
    Rule("fitted surface", "funcnets.surface.fit_check"),
)
#: Every stage, in the order of the rules.
STAGE_NAMES = tuple(dict.fromkeys(rule.stage for rule in STAGES))

#: One traced call: the module and qualified name of the function entered, its stage (None: the driver).
Call = namedtuple("Call", "module function stage")

#: One stage of the path: its name and the modules it entered, in the order entered.
Step = namedtuple("Step", "stage modules")


def _rule(module, function):
    for rule in STAGES:
        if (module == rule.module or module.startswith(rule.module + ".")) and (
                rule.functions is None or function.startswith(rule.functions)):
            return rule
    return None


def cloud(n=200, seed=0):
    """The small scattered cloud the path picture fits: a gentle wave over the unit square."""
    u, v = np.random.default_rng(seed).uniform(0, 1, (2, n))
    return np.column_stack([u, v, 0.3 * np.sin(3 * u) * v])


def trace_fit_surface(points=None, size=(5, 5)):
    """The funcnets functions one ``fit_surface(points, size=size)`` enters, in order: ``[Call, ...]``.

    Recorded with :func:`sys.setprofile` after the caches of the surface
    learner are emptied (so the path shows what a first fit builds); a call
    gets the stage of the first rule of :data:`STAGES` that names it, unless it
    is made inside a stage that does not nest that one, which it then belongs to.
    """
    from funcnets.surface import fit_surface, learner

    points = cloud() if points is None else points
    fit_surface(points, size=size)  # compiled kernels and imports: not part of the path
    learner.surface_network.cache_clear()
    learner._shared_learner.cache_clear()
    calls, stack = [], [(None, STAGE_NAMES)]

    def profile(frame, event, arg):
        module = frame.f_globals.get("__name__", "")
        if not module.startswith("funcnets"):
            return
        if event == "call":
            function = frame.f_code.co_qualname
            stage, nests = stack[-1]
            rule = _rule(module, function)
            if rule is not None and rule.stage in nests:
                stage, nests = rule.stage, rule.nests
            stack.append((stage, nests))
            calls.append(Call(module, function, stage))
        elif event == "return" and len(stack) > 1:
            stack.pop()

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the cloud is one the fit takes without a warning
        sys.setprofile(profile)
        try:
            fit_surface(points, size=size)
        finally:
            sys.setprofile(None)
    return calls


def stage_path(calls):
    """The stages of ``calls`` (:func:`trace_fit_surface`) in the order they run.

    Returns ``(first, rounds, n_rounds)``.  ``first``: the stages of the calls
    before the first foot-point round; ``rounds``: those of one round (from its
    first call to the next round's), which every round must run alike (else
    ValueError); both lists of :class:`Step`, each stage at its first call with
    the modules it entered (over every round; those its rules name first).  ``n_rounds``: how many rounds
    ran.  The driver's own calls (stage None) are left out.
    """
    segments = [[]]
    for call in calls:
        if call.stage == "foot-point rounds" and (not segments[-1] or segments[-1][-1].stage != call.stage):
            segments.append([])
        if call.stage is not None:
            segments[-1].append(call)
    first, rounds = _steps(segments[0]), segments[1:]
    if len({tuple(call.stage for call in _first_calls(r)) for r in rounds}) > 1:
        raise ValueError("the foot-point rounds of the traced fit run different stages: "
                         "the picture shows one round")
    return first, _steps([call for r in rounds for call in r]), len(rounds)


def _first_calls(segment):
    seen = {}
    for call in segment:
        seen.setdefault(call.stage, call)
    return list(seen.values())


def _steps(segment):
    """One :class:`Step` a stage of ``segment``: the modules its rules name first, then the others."""
    modules = {}
    for call in segment:
        entered = modules.setdefault(call.stage, {})
        rule = _rule(call.module, call.function)
        named = rule is not None and rule.stage == call.stage
        entered[call.module] = entered.get(call.module, False) or named
    return [Step(stage, tuple(sorted(m, key=lambda module: not m[module]))) for stage, m in modules.items()]


def _path(module):
    """The file of ``module`` inside the package: ``learn/tensor/_solve.py``."""
    return module_files()[module].relative_to(PACKAGE).as_posix()


def _shown(modules, most=6):
    """The lines that name ``modules`` in a box: file paths, the helpers left out, the modules of a
    folder that has more than four as one line."""
    paths = [_path(m) for m in modules if package_of(m) != "helpers"]
    folder = {p: p.rpartition("/")[0] for p in paths}
    lines = []
    for path in paths:
        same = [p for p in paths if folder[p] == folder[path]]
        line = f"{folder[path]}/ ({len(same)} modules)" if len(same) > 4 else path
        if line not in lines:
            lines.append(line)
    return lines[:most - 1] + [f"... {len(lines) - most + 1} more"] if len(lines) > most else lines


def _stage_box(ax, x, y, step, size, colour):
    ax.add_patch(FancyBboxPatch((x, y), *size, boxstyle="round,pad=0.02,rounding_size=0.08",
                                facecolor=colour, edgecolor="#4a6fa5"))
    ax.text(x + size[0] / 2, y + size[1] - 0.08, textwrap.fill(step.stage, 24), ha="center", va="top",
            fontsize=9, weight="bold")
    ax.text(x + 0.06, y + size[1] - 0.5, "\n".join(_shown(step.modules)), ha="left", va="top", fontsize=6.5,
            family="monospace")


def _arrow(ax, a, b, **style):
    ax.add_patch(FancyArrowPatch(a, b, arrowstyle="-|>", mutation_scale=12, color="#333333", **style))


def _times(n):
    return {1: "once", 2: "twice"}.get(n, f"{n} times")


def draw_path(calls, points_shape=(200, 3)):
    """The path picture of ``calls`` (:func:`trace_fit_surface`): a Figure.

    The first fit's stages in a row, below it the foot-point rounds (one
    round, with their number), each stage with the modules it entered; the
    caption counts what the fit built (linear forms, checks of the points).
    """
    first, rounds, n_rounds = stage_path(calls)
    size, gap, x0 = (2.05, 1.45), 0.35, 1.5
    fig = Figure(figsize=(16, 5.8))
    ax = fig.add_axes([0, 0, 1, 1])
    ax.text(0, 3.05, f"points {points_shape}", fontsize=10, va="center")
    _arrow(ax, (x0 - 0.28, 3.05), (x0, 3.05))
    for k, step in enumerate(first):
        x = x0 + k * (size[0] + gap)
        _stage_box(ax, x, 2.3, step, size, "#e4ecf7")
        if k:
            _arrow(ax, (x - gap, 3.05), (x, 3.05))
    end = x0 + len(first) * (size[0] + gap) - gap
    if rounds:
        left = end - len(rounds) * (size[0] + gap) + gap
        ax.add_patch(FancyBboxPatch((left - 0.15, 0.05), end - left + 0.3, size[1] + 0.65,
                                    boxstyle="round,pad=0.02", facecolor="#f3efe0", edgecolor="#9a8a50"))
        ax.text(left - 0.05, 0.12, f"{n_rounds} foot-point rounds, each re-solving the learner built above "
                "on the points' new parameters", fontsize=9, color="#6b5d2a")
        for k, step in enumerate(rounds):
            x = left + k * (size[0] + gap)
            _stage_box(ax, x, 0.5, step, size, "white")
            if k:
                _arrow(ax, (x - gap, 1.2), (x, 1.2))
        _arrow(ax, (end - size[0] / 2, 2.3), (left + size[0] / 2, 1.95), connectionstyle="arc3,rad=-0.08")
        _arrow(ax, (end - size[0] / 2, 0.5), (left + size[0] / 2, 0.5), connectionstyle="arc3,rad=-0.08",
               linestyle="--")
        _arrow(ax, (end, 1.2), (end + 0.45, 1.2))
        ax.text(end + 0.5, 1.2, "BSplineSurface", va="center", fontsize=10)
    counts = {name: sum(c.function == name for c in calls) for name in ("prepare_data", "LinearForm.__init__")}
    driver = sorted({_path(c.module) for c in calls if c.stage is None and package_of(c.module) != "helpers"})
    ax.text(0, 4.05, f"One fit_surface of {points_shape[0]} scattered points, traced: the points checked "
            f"{_times(counts['prepare_data'])}, the linear form built {_times(counts['LinearForm.__init__'])}; "
            f"driven by {', '.join(driver)}.  Drawn by docs/design_pictures.py.", fontsize=9)
    ax.set_xlim(-0.1, end + 1.9)
    ax.set_ylim(-0.05, 4.3)
    ax.axis("off")
    return fig


def drawn_data(graph=None, calls=None):
    """What the pictures show, as the text each PNG keeps (its ``"Description"``).

    ``{"design_packages.png": ..., "design_fit_surface.png": ...}`` for the
    pictures of ``graph`` (the boxes' arrows) and of ``calls`` (the stages of
    the first fit, of a round, and the number of rounds), each a JSON text:
    tests/test_design_pictures.py compares it with the code's, so a picture
    that no longer shows the code fails a test without comparing pixels.
    """
    data = {}
    if graph is not None:
        data["design_packages.png"] = json.dumps(sorted(f"{a}->{b}" for a, b in graph.edges))
    if calls is not None:
        first, rounds, n_rounds = stage_path(calls)
        data["design_fit_surface.png"] = json.dumps(
            {"first": [s.stage for s in first], "rounds": [s.stage for s in rounds], "n_rounds": n_rounds})
    return data


def write_pictures(directory, dpi=100):
    """Write ``design_packages.png`` and ``design_fit_surface.png`` into ``directory``."""
    directory = Path(directory)
    graph, points = package_graph(), cloud()
    calls = trace_fit_surface(points)
    data = drawn_data(graph, calls)
    for name, fig in (("design_packages.png", draw_packages(graph)),
                      ("design_fit_surface.png", draw_path(calls, points.shape))):
        save_figure(fig, directory / name, dpi, metadata={"Description": data[name]})


if __name__ == "__main__":  # pragma: no cover
    write_pictures(sys.argv[1] if len(sys.argv) > 1 else "docs/img")
