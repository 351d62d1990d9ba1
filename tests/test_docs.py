"""The documentation: every public object documented, every numeric parameter with its unit, and the
Sphinx site built with warnings as errors holding an entry for every public name.

The public API is walked as in ``tests/test_public_api.py``. Two checks cover what the docstrings say:

* every public class, function and method has a docstring;
* every numeric parameter (annotated ``float``, ``int``, an array, ...) of a public function is named in
  its docstring (or its class's) with its unit in square brackets in its own description (the line that
  names it and the two after it): ``[s]``, ``[N m]``, ``[rad/s]``, ``[-]`` (dimensionless, counts,
  indices), ``[%]``, or free text such as ``[SI unit of each parameter]``. The bracket must open a word
  (after a space, ``(`` or the start of a line): an index expression such as ``x[i]`` is not a unit, and
  neither is a bare unit word. A CLI option's own ``help=`` text stands for its description. A unit
  suffix in the name (``duration_s``) is enough, and common counts (``n``, ``seed``, ``max_steps``, ...)
  need none. Every numeric field of a :class:`~aquarom.params.Params` class declares its unit and a
  description through ``param()``.

There is no list of exceptions: the API is fully documented, and the test fails for any gap.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import re
import typing
from pathlib import Path
from typing import Annotated, Any

import pytest
import typer  # the CLI's option type; a test command below reads its help
from test_public_api import _as_function, _class_members, _ours, _public_modules, _public_names

NUMERIC = re.compile(r"\b(float|int|ndarray|NDArray|ArrayLike|floating|integer|Real)\b")
# A unit is written in square brackets in the parameter's own description: ``[s]``, ``[N m]``, ``[rad/s]``,
# ``[-]``, ``[%]``, ``[units of the state]``. The bracket must open a word (after a space, an opening
# parenthesis or the start of the line), so an index expression such as ``x[i]`` is not a unit.
UNIT = re.compile(r"(?:^|(?<=[\s(]))\[[^\[\]\s][^\[\]]*\]")
UNIT_SUFFIX = re.compile(r"_(m|s|ms|rad|deg|rpm|pct|hz|n|n_m|m_s|rad_s|deg_s|w|a|v|j|us|kg|pa)$")
COUNT = re.compile(
    r"^(n|n_\w+|num_\w+|\w*_count|count|seed|seeds|threads|workers|\w*steps|max_iter\w*|maxiter|maxfev|index|"
    r"i|j|k|dpi|chunk\w*|starts|strokes|cycles|verbose|\w*frames|\w*size|popsize|ndim|width|height|every|"
    r"repeats|retries|order|digits|iterations|evaluations|budget|stacklevel|indent|nrows|ncols|limit|level)$"
)


def _public_callables() -> list[tuple[str, Any, type | None]]:
    """``(qualified name, object, owning class)`` of every public class, function and method, once each."""
    seen: set[int] = set()
    out: list[tuple[str, Any, type | None]] = []
    for modname in _public_modules():
        module = importlib.import_module(modname)
        for name in _public_names(module):
            obj = getattr(module, name, None)
            if inspect.isclass(obj):
                if id(obj) in seen or not obj.__module__.startswith("aquarom"):
                    continue
                seen.add(id(obj))
                out.append((f"{obj.__module__}.{obj.__qualname__}", obj, None))
                for member, func, _bound in _class_members(obj):
                    if _ours(func) and id(func) not in seen:
                        seen.add(id(func))
                        out.append((f"{obj.__module__}.{obj.__qualname__}.{member}", func, obj))
            elif (func := _as_function(obj)) is not None and _ours(func) and id(func) not in seen:
                seen.add(id(func))
                out.append((f"{func.__module__}.{func.__qualname__}", func, None))
    return out


ENTRY = re.compile(r"^\s*[\w*`, ]+:(\s|$)")  # a parameter's entry: ``name:`` or ``a, b:`` opening a line


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _mentions(doc: str, name: str) -> list[str]:
    """The description of ``name`` at each mention in ``doc``: the mention's line and up to two after it,
    up to a blank line or the next parameter's entry (``other:`` no deeper indented than the mention)."""
    lines = doc.splitlines()
    pat = re.compile(rf"(^|[\s`*(,\[]){re.escape(name)}([\s`:,)=\].]|$)")
    out = []
    for i, line in enumerate(lines):
        if not pat.search(line):
            continue
        own = [line]
        for nxt in lines[i + 1 : i + 3]:
            if not nxt.strip() or (ENTRY.match(nxt) and _indent(nxt) <= _indent(line)):
                break
            own.append(nxt)
        out.append(" ".join(own))
    return out


