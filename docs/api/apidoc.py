"""Write the API reference (``docs/api/generated/*.rst``) from the ``__all__`` lists.

One page per public module or package of funcnets that has an ``__all__``
(no part of its dotted name starts with ``_``). Each page opens with the
module's docstring and a table of every name in its ``__all__``, linked to
where the name is documented. A name is documented once, in full, on the page
of the shallowest module below ``funcnets`` that exports it (``Network`` on
``funcnets.network``, not on ``funcnets`` nor ``funcnets.network.graph``);
the other pages that export it link there. A module's page lists its public
submodules, so the pages form one tree under ``funcnets``.

:func:`write_pages` is run by ``docs/conf.py`` before every build; it rewrites
a page only when its text changes, so an unchanged reference is not rebuilt.
"""

import importlib
import inspect
import os
import pkgutil
import types
from pathlib import Path

#: Packages first in the order of the pipeline, then the rest alphabetically.
ORDER = ("funcnets.network", "funcnets.simplify", "funcnets.bases", "funcnets.learn",
         "funcnets.surface", "funcnets.models")
#: Values whose repr is longer than this are not shown.
MAX_VALUE = 60


def public_modules(package="funcnets"):
    """The names of the public modules of ``package`` (itself included) that define ``__all__``.

    A moved module's old path (the module itself under another name: ``funcnets.learn.spec``
    is ``funcnets.learn.form.spec``) is not a page of its own; see :func:`moved_modules`.
    """
    return [n for n in _public_names(package) if hasattr(importlib.import_module(n), "__all__")
            and importlib.import_module(n).__name__ == n]


def moved_modules(package="funcnets"):
    """``{old path: module name}`` of the public paths that are a moved module under its old name
    (a file of its own, or a name of ``funcnets.learn._MOVED``, which the import system resolves)."""
    learn = importlib.import_module("funcnets.learn")
    names = _public_names(package) + [f"{learn.__name__}.{old}" for old in learn._MOVED
                                      if not old.startswith("_") and package in ("funcnets", "funcnets.learn")]
    return {n: importlib.import_module(n).__name__ for n in names if importlib.import_module(n).__name__ != n}


def _public_names(package):
    root = importlib.import_module(package)
    names = [package] + sorted(info.name for info in pkgutil.walk_packages(root.__path__, package + "."))
    return [n for n in names if not any(part.startswith("_") for part in n.split("."))]


def exported(modules):
    """``{module: [(name, object), ...]}`` in the order of each ``__all__``."""
    result = {}
    for modname in modules:
        module = importlib.import_module(modname)
        result[modname] = [(name, getattr(module, name)) for name in module.__all__]
    return result


def _home_key(modname, top):
    return (modname == top, modname.count("."), modname)


def homes(table, top="funcnets"):
    """``{(name, id(obj)): modname}``: where each exported object is documented in full."""
    home = {}
    for modname in sorted(table, key=lambda m: _home_key(m, top)):
        for name, obj in table[modname]:
            if not isinstance(obj, types.ModuleType):
                home.setdefault((name, id(obj)), modname)
    return home


def aliases(table, home):
    """``{"funcnets.Network": "funcnets.network.Network", ...}``: every exported path of a name
    that is not where it is documented, to where it is (modules: to themselves); and a name
    alone (``"Step"``) when one object is exported under it."""
    documented = {}
    for (name, _), modname in home.items():
        documented.setdefault(name, set()).add(f"{modname}.{name}")
    result = {name: paths.pop() for name, paths in documented.items() if len(paths) == 1}
    for modname, names in table.items():
        for name, obj in names:
            if isinstance(obj, types.ModuleType):
                if obj.__name__ != f"{modname}.{name}":
                    result[f"{modname}.{name}"] = obj.__name__
            elif home[(name, id(obj))] != modname:
                result[f"{modname}.{name}"] = f"{home[(name, id(obj))]}.{name}"
    return result


def _summary(text):
    """The first paragraph of ``text``, on one line."""
    paragraph = inspect.cleandoc(text or "").split("\n\n")[0]
    return " ".join(paragraph.split())


def _attribute_docs(table, name, obj):
    """The ``#:`` comment (or following string) that documents the data ``name``, from any module exporting it."""
    from sphinx.pycode import ModuleAnalyzer
    from sphinx.errors import PycodeError

    for modname, names in table.items():
        if (name, id(obj)) not in {(n, id(o)) for n, o in names}:
            continue
        try:
            docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
        except PycodeError:
            continue
        if ("", name) in docs:
            return list(docs[("", name)])
    return []


