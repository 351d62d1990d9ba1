"""Sphinx directives that generate the docs' tables from the code, so no table is copied by hand.

Each directive renders a Markdown table (parsed by MyST in the page that uses it):

* ``{aquarom-params} dotted.path`` -- every field of a :class:`aquarom.params.Params` class or
  instance: name, default, unit, valid range, description (nested sets dotted), from the field
  metadata that :func:`aquarom.params.param` records.
* ``{aquarom-presets} dotted.path`` -- the presets of a :class:`aquarom.params.PresetRegistry`:
  name, description, source.
* ``{aquarom-schema} dotted.path`` -- the columns of a :class:`aquarom.dataio.TableSchema`.
* ``{aquarom-metrics} dotted.module`` -- a metrics module's ``METRIC_UNITS`` / ``METRIC_DOCS``
  (and ``BATCH_EXTRA_UNITS``).
* ``{aquarom-reasons}`` -- the :class:`aquarom.results.Reason` members, values and remedies.
* ``{aquarom-bibtex}`` -- :func:`aquarom.citation` as a BibTeX block.
* ``{aquarom-all-params}`` / ``{aquarom-all-presets}`` / ``{aquarom-all-schemas}`` -- every
  such object reachable from the public API (found by walking the public modules), one
  section each.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
import pkgutil
import typing
from typing import Any

from docutils import nodes
from docutils.parsers.rst import Directive
from docutils.statemachine import StringList

# -- finding things -----------------------------------------------------------------------------------


def resolve(path: str) -> Any:
    """The object at ``package.module.name`` (the longest importable module prefix, then attributes);
    a call or an index may follow: ``aquarom.aqua.preset('pitch')``, ``ROBOTS['paper']``."""
    cut = min((i for i in (path.find("("), path.find("[")) if i >= 0), default=-1)
    if cut >= 0:
        head = resolve(path[:cut])
        return eval("head" + path[cut:], {"head": head})  # noqa: S307 - our own docs' sources
    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(f"cannot resolve {path!r}")


def public_modules() -> list[str]:
    """Every module of aquarom without a ``_``-prefixed part in its name, sorted."""
    import aquarom

    names = ["aquarom"]
    for info in pkgutil.walk_packages(aquarom.__path__, prefix="aquarom."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return sorted(names)


def public_names(module: Any) -> list[str]:
    """``__all__``, or the names without a leading ``_`` defined in the module."""
    declared = getattr(module, "__all__", None)
    if declared is not None:
        return list(declared)
    return [
        n
        for n, obj in vars(module).items()
        if not n.startswith("_") and getattr(obj, "__module__", None) == module.__name__
    ]


def public_objects(kind: type) -> list[tuple[str, Any]]:
    """``(dotted name, object)`` of every public object (or class, for a class ``kind`` that is a type
    to subclass) of ``kind``, each once, under the deepest public module that exports it."""
    found: dict[int, tuple[str, Any]] = {}
    for modname in public_modules():
        module = importlib.import_module(modname)
        for name in public_names(module):
            obj = getattr(module, name, None)
            hit = (inspect.isclass(obj) and issubclass(obj, kind) and obj is not kind) or isinstance(obj, kind)
            if not hit:
                continue
            where = f"{modname}.{name}"
            if inspect.isclass(obj):
                where = f"{obj.__module__}.{obj.__qualname__}"
            old = found.get(id(obj))
            if old is None or where.count(".") > old[0].count("."):
                found[id(obj)] = (where, obj)
    return sorted(found.values(), key=lambda t: t[0])


# -- rendering ----------------------------------------------------------------------------------------


def cell(x: Any) -> str:
    text = str(x).replace("\n", " ").replace("|", "\\|")
    return text if text else " "


def table(header: list[str], rows: list[list[Any]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows]
    return out


def fmt_value(v: Any) -> str:
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return f"{v:.6g}"
    if isinstance(v, tuple | list):
        return "(" + ", ".join(fmt_value(x) for x in v) + ")"
    if isinstance(v, str):
        return f"`{v!r}`"
    if v is dataclasses.MISSING:
        return "(required)"
    return f"`{v!r}`"


def param_rows(cls_or_obj: Any, prefix: str = "") -> list[list[Any]]:
    """``[name, default, unit, range, description]`` per field, nested parameter sets dotted."""
    from aquarom.params import Params

    cls = cls_or_obj if inspect.isclass(cls_or_obj) else type(cls_or_obj)
    obj = None if inspect.isclass(cls_or_obj) else cls_or_obj
    if obj is None:
        try:
            obj = cls()
        except Exception:  # noqa: BLE001 - a class without defaults for every field: read the fields
            obj = None
    try:
        hints = typing.get_type_hints(cls)
    except Exception:  # noqa: BLE001
        hints = {}
    rows: list[list[Any]] = []
    for f in dataclasses.fields(cls):
        if obj is not None:
            value = getattr(obj, f.name)
        elif f.default is not dataclasses.MISSING:
            value = f.default
        elif f.default_factory is not dataclasses.MISSING:
            value = f.default_factory()
        else:
            value = dataclasses.MISSING
        tp = hints.get(f.name)
        if isinstance(value, Params) or (inspect.isclass(tp) and issubclass(tp, Params)):
            rows.extend(param_rows(value if isinstance(value, Params) else tp, prefix=f"{prefix}{f.name}."))
            continue
        spec = f.metadata.get("aquarom")
        rows.append(
            [
                f"`{prefix}{f.name}`",
                fmt_value(value),
                spec.unit if spec else "",
                spec.range_text() if spec else "",
                spec.doc if spec else "",
            ]
        )
    return rows


def params_table(obj: Any) -> list[str]:
    return table(["parameter", "default", "unit", "valid range", "description"], param_rows(obj))


def presets_table(reg: Any) -> list[str]:
    rows = []
    for name in reg.names():
        p = reg.info(name)
        rows.append([f"`{name}`", p.description, p.source])
    return [f"*{len(rows)} {reg.what} presets*", "", *table(["preset", "description", "source"], rows)]


def schema_table(schema: Any) -> list[str]:
    rows = []
    for c in schema.columns:
        desc = c.description
        if c.aliases:
            desc += " (also accepted: " + ", ".join(f"`{a}`" for a in c.aliases) + ")"
        bounds = ""
        if c.ge is not None or c.le is not None:
            lo = "-inf" if c.ge is None else f"{c.ge:g}"
            hi = "inf" if c.le is None else f"{c.le:g}"
            bounds = f"[{lo}, {hi}]"
        rows.append([f"`{c.name}`", c.unit, "yes" if c.required else "no", bounds, desc])
    out = table(["column", "unit", "required", "valid range", "description"], rows)
    notes = list(getattr(schema, "notes", ()) or ())
    if schema.time_column:
        notes.append(f"`{schema.time_column}` must increase strictly; at least {schema.min_rows} rows.")
    return [*out, "", *[f"* {n}" for n in notes]]


def metrics_table(module: Any) -> list[str]:
    units = module.METRIC_UNITS
    docs = getattr(module, "METRIC_DOCS", {})
    rows = [[f"`{n}`", u, docs.get(n, "")] for n, u in units.items()]
    extra = getattr(module, "BATCH_EXTRA_UNITS", {})
    rows += [[f"`{n}`", u, "added per run by a batch (`BatchResult.metrics`)"] for n, u in extra.items()]
    return table(["metric", "unit", "meaning"], rows)


def reasons_table() -> list[str]:
    from aquarom.results import Reason

    rows = [[f"`{m.label}`", int(m), f"`Reason.{m.name}`", m.hint or "(not a failure)"] for m in Reason]
    return table(["reason", "value", "member", "remedy (`Reason.hint`)"], rows)


# -- directives ---------------------------------------------------------------------------------------


class _Markdown(Directive):
    """Base: subclasses return Markdown lines; they are parsed by the page's parser (MyST)."""

    has_content = False
    required_arguments = 0
    optional_arguments = 1

    def lines(self) -> list[str]:  # pragma: no cover - abstract
        raise NotImplementedError

    def run(self) -> list[nodes.Node]:
        try:
            text = self.lines()
        except Exception as exc:  # noqa: BLE001 - reported as a build warning (an error under -W)
            raise self.error(f"{self.name}: {type(exc).__name__}: {exc}") from exc
        node = nodes.container(classes=["aquarom-generated"])
        source, line = self.state_machine.get_source_and_line(self.lineno)
        self.state.nested_parse(StringList(text, source=source), self.content_offset, node)
        return [node]


