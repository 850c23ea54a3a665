"""The old flat paths of the learner's moved modules (``funcnets.learn.spec`` is
``funcnets.learn.form.spec``): one table, ``funcnets.learn._MOVED``, and one import hook.

Oracles: the import system itself (``importlib``, ``sys.modules``, ``pickle``) in fresh
processes, and the list of old paths that were files before the hook replaced them.
"""

import json
import os
import subprocess
import sys
import textwrap

import funcnets.learn as learn

#: Every old path that was a file of its own (``funcnets/learn/spec.py`` ...) before the table.
OLD_PATHS = ("_fit", "constraints", "context", "distributed", "gauge", "learners", "linear_form", "linearize",
             "lp", "lstsq", "nonlinear", "outer", "problem", "projection", "rank", "registry", "roughness",
             "selected_inverse", "spec", "system", "tensor_block", "tensor_gcv", "tensor_result")


def _fresh(code):
    """The JSON that ``code`` prints last, run in a fresh process (no funcnets module loaded)."""
    run = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                         timeout=300, env=dict(os.environ, MPLBACKEND="Agg"))
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


def test_the_table_names_every_old_path_and_a_module_that_exists():
    assert sorted(learn._MOVED) == sorted(OLD_PATHS)
    for old in OLD_PATHS:
        assert not os.path.exists(os.path.join(os.path.dirname(learn.__file__), f"{old}.py")), old


def test_an_old_path_imported_first_is_the_moved_module_itself():
    got = _fresh(f"""
        import importlib, json, sys
        found = {{}}
        for old, moved in {dict(learn._MOVED)!r}.items():
            for name in [n for n in sys.modules if n.startswith("funcnets")]:  # each first, on its own
                del sys.modules[name]
            module = importlib.import_module("funcnets.learn." + old)
            new = importlib.import_module("funcnets.learn." + moved)
            found[old] = [module is new, module.__name__, module.__spec__.name,
                          sys.modules["funcnets.learn." + old] is new, getattr(sys.modules["funcnets.learn"], old) is new]
        print(json.dumps(found))
        """)
    for old in OLD_PATHS:
        new = f"funcnets.learn.{learn._MOVED[old]}"
        assert got[old] == [True, new, new, True, True], old


def test_from_imports_pickles_and_unknown_names_under_the_old_paths():
    got = _fresh("""
        import importlib, json, pickle, sys
        from funcnets.learn.linear_form import LinearForm, Block
        from funcnets.learn import tensor_block, roughness
        from funcnets.learn.form.spec import ModelSpec
        # a pickle written when the class lived at the old path
        old = pickle.dumps(Block("f", 0, 3), protocol=0).replace(
            b"funcnets.learn.form.linear_form", b"funcnets.learn.linear_form")
        del sys.modules["funcnets.learn.linear_form"]
        back = pickle.loads(old)
        try:
            importlib.import_module("funcnets.learn.no_such_module")
            missing = None
        except ModuleNotFoundError as err:
            missing = err.name
        hooks = sum(type(f).__name__ == "_OldPath" for f in sys.meta_path)
        print(json.dumps([LinearForm.__module__, tensor_block.__name__, roughness.__name__,
                          type(back).__module__, back.size, missing, hooks]))
        """)
    assert got == ["funcnets.learn.form.linear_form", "funcnets.learn.tensor._block",
                   "funcnets.learn.smoothing._penalty", "funcnets.learn.form.linear_form", 3,
                   "funcnets.learn.no_such_module", 1]


def test_the_hook_is_installed_once_when_funcnets_is_imported_again():
    got = _fresh("""
        import json, sys
        import funcnets.learn
        for name in [n for n in sys.modules if n.startswith("funcnets")]:
            del sys.modules[name]
        import funcnets.learn.spec as spec
        print(json.dumps([sum(type(f).__name__ == "_OldPath" for f in sys.meta_path), spec.__name__]))
        """)
    assert got == [1, "funcnets.learn.form.spec"]