def _kind(obj):
    if isinstance(obj, types.ModuleType):
        return "mod"
    if inspect.isclass(obj):
        return "exc" if issubclass(obj, BaseException) else "class"
    if inspect.isroutine(inspect.unwrap(obj)):  # functools.cache wrappers included
        return "func"
    return "data"


def _target(name, obj, home):
    if isinstance(obj, types.ModuleType):
        return obj.__name__
    return f"{home[(name, id(obj))]}.{name}"


def _heading(title):
    # "-": the level of the sections of a numpydoc docstring (Examples), which the module's
    # docstring above may have: these are their siblings.
    return [title, "-" * len(title), ""]


def _table(rows):
    lines = [".. list-table::", "   :widths: 30 70", "   :class: funcnets-api-table", ""]
    for link, summary in rows:
        lines += [f"   * - {link}", f"     - {summary}" if summary else "     -"]
    return lines + [""]


def _entry(modname, name, obj, table):
    """The full documentation of ``modname.name``."""
    full = f"{modname}.{name}"
    kind = _kind(obj)
    if kind == "class":
        return [f".. autoclass:: {full}", "   :members:", ""]
    if kind == "exc":
        return [f".. autoexception:: {full}", "   :show-inheritance:", ""]
    if kind == "func":
        return [f".. autofunction:: {full}", ""]
    lines = [f".. py:data:: {name}", f"   :module: {modname}"]
    value = repr(obj)
    if len(value) <= MAX_VALUE and "\n" not in value:
        lines.append(f"   :value: {value}")
    lines.append("")
    doc = _attribute_docs(table, name, obj)
    lines += [f"   {line}" if line else "" for line in doc]
    return lines + [""]


def _children(modname, modules):
    depth = modname.count(".") + 1
    kids = [m for m in modules if m.startswith(modname + ".") and m.count(".") == depth]
    first = [m for m in ORDER if m in kids]
    return first + sorted(m for m in kids if m not in first)


def page(modname, table, home, modules):
    """The reST text of the page of ``modname``."""
    module = importlib.import_module(modname)
    title = modname
    lines = [title, "=" * len(title), ""]
    lines += [f".. automodule:: {modname}", "   :no-members:", ""]
    kids = _children(modname, modules)
    if kids:
        lines += _heading("Modules")
        lines += _table((f":doc:`{kid}`", _summary(importlib.import_module(kid).__doc__)) for kid in kids)
        lines += [".. toctree::", "   :hidden:", ""] + [f"   {kid}" for kid in kids] + [""]
    rows = []
    for name, obj in table[modname]:
        target = _target(name, obj, home)
        role = "mod" if isinstance(obj, types.ModuleType) else "obj"
        doc = obj.__doc__ if _kind(obj) != "data" else "\n".join(_attribute_docs(table, name, obj))
        rows.append((f":py:{role}:`{name} <{target}>`", _summary(doc)))
    if rows:  # a package whose names live in its modules has none of its own
        lines += _heading("Names") + _table(rows)
    own = [(name, obj) for name, obj in table[modname]
           if not isinstance(obj, types.ModuleType) and home[(name, id(obj))] == modname]
    if own:
        lines += _heading("Reference")
        for name, obj in own:
            lines += _entry(modname, name, obj, table)
    return "\n".join(lines).rstrip() + "\n"


def _write_if_changed(path, text):
    if path.exists() and path.read_text(encoding="utf-8") == text:
        return
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def write_pages(outdir, package="funcnets"):
    """Write one page per public module into ``outdir``; remove pages of modules that are gone.

    Returns
    -------
    dict
        :func:`aliases`: the other paths of the documented names, for cross-references.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    modules = public_modules(package)
    table = exported(modules)
    home = homes(table, package)
    for modname in modules:
        _write_if_changed(outdir / f"{modname}.rst", page(modname, table, home, modules))
    for old in outdir.glob("*.rst"):
        if old.stem not in modules:
            old.unlink()
    result = aliases(table, home)
    for old, new in moved_modules(package).items():  # an old path's names link where the module's do
        result[old] = new
        for name, _ in table.get(new, ()):
            result[f"{old}.{name}"] = result.get(f"{new}.{name}", f"{new}.{name}")
    return result