class ParamsDirective(_Markdown):
    required_arguments = 1

    def lines(self) -> list[str]:
        return params_table(resolve(self.arguments[0]))


class PresetsDirective(_Markdown):
    required_arguments = 1

    def lines(self) -> list[str]:
        return presets_table(resolve(self.arguments[0]))


class SchemaDirective(_Markdown):
    required_arguments = 1

    def lines(self) -> list[str]:
        return schema_table(resolve(self.arguments[0]))


class MetricsDirective(_Markdown):
    required_arguments = 1

    def lines(self) -> list[str]:
        return metrics_table(resolve(self.arguments[0]))


class ReasonsDirective(_Markdown):
    def lines(self) -> list[str]:
        return reasons_table()


class BibtexDirective(_Markdown):
    def lines(self) -> list[str]:
        import aquarom

        return ["```bibtex", *aquarom.citation().rstrip().splitlines(), "```"]


def _sections(kind: type, render: Any, level: str = "###") -> list[str]:
    out: list[str] = []
    for where, obj in public_objects(kind):
        out += [f"{level} `{where}`", ""]
        if inspect.isclass(obj):
            first = (inspect.getdoc(obj) or "").strip().split("\n\n")[0].replace("\n", " ")
            out += [f"{{py:class}}`~{where}`: {first}", ""]
        out += [*render(obj), ""]
    return out


