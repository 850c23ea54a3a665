"""Every module of funcnets imports first, on its own.

A package whose ``__init__`` loads a sibling package that in turn reads a module of the
first (``learn.tensor`` <-> ``learn.form``) imports in one order and fails in another; a
user's first import decides the order.  Each module is imported here with every funcnets
module unloaded first (the third-party modules stay loaded, which only makes this fast).
"""

import importlib
import pkgutil
import sys

import pytest
from package_imports import file_imports, module_files  # the one reading of the package's imports

import funcnets

MODULES = sorted({"funcnets"} | {info.name for info in pkgutil.walk_packages(funcnets.__path__, "funcnets.")
                                  if not info.name.endswith("__main__")})


def _unload():
    for name in [n for n in sys.modules if n == "funcnets" or n.startswith("funcnets.")]:
        del sys.modules[name]


@pytest.fixture
def fresh_funcnets():
    saved = {n: m for n, m in sys.modules.items() if n == "funcnets" or n.startswith("funcnets.")}
    yield _unload
    _unload()
    sys.modules.update(saved)  # the other tests keep the classes they already hold


def test_the_module_list_covers_the_learner_packages():
    for package in ("funcnets.learn.form", "funcnets.learn.tensor", "funcnets.learn.smoothing",
                    "funcnets.learn.solvers", "funcnets.learn.sources"):
        assert package in MODULES


@pytest.mark.parametrize("name", MODULES)
def test_module_imports_first(name, fresh_funcnets):
    fresh_funcnets()
    importlib.import_module(name)


#: The learner's packages from the bottom up: each imports only from those at or below its rank
#: (docs/design.md, "The learner by idea").  Old flat paths (funcnets.learn.lstsq ...) are for
#: users; the package's own code names the modules that hold the names.
LEARN_ORDER = {"solution": 0, "_null_space": 0, "smoothing": 1, "tensor": 2, "sources": 3, "form": 4, "invert": 5,
               "fitted": 6, "solvers": 7}


@pytest.mark.parametrize("package", sorted(set(LEARN_ORDER) - {"solution", "invert", "fitted"}))
def test_learn_packages_import_downwards_only(package):
    wrong = []
    name = f"funcnets.learn.{package}"
    inside = [m for m in module_files() if m == name or m.startswith(f"{name}.")]
    for module in inside:
        for line, target in file_imports(module):
            if target != "funcnets.learn" and not target.startswith("funcnets.learn."):
                continue
            head = (target.split(".") + ["__init__"])[2]
            if head not in LEARN_ORDER:
                wrong.append(f"{module}:{line} imports {target}, an old path (or funcnets.learn itself)")
            elif LEARN_ORDER[head] > LEARN_ORDER[package]:
                wrong.append(f"{module}:{line} imports {target}, above {package}")
    assert not wrong, wrong
