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
