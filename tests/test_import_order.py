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


def _learn_imports(path):
    """``(line, target)`` of every import of a funcnets.learn module made by the file ``path``."""
    import ast

    module = ".".join(path.relative_to(ROOT).with_suffix("").parts)
    package = module.rsplit(".", 1)[0] if path.name != "__init__.py" else module.removesuffix(".__init__")
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package.split(".")[:len(package.split(".")) - node.level + 1]
            target = ".".join(base + ([node.module] if node.module else []))
            if target.startswith("funcnets.learn."):
                yield node.lineno, target


ROOT = __import__("pathlib").Path(funcnets.__file__).resolve().parent.parent


@pytest.mark.parametrize("package", sorted(set(LEARN_ORDER) - {"solution", "invert", "fitted"}))
def test_learn_packages_import_downwards_only(package):
    wrong = []
    for path in sorted((ROOT / "funcnets" / "learn" / package).glob("*.py")):
        for line, target in _learn_imports(path):
            head = target.split(".")[2]
            if head not in LEARN_ORDER:
                wrong.append(f"{path.name}:{line} imports the old path {target}")
            elif LEARN_ORDER[head] > LEARN_ORDER[package]:
                wrong.append(f"{path.name}:{line} imports {target}, above {package}")
    assert not wrong, wrong