def _numeric(annotation: Any) -> bool:
    text = annotation if isinstance(annotation, str) else repr(annotation)
    return bool(NUMERIC.search(text.replace("bool", "")))


def param_problems(func: Any, owner: type | None) -> list[str]:
    """The numeric parameters of ``func`` whose docstring gives no unit (``"name (undocumented)"`` when not
    named at all)."""
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    try:  # resolved annotations, to read a CLI option's own help (``Annotated[float, typer.Option(help=...)]``)
        resolved = inspect.signature(func, eval_str=True).parameters
    except Exception:  # noqa: BLE001 - unresolvable annotations: no help to read
        resolved = {}
    doc = inspect.getdoc(func) or ""
    if owner is not None and func.__name__ == "__init__":
        doc += "\n" + (inspect.getdoc(owner) or "")
    out = []
    for p in sig.parameters.values():
        if p.name in ("self", "cls") or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) or not _numeric(p.annotation):
            continue
        if UNIT_SUFFIX.search(p.name) or COUNT.match(p.name):
            continue
        meta = getattr(resolved[p.name].annotation, "__metadata__", ()) if p.name in resolved else ()
        helps = [h for m in meta if isinstance(h := getattr(m, "help", None), str)]
        around = helps or _mentions(doc, p.name)  # a CLI option's own help, else the docstring's mentions
        if not around:
            out.append(f"{p.name} (undocumented)")
        elif not any(UNIT.search(t) for t in around):
            out.append(f"{p.name} (no unit)")
    return out


def field_problems(cls: type) -> list[str]:
    """Numeric fields of a Params class without ``param(unit=..., doc=...)``."""
    from aquarom.params import Params

    try:
        hints = typing.get_type_hints(cls)
    except Exception:  # noqa: BLE001 - unresolvable annotations: read the raw ones
        hints = {}
    out = []
    for f in dataclasses.fields(cls):
        tp = hints.get(f.name, f.type)
        if inspect.isclass(tp) and issubclass(tp, Params):
            continue
        if not _numeric(tp):
            continue
        spec = f.metadata.get("aquarom")
        if spec is None or not spec.unit or not spec.doc.strip():
            out.append(f.name)
    return out


def current_failures() -> set[str]:
    """Every failure of the rules above, as ``kind name`` lines."""
    from aquarom.params import Params

    failures: set[str] = set()
    for qualname, obj, owner in _public_callables():
        if not (inspect.getdoc(obj) or "").strip():
            failures.add(f"no-docstring {qualname}")
        if inspect.isclass(obj):
            if issubclass(obj, Params) and dataclasses.is_dataclass(obj):
                failures.update(f"no-unit {qualname}.{f}" for f in field_problems(obj))
            continue
        failures.update(f"no-unit {qualname}({p.split()[0]})" for p in param_problems(obj, owner))
    return failures


def test_public_api_is_documented_with_units() -> None:
    gaps = sorted(current_failures())
    assert not gaps, (
        f"{len(gaps)} public object(s) or parameter(s) are not documented (a docstring; a unit in square "
        "brackets for each numeric parameter, e.g. 'duration: run length [s]', '[-]' if dimensionless):\n  "
        + "\n  ".join(gaps)
    )


def test_the_unit_check_can_fail() -> None:
    def f(duration: float, gain: float, n: int, t_s: float, flag: bool = False) -> None:
        """Run.

        Parameters
        ----------
        duration:
            How long [s].
        gain:
            How strong.
        """

    assert param_problems(f, None) == ["gain (no unit)"]

    def g(x: float) -> None:
        """No parameters described."""

    assert param_problems(g, None) == ["x (undocumented)"]


def test_a_unit_is_a_bracket_in_the_parameters_own_description() -> None:
    def h(m: float, y: float, w: float, q: float, k_gain: float, state: float, p: float, r: float) -> None:
        """Parameters.

        Parameters
        ----------
        m:
            The mass, in kg (a bare unit word is not enough; nor is the name ``m`` itself).
        y:
            The ``y_out[i]`` sample (an index expression is not a unit).
        w:
            A weight.
        q:
            A charge [C] (a unit in the next entry does not count for the one above).
        k_gain:
            Stiffness [N m/rad].
        state:
            Offset [units of the state], free text.
        p, r:
            Ratios [-].
        """

    assert param_problems(h, None) == ["m (no unit)", "y (no unit)", "w (no unit)"]

    def cmd(
        dt: Annotated[float, typer.Option("--dt", help="Time step [s].")] = 1e-3,
        gain: Annotated[float, typer.Option("--gain", help="Gain of the loop.")] = 1.0,
    ) -> None:
        """A command; its options are described by their help."""

    assert param_problems(cmd, None) == ["gain (no unit)"]

    from aquarom.params import Params, param

    @dataclasses.dataclass(frozen=True)
    class P(Params):
        a: float = param(1.0, unit="m", doc="a length")
        b: float = param(1.0, unit="m")
        c: float = 2.0

    assert field_problems(P) == ["b", "c"]