class AllParamsDirective(_Markdown):
    def lines(self) -> list[str]:
        from aquarom.params import Params

        return _sections(Params, params_table)


class AllPresetsDirective(_Markdown):
    def lines(self) -> list[str]:
        from aquarom.params import PresetRegistry

        return _sections(PresetRegistry, presets_table)


class AllSchemasDirective(_Markdown):
    def lines(self) -> list[str]:
        from aquarom.dataio import TableSchema

        return _sections(TableSchema, schema_table)


DIRECTIVES = {
    "aquarom-params": ParamsDirective,
    "aquarom-presets": PresetsDirective,
    "aquarom-schema": SchemaDirective,
    "aquarom-metrics": MetricsDirective,
    "aquarom-reasons": ReasonsDirective,
    "aquarom-bibtex": BibtexDirective,
    "aquarom-all-params": AllParamsDirective,
    "aquarom-all-presets": AllPresetsDirective,
    "aquarom-all-schemas": AllSchemasDirective,
}


def setup(app: Any) -> dict[str, Any]:
    for name, cls in DIRECTIVES.items():
        app.add_directive(name, cls)
    app.connect("autodoc-process-docstring", preprocess_docstring, priority=400)  # before napoleon (500)
    app.connect("autodoc-process-docstring", process_docstring, priority=600)  # after it
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}


# -- the reproduction page ----------------------------------------------------------------------------


def results_file(root: Any = None) -> Any:
    """The ``results.json`` the reproduction page renders: ``$AQUAROM_DOCS_RESULTS``, else the first of
    ``results/``, ``.ci-out/results/`` (the main job's and CI's output) that exists; ``None`` if none."""
    import os
    from pathlib import Path

    root = Path(root) if root else Path(__file__).resolve().parents[2]
    env = os.environ.get("AQUAROM_DOCS_RESULTS")
    candidates = [Path(env)] if env else [root / "results" / "results.json", root / ".ci-out/results/results.json"]
    for c in candidates:
        if c.is_dir():
            c = c / "results.json"
        if c.is_file():
            return c
    return None


def _short(v: Any, n: int = 160) -> str:
    import json

    text = v if isinstance(v, str) else json.dumps(v, default=str)
    return text if len(text) <= n else text[: n - 1] + "…"


def md_text(x: Any) -> str:
    """Free text (a claim, an explanation) as literal Markdown: no emphasis, links or raw HTML."""
    text = str(x)
    for ch in "\\`*_[]<>#$":
        text = text.replace(ch, "\\" + ch)
    return text


