"""Every public function and method of aquarom is fully annotated (parameters and return).

Public means: reachable from a public module (no ``_``-prefixed part in its dotted name) as a
name in its ``__all__`` (or, in a module without ``__all__``, a name without a leading ``_``
defined in that module); for a public class, its own methods, properties, class and static
methods whose name has no leading ``_`` (plus ``__init__``, ``__new__``, ``__call__`` written in
the class). Only code in ``src/aquarom`` is checked (not what dataclasses or NamedTuple generate,
not re-exported third-party objects). ``self``/``cls`` need no annotation. Compiled numba kernels
are checked through their Python function.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

import aquarom

SRC = Path(aquarom.__file__).resolve().parent
DUNDER_CHECKED = ("__init__", "__new__", "__call__")


def _public_modules() -> list[str]:
    names = ["aquarom"]
    for info in pkgutil.walk_packages(aquarom.__path__, prefix="aquarom."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return sorted(names)


def _public_names(module: ModuleType) -> list[str]:
    declared = getattr(module, "__all__", None)
    if declared is not None:
        return list(declared)
    return [
        n
        for n, obj in vars(module).items()
        if not n.startswith("_") and getattr(obj, "__module__", None) == module.__name__
    ]


def _ours(func: Any) -> bool:
    """Is this a Python function whose code is in src/aquarom (not generated, not third-party)?"""
    code = getattr(inspect.unwrap(func), "__code__", None)
    if code is None:
        return False
    try:
        return Path(code.co_filename).resolve().is_relative_to(SRC)
    except (OSError, ValueError):
        return False


def _as_function(obj: Any) -> Callable[..., Any] | None:
    if inspect.isfunction(obj):
        return obj
    py_func = getattr(obj, "py_func", None)  # a numba dispatcher
    if inspect.isfunction(py_func):
        return py_func
    return None


def _missing(func: Callable[..., Any], *, bound: bool) -> list[str]:
    """What is not annotated: parameter names (``*args``, ``**kwargs`` spelled so) and ``return``."""
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    params = list(sig.parameters.values())
    if bound and params and params[0].kind in (params[0].POSITIONAL_ONLY, params[0].POSITIONAL_OR_KEYWORD):
        params = params[1:]  # self / cls
    out = []
    for p in params:
        if p.annotation is inspect.Parameter.empty:
            out.append(("*" if p.kind is p.VAR_POSITIONAL else "**" if p.kind is p.VAR_KEYWORD else "") + p.name)
    if sig.return_annotation is inspect.Signature.empty:
        out.append("return")
    return out


def _class_members(cls: type) -> Iterator[tuple[str, Callable[..., Any], bool]]:
    """``(name, function, bound)`` for the methods ``cls`` itself defines."""
    for name, attr in vars(cls).items():
        if name.startswith("_") and name not in DUNDER_CHECKED:
            continue
        if isinstance(attr, staticmethod):
            yield name, attr.__func__, False
        elif isinstance(attr, classmethod):
            yield name, attr.__func__, True
        elif isinstance(attr, property):
            for part, f in (("", attr.fget), (".setter", attr.fset)):
                if f is not None:
                    yield name + part, f, True
        elif hasattr(attr, "func") and type(attr).__name__ == "cached_property":
            yield name, attr.func, True
        elif (f := _as_function(attr)) is not None:
            yield name, f, True


def _unannotated() -> tuple[dict[str, list[str]], int]:
    """``({qualified name: what is missing}, how many functions were checked)``."""
    seen: set[int] = set()
    problems: dict[str, list[str]] = {}
    checked = 0

    def check(qualname: str, func: Callable[..., Any], bound: bool) -> None:
        nonlocal checked
        if id(func) in seen or not _ours(func):
            return
        seen.add(id(func))
        checked += 1
        missing = _missing(func, bound=bound)
        if missing:
            problems[qualname] = missing

    for modname in _public_modules():
        module = importlib.import_module(modname)
        for name in _public_names(module):
            obj = getattr(module, name, None)
            if inspect.isclass(obj):
                if id(obj) in seen or not obj.__module__.startswith("aquarom"):
                    continue
                seen.add(id(obj))
                for member, func, bound in _class_members(obj):
                    check(f"{obj.__module__}.{obj.__qualname__}.{member}", func, bound)
            elif (func := _as_function(obj)) is not None:
                check(f"{func.__module__}.{func.__qualname__}", func, False)
    return problems, checked


def test_every_public_function_and_method_is_annotated() -> None:
    problems, checked = _unannotated()
    assert checked > 50, f"only {checked} public functions found: the walk is broken"
    lines = [f"{q}: {', '.join(m)}" for q, m in sorted(problems.items())]
    by_package: dict[str, int] = {}
    for q in problems:
        pkg = ".".join(q.split(".")[:2])
        by_package[pkg] = by_package.get(pkg, 0) + 1
    summary = ", ".join(f"{p} {n}" for p, n in sorted(by_package.items()))
    if problems:
        pytest.fail(
            f"{len(problems)} of {checked} public functions/methods lack annotations ({summary}); "
            "missing per function:\n  " + "\n  ".join(lines),
            pytrace=False,
        )


def test_the_check_sees_a_missing_annotation() -> None:
    def f(a: int, b, *args, c: int = 0, **kw) -> None: ...

    def g(a: int):
        return a

    assert _missing(f, bound=False) == ["b", "*args", "**kw"]
    assert _missing(g, bound=False) == ["return"]

    class C:
        def m(self, x: int) -> int:
            return x

        @property
        def p(self):
            return 1

    members = {n: _missing(fn, bound=b) for n, fn, b in _class_members(C)}
    assert members == {"m": [], "p": ["return"]}