# -- the built site ---------------------------------------------------------------------------------


def _inventory(html: Path) -> set[str]:
    from sphinx.util.inventory import InventoryFile

    with open(html / "objects.inv", "rb") as f:
        inv = InventoryFile.load(f, "", lambda base, uri: uri)
    names: set[str] = set()
    for kind, entries in inv.data.items() if hasattr(inv, "data") else inv.items():
        if kind.startswith("py:"):
            names.update(entries)
    return names


@pytest.mark.slow
@pytest.mark.docs
def test_docs_build_has_every_public_name(built_docs: Path) -> None:
    import aquarom_api  # docs/_ext (the fixture below puts it on sys.path)

    names = _inventory(built_docs)
    plan = aquarom_api.plan()
    assert len(plan) == len(_public_modules())
    missing = []
    for modname, rows in plan.items():
        if modname not in names:
            missing.append(modname)
        for name, _obj, home in rows:
            hmod, _, hname = home.partition(":")
            target = f"{hmod}.{hname or name}"
            if target not in names:
                missing.append(f"{modname}.{name} (documented as {target})")
    assert not missing, f"{len(missing)} public names without an API entry:\n  " + "\n  ".join(missing)
    pages = sorted((built_docs / "api").glob("aquarom*.html"))
    assert len(pages) == len(plan)


def _text(html_page: str) -> str:
    """The words of an HTML page: tags removed, entities and Sphinx's smart quotes undone, spaces joined."""
    import html

    text = html.unescape(re.sub(r"<[^>]+>", " ", html_page))
    text = text.replace("\u2019", "'").replace("\u2018", "'").replace("\u201c", '"').replace("\u201d", '"')
    text = text.replace("\u2013", "--").replace("\u2014", "---")
    return " ".join(text.split())


@pytest.mark.slow
@pytest.mark.docs
def test_generated_tables_follow_the_code(built_docs: Path) -> None:
    from aquarom.aqua.logs import LOG_SCHEMA
    from aquarom.params import Params, PresetRegistry
    from aquarom.results import Reason
    from aquarom.swimmer.metrics import METRICS

    aqua = (built_docs / "guides" / "aqua.html").read_text(encoding="utf-8")
    for c in LOG_SCHEMA.columns:
        assert c.name in aqua
    swimmer = (built_docs / "guides" / "swimmer.html").read_text(encoding="utf-8")
    assert all(m in swimmer for m in METRICS)
    from aquarom.families import models

    conventions = _text((built_docs / "conventions.html").read_text(encoding="utf-8"))
    assert all(m in conventions for m in models())  # the families table lists every model id
    tables = (built_docs / "tables.html").read_text(encoding="utf-8")
    text = _text(tables)
    for r in Reason:  # every member, its value and the start of its remedy
        assert r.label in text and (not r.hint or " ".join(r.hint.split())[:30] in text), r
    import aquarom_tables

    for where, _ in aquarom_tables.public_objects(Params):
        assert where in tables, where
    for where, reg in aquarom_tables.public_objects(PresetRegistry):
        assert where in tables, where
        assert all(n in tables for n in reg.names())


@pytest.mark.slow
@pytest.mark.docs
def test_gallery_has_every_example_and_its_figures(built_docs: Path) -> None:
    root = Path(__file__).resolve().parents[1]
    examples = sorted((root / "examples").glob("*.py"))
    index = (built_docs / "gallery" / "index.html").read_text(encoding="utf-8")
    for ex in examples:
        page = built_docs / "gallery" / f"{ex.stem}.html"
        assert page.is_file(), ex.name
        assert f"{ex.stem}.html" in index
    images = list((built_docs / "_images").glob("*.png"))
    assert len(images) >= 5  # the examples that write figures (aqua_gait, workbench_*, ...)


@pytest.fixture(autouse=True, scope="module")
def _ext_on_path() -> Any:
    import sys

    ext = str(Path(__file__).resolve().parents[1] / "docs" / "_ext")
    sys.path.insert(0, ext)
    yield
    sys.path.remove(ext)