def reproduction_lines() -> list[str]:
    import json
    from collections import Counter

    from aquarom import refs

    path = results_file()
    if path is None:
        return [
            "```{note}",
            "No `results.json` was found when these pages were built, so the claims are not listed here.",
            "Run `aquarom reproduce all --out results` (or `--quick`), then rebuild the docs: the page",
            "reads `results/results.json`, `.ci-out/results/results.json`, or the file named by",
            "`$AQUAROM_DOCS_RESULTS`.",
            "```",
        ]
    claims = json.loads(path.read_text(encoding="utf-8"))
    if isinstance(claims, dict):
        claims = claims.get("claims", [])
    status = lambda c: c.get("verdict") or c.get("status") or "?"  # noqa: E731 - older files have "status"
    out = [f"Rendered from `{path.name}` ({len(claims)} claims) when these pages were built.", ""]
    by_paper: dict[str, list[dict[str, Any]]] = {}
    for c in claims:
        by_paper.setdefault(c.get("paper", "?"), []).append(c)
    summary = []
    for paper, cs in by_paper.items():
        counts = Counter(status(c) for c in cs)
        try:
            title = refs.by_file(paper).title
        except KeyError:
            title = paper
        summary.append([title, len(cs), ", ".join(f"{k}: {v}" for k, v in sorted(counts.items()))])
    out += table(["paper", "claims", "by verdict"], summary) + [""]
    for paper, cs in by_paper.items():
        try:
            title = refs.by_file(paper).title
        except KeyError:
            title = paper
        out += [f"### {title}", ""]
        rows = [
            [
                f"`{c.get('id', '?')}`",
                md_text(c.get("where", "")),
                md_text(c.get("claim", "")),
                md_text(_short(c.get("paper_value"))),
                md_text(_short(c.get("our_value"))),
                f"**{status(c)}**",
                md_text(c.get("explanation", "")),
            ]
            for c in cs
        ]
        out += table(["claim", "where", "what", "paper", "ours", "verdict", "explanation"], rows) + [""]
    return out


class ReproductionDirective(_Markdown):
    def lines(self) -> list[str]:
        from pathlib import Path

        # re-read this page when the results change (or, while there are none, on every build)
        env = self.state.document.settings.env
        path = results_file()
        env.note_dependency(str(path) if path else str(Path(env.srcdir).parent / "results" / "results.json"))
        return reproduction_lines()


DIRECTIVES["aquarom-reproduction"] = ReproductionDirective


def families_table() -> list[str]:
    """One row per family of :data:`aquarom.families.FAMILIES`: package, CLI group, target, model ids."""
    from aquarom import reproduce
    from aquarom.families import FAMILIES

    rows = []
    for fam in FAMILIES.values():
        target = f"`{fam.name}`" if fam.name in reproduce.TARGETS else ""
        rows.append(
            [
                fam.description,
                fam.paper.short(),
                f"`{fam.package}`",
                f"`aquarom {fam.name}`",
                target,
                ", ".join(f"`{m}`" for m in fam.models()),
            ]
        )
    return table(["family", "paper", "package", "CLI group", "reproduction target", "model ids"], rows)


class FamiliesDirective(_Markdown):
    def lines(self) -> list[str]:
        return families_table()


class ListDirective(_Markdown):
    """``{aquarom-list} dotted.path``: a sequence of strings as a bullet list (literal text)."""

    required_arguments = 1

    def lines(self) -> list[str]:
        return [f"* {md_text(item)}" for item in resolve(self.arguments[0])]


DIRECTIVES["aquarom-families"] = FamiliesDirective
DIRECTIVES["aquarom-list"] = ListDirective


# -- docstrings: bars are absolute values, not substitutions -----------------------------------------

_SPANS = __import__("re").compile(r"(:[\w:.-]+:`[^`]*`|``[^`]*``|`[^`]*`_?)")


