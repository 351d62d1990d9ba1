"""Self-contained HTML report of a reproduction run (figures embedded as PNG)."""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..jsonutil import to_jsonable

if TYPE_CHECKING:  # pragma: no cover
    from . import Section

__all__ = ["write_report"]

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
h1{font-size:1.6em} h2{border-bottom:2px solid #ddd;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;width:100%;font-size:.9em;margin:1em 0}
th,td{border:1px solid #ccc;padding:.35em .5em;vertical-align:top;text-align:left}
th{background:#f3f3f3} tr.differs td.status{background:#ffe3cc;font-weight:600}
tr.reproduced td.status{background:#dcf5dc;font-weight:600}
td.expl{max-width:32em;font-size:.92em} code{font-size:.95em}
figure{display:inline-block;margin:.5em;max-width:48%;vertical-align:top}
figure img{max-width:100%;border:1px solid #ddd} figcaption{font-size:.85em;color:#444}
.summary{background:#f7f7f7;padding:.6em 1em;border-radius:4px} pre{white-space:pre-wrap;background:#fee;padding:.5em}
"""


def _fmt(v: Any) -> str:
    v = to_jsonable(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list) and all(isinstance(x, (int, float)) for x in v):
        return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
    if isinstance(v, (dict, list)):
        return html.escape(json.dumps(v))
    return html.escape(str(v))


def _tol(t: dict) -> str:
    parts = []
    for k, v in t.items():
        if k == "why":
            continue
        parts.append(f"{k}: {_fmt(v)}")
    text = "; ".join(parts)
    if "why" in t:
        text += f"<br><small>{html.escape(str(t['why']))}</small>"
    return text


def write_report(out: Path, sections: list[Section], errors: list[tuple[str, str]], *, quick: bool = False) -> Path:
    """Write ``out/report.html``; returns its path."""
    n = sum(len(s.claims) for s in sections)
    n_ok = sum(c.reproduced for s in sections for c in s.claims)
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>aquarom reproduction report</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>aquarom: reproduction of the published models</h1>",
        f"<p class='summary'>{n} claims: <b>{n_ok} reproduced</b>, <b>{n - n_ok} differ</b> "
        f"(each with its evidence). Generated {now}{' in quick mode' if quick else ''}. "
        "A claim <i>differs</i> when our implementation of the paper's method, with the paper's stated "
        "parameters, does not give the published figure within the stated tolerance; the explanation says why.</p>",
    ]
    if errors:
        parts.append("<h2>Errors</h2>")
        for p, tb in errors:
            parts.append(f"<p><code>{html.escape(p)}</code> raised:</p><pre>{html.escape(tb)}</pre>")
    for s in sections:
        parts.append(f"<h2>{html.escape(s.title)}</h2><p>Paper: <code>{html.escape(s.paper)}</code>. "
                     f"{sum(c.reproduced for c in s.claims)}/{len(s.claims)} reproduced; {s.seconds:.1f} s.</p>")
        for note in s.notes:
            parts.append(f"<p>{html.escape(note)}</p>")
        parts.append(
            "<table><tr><th>id</th><th>where</th><th>claim</th><th>paper</th><th>ours</th>"
            "<th>unit</th><th>tolerance</th><th>status</th><th>explanation</th></tr>"
        )
        for c in s.claims:
            parts.append(
                f"<tr class='{c.status}'><td><code>{html.escape(c.id)}</code></td><td>{html.escape(c.where)}</td>"
                f"<td>{html.escape(c.claim)}</td><td>{_fmt(c.paper_value)}</td><td>{_fmt(c.our_value)}</td>"
                f"<td>{html.escape(c.unit)}</td><td>{_tol(dict(c.tolerance))}</td>"
                f"<td class='status'>{c.status}</td><td class='expl'>{html.escape(c.explanation or '')}</td></tr>"
            )
        parts.append("</table>")
        for t in s.tables:
            parts.append(f"<h3>{html.escape(t['title'])}</h3><table><tr>")
            parts.extend(f"<th>{html.escape(str(h))}</th>" for h in t["columns"])
            parts.append("</tr>")
            for row in t["rows"]:
                parts.append("<tr>" + "".join(f"<td>{_fmt(v)}</td>" for v in row) + "</tr>")
            parts.append("</table>")
        for f in s.figures:
            data = base64.b64encode(Path(f.path).read_bytes()).decode("ascii")
            parts.append(
                f"<figure><img alt='{html.escape(f.name)}' src='data:image/png;base64,{data}'>"
                f"<figcaption><b>{html.escape(f.name)}</b>: {html.escape(f.caption)}</figcaption></figure>"
            )
    parts.append("</body></html>")
    from ..dataio import atomic_path

    path = Path(out) / "report.html"
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(parts), encoding="utf-8")
    return path
