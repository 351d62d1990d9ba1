"""Write the API reference pages before Sphinx reads the sources: one page per public module.

A page holds the module's docstring, an ``autosummary`` table of every name in its ``__all__``
(or, without ``__all__``, of the public names it defines) and the full autodoc entry of each
name whose *home* it is. Every object is documented once, at its home: the module that defines
it when that module is public and exports it, otherwise the deepest public module that exports it
(a package re-exporting a submodule's names links to the submodule's entries).

The pages go to ``docs/api/`` (generated, not in git) and are rewritten only when their text changes,
so an incremental build re-reads only what changed.
"""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path
from typing import Any

from aquarom_tables import public_modules, public_names

HERE = Path(__file__).resolve().parent
API_DIR = HERE.parent / "api"


def _defined_in(obj: Any) -> str | None:
    if inspect.isclass(obj) or inspect.isfunction(obj):
        return obj.__module__
    py_func = getattr(obj, "py_func", None)  # numba dispatcher
    if inspect.isfunction(py_func):
        return py_func.__module__
    return None


def _key(obj: Any, name: str) -> Any:
    """What makes two exports the same object: identity, and for a constant its name too (equal small
    ints and strings are one object in CPython, yet different constants)."""
    if _defined_in(obj) is not None or inspect.ismodule(obj):
        return id(obj)
    return (id(obj), name)


def _assigns(modname: str, name: str) -> bool:
    """Does the module's own source assign ``name`` at top level (``NAME = ...``, ``NAME: T = ...``)?"""
    import re

    try:
        source = inspect.getsource(importlib.import_module(modname))
    except (OSError, TypeError):
        return False
    return re.search(rf"^{re.escape(name)}\s*[:=]", source, re.M) is not None


def _kind(obj: Any) -> str:
    if inspect.isclass(obj):
        if issubclass(obj, BaseException):
            return "exception"
        return "class"
    if inspect.isfunction(obj) or inspect.isfunction(getattr(obj, "py_func", None)):
        return "function"
    if inspect.ismodule(obj):
        return "module"
    return "data"


def plan() -> dict[str, list[tuple[str, Any, str]]]:
    """``{module: [(name, object, home module), ...]}`` for every public module."""
    modules = public_modules()
    exported: dict[str, list[tuple[str, Any]]] = {}
    for m in modules:
        mod = importlib.import_module(m)
        exported[m] = [(n, getattr(mod, n)) for n in public_names(mod) if hasattr(mod, n)]
    exporters: dict[Any, list[tuple[str, str]]] = {}
    for m, items in exported.items():
        for n, obj in items:
            exporters.setdefault(_key(obj, n), []).append((m, n))
    home: dict[Any, tuple[str, str]] = {}
    for key, where in exporters.items():
        obj = next(o for (m, n) in where[:1] for nn, o in exported[m] if nn == n)
        defined = _defined_in(obj)
        own = [(m, n) for m, n in where if m == defined and n == getattr(obj, "__name__", n)]
        if not own and defined is None:  # a constant: where its module's source assigns it
            own = [(m, n) for m, n in where if _assigns(m, n)]
        if own:
            home[key] = max(own, key=lambda mn: (mn[0].count("."), mn[0]))
        else:
            home[key] = max(where, key=lambda mn: (mn[0].count("."), mn[0]))
    out: dict[str, list[tuple[str, Any, str]]] = {}
    for m, items in exported.items():
        rows = []
        for n, obj in items:
            if inspect.ismodule(obj):
                continue  # submodules have their own page
            hm, hn = home[_key(obj, n)]
            rows.append((n, obj, hm if hn == n else f"{hm}:{hn}"))
        out[m] = rows
    return out


def _title(text: str, ch: str = "=") -> list[str]:
    return [text, ch * len(text), ""]


def module_page(modname: str, rows: list[tuple[str, Any, str]], children: list[str]) -> str:
    lines = _title(modname)
    lines += [f".. automodule:: {modname}", "   :no-members:", ""]
    if children:
        lines += [".. rubric:: Submodules", "", ".. toctree::", "   :maxdepth: 1", ""]
        lines += [f"   {c}" for c in children]
        lines += [""]
    if rows:
        lines += [".. rubric:: Public names", "", ".. autosummary::", "   :nosignatures:", ""]
        for n, _obj, hm in rows:
            if ":" in hm:  # exported here under another name: link to the documented one
                hmod, hname = hm.split(":")
                rel = hmod[len(modname) + 1 :] if hmod.startswith(modname + ".") else hmod
                lines.append(f"   ~{rel}.{hname}")
            elif hm == modname:  # autosummary resolves it in the current module
                lines.append(f"   {n}")
            elif hm.startswith(modname + "."):  # below the current module: autosummary wants it relative
                lines.append(f"   ~{hm[len(modname) + 1 :]}.{n}")
            else:
                lines.append(f"   ~{hm}.{n}")
        lines += [""]
    own = [(n, obj) for n, obj, hm in rows if hm == modname]
    for n, obj in own:
        kind = _kind(obj)
        if kind in ("class", "exception"):
            lines += [f".. auto{kind}:: {modname}.{n}", "   :members:", "   :show-inheritance:", ""]
        elif kind == "function":
            lines += [f".. autofunction:: {modname}.{n}", ""]
        else:
            lines += _data_entry(modname, n, obj)
    return "\n".join(lines) + "\n"


def _data_entry(modname: str, name: str, obj: Any) -> list[str]:
    """A module constant: its ``#:`` comment (where the module has one) and its type, not its value's
    class docstring (what autodata would repeat for every instance of a documented class)."""
    from sphinx.pycode import ModuleAnalyzer

    try:
        doc = ModuleAnalyzer.for_module(modname).find_attr_docs().get(("", name), [])
    except Exception:  # noqa: BLE001 - no source to analyse
        doc = []
    tp = type(obj)
    tname = tp.__qualname__ if tp.__module__ == "builtins" else f"{tp.__module__}.{tp.__qualname__}"
    out = [f".. py:data:: {name}", f"   :type: {tname}", ""]
    out += [f"   {line}" for line in doc if line.strip()] or [f"   A :py:class:`{tname}`."]
    return [*out, ""]


def write_pages(app: Any = None) -> int:
    """Write ``docs/api/*.rst`` and ``docs/api/index.md``; returns the number of module pages."""
    API_DIR.mkdir(exist_ok=True)
    pages = plan()
    modules = sorted(pages)
    wanted: dict[Path, str] = {}
    for m in modules:
        prefix = m + "."
        children = [c for c in modules if c.startswith(prefix) and "." not in c[len(prefix) :]]
        wanted[API_DIR / f"{m}.rst"] = module_page(m, pages[m], children)
    top = ["aquarom"]  # each module page lists its submodules (one toctree per document)
    n_names = sum(len(r) for r in pages.values())
    index = [
        "# API reference",
        "",
        f"One page per public module ({len(modules)} modules, {n_names} public names, each documented",
        "once where it is defined; a package's table links to its submodules' entries). Public means: in",
        "the `__all__` of a module whose dotted name has no `_`-prefixed part. Generated at build time",
        "by `docs/_ext/aquarom_api.py`.",
        "",
        "```{toctree}",
        ":maxdepth: 1",
        "",
        *top,
        "```",
        "",
    ]
    wanted[API_DIR / "index.md"] = "\n".join(index)
    for path, text in wanted.items():
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
    for stale in API_DIR.glob("*.rst"):
        if stale not in wanted:
            stale.unlink()
    return len(modules)


def setup(app: Any) -> dict[str, Any]:
    app.connect("builder-inited", write_pages)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