def escape_bars(line: str) -> str:
    """Escape ``|`` outside inline literals and roles: aquarom's docstrings write ``|v|`` for an
    absolute value and use no reStructuredText substitutions. Table rows and line blocks (a line
    starting with ``|`` or ``+``) are left alone."""
    stripped = line.strip()
    table_row = stripped.startswith("|") and stripped.endswith("|") and stripped.count("|") > 2
    if "|" not in line or table_row or stripped.startswith(("| ", "+-", "+=")):
        return line
    parts = _SPANS.split(line)
    for i in range(0, len(parts), 2):  # the even parts are outside literals and roles
        parts[i] = __import__("re").sub(r"(?<!\\)\|", r"\\|", parts[i])
    return "".join(parts)


def process_docstring(app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    if what in ("data", "attribute") and not inspect.isclass(obj) and not callable(obj):
        # a constant without a doc comment would show its value's class docstring (dict's, a dataclass's)
        tdoc = type(obj).__doc__
        own = inspect.cleandoc(tdoc) if isinstance(tdoc, str) else ""
        if own and "\n".join(lines).strip() == own.strip():
            lines[:] = []
            return
    in_math = False
    indent = 0
    for i, line in enumerate(lines):
        s = line.lstrip()
        if in_math:
            if s and len(line) - len(s) <= indent:
                in_math = False
            else:
                continue
        if s.startswith((".. math::", ".. code-block::", ".. code::")) or s.endswith("::"):
            in_math, indent = True, len(line) - len(s)
            if s.startswith(".. "):
                continue
        lines[i] = escape_bars(line)


# -- docstrings: aquarom's numpydoc dialect, before napoleon reads it ---------------------------------

_FIELD_SECTIONS = ("parameters", "other parameters", "attributes", "keyword arguments")
_ENTRY = __import__("re").compile(r"^(\s*)(\*{0,2}[A-Za-z_][\w]*(?:\s*,\s*\*{0,2}[A-Za-z_][\w]*)*):(\s+\S.*)?$")


def _names_of(obj: Any, what: str) -> set[str] | None:
    """Parameter and attribute names a Parameters / Attributes entry may name (``None``: unknown)."""
    names: set[str] = set()
    try:
        target = obj.__init__ if inspect.isclass(obj) else obj
        names.update(inspect.signature(target).parameters)
    except (TypeError, ValueError):
        pass
    if inspect.isclass(obj):
        names.update(dir(obj))
        for klass in obj.__mro__:
            names.update(getattr(klass, "__annotations__", {}))
        if dataclasses.is_dataclass(obj):
            names.update(f.name for f in dataclasses.fields(obj))
    return names or None


def numpydoc_dialect(lines: list[str], names: set[str] | None) -> list[str]:
    """Two habits of aquarom's docstrings that napoleon would misread, rewritten in standard numpydoc:

    * ``name: description`` on one line in a Parameters / Attributes section (napoleon would take the
      description for the type) becomes ``name`` and the description indented below it;
    * a paragraph after the entries that names no parameter (prose closing the section) starts a
      ``Notes`` section instead of being read as more entries.
    """
    out: list[str] = []
    in_sec, indent = False, 0
    n = len(lines)
    i = 0
    while i < n:
        line = lines[i]
        nxt = lines[i + 1] if i + 1 < n else ""
        s = line.strip()
        if s and nxt.strip() and set(nxt.strip()) == {"-"} and len(nxt.strip()) >= len(s) - 1:
            in_sec = s.lower() in _FIELD_SECTIONS
            indent = len(line) - len(line.lstrip())
            out += [line, nxt]
            i += 2
            continue
        if in_sec and s and len(line) - len(line.lstrip()) == indent:
            m = _ENTRY.match(line)
            first = m.group(2).split(",")[0].strip(" *") if m else s.split()[0].strip("*`:")
            bare = bool(__import__("re").match(r"^\*{0,2}\w+$", s))
            prev_blank = not out or not out[-1].strip()
            named = names is None or first in names
            if prev_blank and (not (m or bare) or not named):
                out += [" " * indent + "Notes", " " * indent + "-----"]
                in_sec = False
                out.append(line)
                i += 1
                continue
            if m and m.group(3):
                out.append(f"{m.group(1)}{m.group(2)}")
                out.append(" " * (indent + 4) + m.group(3).strip())
                i += 1
                continue
        out.append(line)
        i += 1
    return out


def preprocess_docstring(app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    if what in ("module",):
        return
    lines[:] = numpydoc_dialect(list(lines), _names_of(obj, what))
