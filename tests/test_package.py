"""The package's layout: every public module is reached by its dotted path, and the stages
import one way (network -> simplify -> bases / learn -> surface).

Oracles: the import system itself (``importlib``, ``sys.modules``) in fresh processes.
"""

import importlib
import json
import os
import pkgutil
import subprocess
import sys
import textwrap

import pytest
from package_imports import module_imports  # the one reading of the package's imports

import funcnets as fn

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODULES = sorted(i.name for i in pkgutil.walk_packages(fn.__path__, "funcnets.")
                 if not i.name.endswith("__main__"))
#: Each stage, and the later stages (and the public files module, which reads point clouds for
#: the surface stage) that importing it must not import.
STAGES = {
    "network": ("simplify", "learn", "surface", "files"),
    "simplify": ("learn", "surface", "files"),
    "bases": ("simplify", "learn", "surface"),
    "learn": ("surface", "files"),
}


@pytest.mark.parametrize("name", MODULES)
def test_no_name_hides_a_module(name):
    """``funcnets.simplify.REGISTRY``: the attribute a package gives a submodule's name is that submodule."""
    parent, _, last = name.rpartition(".")
    module = importlib.import_module(name)
    assert getattr(importlib.import_module(parent), last) is module, (
        f"{parent}.{last} is not the module {name}: a name of {parent} hides it; make the module "
        f"private ({parent}._{last}) or the package callable (funcnets._callable)")


def test_the_callable_modules_are_their_functions():
    import funcnets.simplify.tensor as tensor  # the dotted import that a function would break

    assert tensor.TensorProduct in [type(t) for t in fn.simplify.REGISTRY]
    net = fn.models.associative()
    assert fn.simplify(net).network == fn.simplify.simplify(net).network
    assert fn.draw(net).axes[0].get_title() == "associative"


@pytest.mark.parametrize("stage", sorted(STAGES))
def test_a_stage_imports_no_later_stage(stage):
    code = textwrap.dedent(f"""
        import json, sys, types
        package = types.ModuleType("funcnets")
        package.__path__ = [{os.path.join(ROOT, "funcnets")!r}]
        sys.modules["funcnets"] = package
        import funcnets.{stage}
        print(json.dumps(sorted({{m.split(".")[1] for m in sys.modules if m.startswith("funcnets.")}})))
        """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, MPLBACKEND="Agg"))
    assert run.returncode == 0, run.stderr[-2000:]
    imported = set(json.loads(run.stdout.strip().splitlines()[-1]))
    assert not imported & set(STAGES[stage]), f"funcnets.{stage} imports {sorted(imported & set(STAGES[stage]))}"


def test_no_core_module_imports_display():
    """The render protocol: core objects reach funcnets.display only through funcnets._render."""
    core = ("network", "simplify", "bases", "learn", "surface")
    offenders = sorted(module for module, imported in module_imports().items()
                       if module.partition(".")[2].split(".")[0] in core and "funcnets.display" in imported)
    assert not offenders, f"these core modules import funcnets.display (use funcnets._render.render): {offenders}"


def test_display_is_loaded_on_first_render_only():
    code = textwrap.dedent("""
        import sys
        import numpy as np
        import funcnets as fn
        net = fn.models.associative()
        result = fn.simplify(net)
        x, y = np.random.default_rng(0).uniform(0.1, 1, (2, 30))
        fitted = fn.fit(fn.models.additive(2), {"x_1": x, "x_2": y, "z": np.sin(x) + y ** 2},
                        fn.bases.Polynomial(3))
        print("funcnets.display" in sys.modules)
        text = fitted.summary()
        print("funcnets.display" in sys.modules, "coefficients" in text.lower())
        """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, MPLBACKEND="Agg"))
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.split() == ["False", "True", "True"], run.stdout


def test_render_refuses_an_unknown_view():
    from funcnets._render import VIEWS, render

    with pytest.raises(ValueError, match="not a view"):
        render("network_svg", fn.models.associative())
    import funcnets.display as display

    assert all(callable(getattr(display, view)) for view in VIEWS)


def test_the_value_classes_are_reached_by_the_names_their_files_give(tmp_path):
    """A surface or curve file says ``"format": "funcnets.BSplineSurface"``: that name is the class."""
    import numpy as np

    s, t = np.meshgrid(np.linspace(0, 1, 8), np.linspace(0, 1, 8))
    points = np.column_stack([s.ravel(), t.ravel(), (s * t).ravel()])
    surface = fn.surface.fit_surface(points, size=(4, 4), params=(s.ravel(), t.ravel()))
    u = np.linspace(0, 1, 12)
    curve = fn.surface.fit_curve(np.column_stack([u, u ** 2]), 4)
    for value in (surface, curve):
        data = json.loads(value.to_json())
        module, _, name = data["format"].rpartition(".")
        cls = getattr(importlib.import_module(module), name)
        assert cls is type(value) and name in fn.__all__
        np.testing.assert_allclose(cls.from_json(value.to_json()).control_points, value.control_points)


HEAVY = ("numpy", "scipy", "sympy", "networkx", "matplotlib")


def _loaded_after(code):
    """The heavy libraries in ``sys.modules`` after ``code`` runs in a fresh process."""
    probe = code + f"\nimport sys\nprint(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))"
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, MPLBACKEND="Agg"))
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout.strip().splitlines()[-1].replace("'", '"'))


def test_import_funcnets_loads_no_stage():
    """``import funcnets`` is the exceptions only: every stage loads on first use (PEP 562)."""
    assert _loaded_after("import funcnets") == []
    assert "sympy" in _loaded_after("import funcnets\nfuncnets.Network('n')")  # the stage, on first use


def test_the_command_parses_before_it_imports_a_stage():
    """``funcnets --help`` and a usage error build every parser and import no stage."""
    code = textwrap.dedent("""
        import contextlib, io
        from funcnets.cli import main
        with contextlib.redirect_stdout(io.StringIO()):
            try:
                main(["--help"])
            except SystemExit:
                pass
        with contextlib.redirect_stderr(io.StringIO()):
            assert main(["fit-surface", "points.csv", "--szie", "8x8"]) == 2
        """)
    assert _loaded_after(code) == []


def test_every_public_name_resolves_and_is_listed():
    """The lazy names are the objects of their stages, and ``dir`` (autocompletion) lists them all."""
    import funcnets.learn
    import funcnets.network
    import funcnets.surface

    assert set(fn.__all__) <= set(dir(fn))
    assert fn.Network is funcnets.network.Network and fn.select is funcnets.learn.select
    assert fn.BSplineSurface is funcnets.surface.BSplineSurface
    assert all(getattr(fn, name) is not None for name in fn.__all__)
    with pytest.raises(AttributeError, match="no attribute 'Netwrok'"):
        fn.Netwrok
