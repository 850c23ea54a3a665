"""How funcnets' modules import one another, read from their source with :mod:`ast`.

The one reading of the package's imports for tests/test_package.py (no core module imports
``funcnets.display``), tests/test_import_order.py (the learner's packages import downwards only)
and docs/design_pictures.py (the package picture of docs/design.md).  A helper of the tests, kept
beside them and out of the installed package, since no user needs it; tests/test_design_pictures.py
checks its reading against the compiled bytecode (``IMPORT_NAME``), which it does not use.

Every ``import`` and ``from ... import`` counts, at module level or inside a function (as the code
can run it); ``from .pkg import name`` imports the module ``pkg.name`` where that is one, else
``pkg``; a module importing itself is left out.
"""

import ast
from functools import lru_cache
from pathlib import Path

import funcnets

__all__ = ["PACKAGE", "module_files", "file_imports", "module_imports"]

PACKAGE = Path(funcnets.__file__).resolve().parent


def _module_name(path):
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@lru_cache(maxsize=1)
def module_files():
    """``{module name: path}`` of every file of the package (a package by its ``__init__.py``)."""
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _target(name, files):
    """The module of ``files`` that the dotted ``name`` (a module or a name in one) is, or None."""
    while name and name not in files:
        name = name.rpartition(".")[0]
    return name or None


def file_imports(module):
    """``[(line, imported module), ...]``: each funcnets module that ``module``'s file imports, in file order."""
    files = module_files()
    path = files[module]
    here = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = here.split(".")[:len(here.split(".")) - node.level + 1] if node.level else []
            source = ".".join(base + ([node.module] if node.module else []))
            names = [f"{source}.{a.name}" for a in node.names]
        else:
            continue
        found += [(node.lineno, t) for t in (_target(n, files) for n in names) if t not in (None, module)]
    return sorted(found)


def module_imports():
    """The import graph of the package's modules: ``{module: {imported module, ...}}``."""
    return {module: {target for _, target in file_imports(module)} for module in module_files()}
