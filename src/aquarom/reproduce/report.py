"""Self-contained HTML report of a reproduction run (figures embedded as PNG).

One file, no external request of any kind (no font, script, style sheet or image
from elsewhere), readable with JavaScript off. What it holds, top to bottom:

* a summary per paper (citation, file) and per section: claims and counts per status,
  each section linked;
* a table of contents; every section has ``id = section key`` and every claim
  ``id = claim id`` exactly (``report.html#aqua.table1.pitch``);
* a filter by status and by paper (a few lines of inline JavaScript; without it the
  controls stay hidden and everything is shown);
* per section: notes, the claims (a table at wide widths, one card of label/value
  pairs per claim at narrow ones; the explanation spans the whole width under its
  claim), extra tables, figures;
* the errors of providers that failed.

Status is shown as a symbol, a word and a colour (:data:`STATUS_STYLE`); any status
string outside the known vocabulary is rendered as its text in a neutral style.
Figures open full size in a CSS ``:target`` overlay that reuses the same ``<img>``
(a link to a second copy of the data URI would double the file, and Chromium refuses
to navigate to ``data:`` URLs anyway).
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import re
import struct
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .. import refs
from ..dataio import atomic_path
from ..jsonutil import to_jsonable

if TYPE_CHECKING:  # pragma: no cover
    from . import Section

__all__ = ["write_report", "STATUS_STYLE", "status_label"]

#: status -> (symbol, text colour, background, accent, what it means). Text on background
#: is at least 7:1 (WCAG AAA); the accent (borders) at least 3:1 against white.
STATUS_STYLE: dict[str, tuple[str, str, str, str, str]] = {
    "reproduced": (
        "\u2713",
        "#0f5323",
        "#dff3e4",
        "#2e7d32",
        "our implementation gives the published value within the stated tolerance, from the paper's stated "
        "inputs alone: no parameter was tuned to this figure",
    ),
    "calibrated": (
        "\u25ce",
        "#0b4a7d",
        "#e0ecfa",
        "#1f6fb2",
        "a parameter was fitted to this published value (the claim names the parameter and the figure), so "
        "agreement is by construction: what is checked is the consistency of the calibration, not independent evidence",
    ),
    "illustrated": (
        "\u25c7",
        "#4f2d7f",
        "#efe7f9",
        "#7b52b3",
        "a demonstration on synthetic data made by the model itself, or a reconstruction the paper gives no "
        "numbers for: it shows the behaviour, it is no evidence of the paper's value",
    ),
    "differs": (
        "\u2717",
        "#8a1c00",
        "#fde4d9",
        "#c2410c",
        "our value does not agree with the published one within the stated tolerance (whatever the inputs' "
        "basis); the explanation gives the evidence",
    ),
    "not_checkable": (
        "\u2298",
        "#3a3a3a",
        "#ececec",
        "#707070",
        "the paper's data are not available: the claim says which data would decide it",
    ),
}
#: style of a status outside :data:`STATUS_STYLE`
OTHER_STYLE = ("\u2022", "#222222", "#ffffff", "#6b6b6b", "")

_ORDER = {s: i for i, s in enumerate(STATUS_STYLE)}


def status_label(status: str) -> str:
    """The word shown for a status (``not_checkable`` -> ``not checkable``)."""
    return str(status).replace("_", " ")


def _status_class(status: str) -> str:
    return f"st-{status}" if status in STATUS_STYLE else "st-other"


def _statuses(counts: Counter) -> list[str]:
    """Statuses present, known ones in vocabulary order, then the others alphabetically."""
    return sorted(counts, key=lambda s: (_ORDER.get(s, len(_ORDER)), str(s)))


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _badge(status: str, count: int | None = None) -> str:
    sym = (STATUS_STYLE.get(status) or OTHER_STYLE)[0]
    tip = (STATUS_STYLE.get(status) or OTHER_STYLE)[4]
    title = f" title='{_e(tip)}'" if tip else ""
    n = f" <span class='n'>{count}</span>" if count is not None else ""
    return (
        f"<span class='badge {_status_class(status)}'{title}><span class='sym' aria-hidden='true'>{sym}</span> "
        f"<span class='word'>{_e(status_label(status))}</span>{n}</span>"
    )


# -- values ---------------------------------------------------------------------------------------


def _num(x: Any) -> str:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return json.dumps(x) if not isinstance(x, str) else x
    return f"{x:.4g}"


def _plain(v: Any) -> str:
    """Compact text of a JSON value, floats to 4 significant digits."""
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_plain(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list):
        return "[" + ", ".join(_plain(x) for x in v) + "]"
    if v is None:
        return "none"
    return _num(v)


def _fmt(v: Any) -> str:
    """HTML of a claim value: numbers to 4 significant digits, a mapping as one line per key."""
    v = to_jsonable(v)
    if v is None:
        return "<span class='muted'>none</span>"
    if isinstance(v, dict):
        return (
            "".join(f"<span class='kv'><span class='k'>{_e(k)}:</span> {_e(_plain(x))}</span>" for k, x in v.items())
            or "{}"
        )
    return _e(_plain(v))


def _num_class(v: Any) -> str:
    v = to_jsonable(v)
    return " class='num'" if isinstance(v, (int, float)) and not isinstance(v, bool) else ""


def _tol(t: dict) -> str:
    parts = [f"{_e(k)}: {_fmt(v)}" for k, v in t.items() if k != "why"]
    return "; ".join(parts) or "<span class='muted'>none</span>"


def _citation(file: str) -> str:
    """The paper's citation from :mod:`aquarom.refs` (empty if it has no record)."""

    try:
        p = refs.by_file(file)
    except KeyError:
        return ""
    a = list(p.authors)
    who = ", ".join(a[:-1]) + " and " + a[-1] if len(a) > 1 else "".join(a)
    bits = [f"{_e(who)}." if who else "", f"<cite>{_e(p.title)}</cite>."]
    if p.venue:
        bits.append(f"{_e(p.venue)}.")
    if p.year:
        bits.append(f"{p.year}.")
    if p.doi:
        bits.append(f"doi:{_e(p.doi)}.")
    return " ".join(b for b in bits if b)


def _short(file: str) -> str:

    try:
        return refs.by_file(file).short()
    except KeyError:
        return ""


def _png_size(data: bytes) -> tuple[int, int] | None:
    if data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR":
        return struct.unpack(">II", data[16:24])
    return None


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.:-]+", "-", text).strip("-") or "figure"


# -- style and script -------------------------------------------------------------------------------


def _status_css() -> str:
    rules = []
    for s, (_, fg, bg, accent, _) in [*STATUS_STYLE.items(), ("other", OTHER_STYLE)]:
        rules.append(f".st-{s}{{--fg:{fg};--bg:{bg};--accent:{accent}}}")
    return "\n".join(rules)


_CSS = """
*,*::before,*::after{box-sizing:border-box}
[hidden]{display:none!important}
html{-webkit-text-size-adjust:100%}
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;line-height:1.45;color:#1d1d1d;
 background:#fff;margin:0 auto;padding:0 1rem 3rem;max-width:1560px}
a{color:#0b57a4} a:visited{color:#5a3597}
a:focus-visible,button:focus-visible,input:focus-visible,select:focus-visible,summary:focus-visible{outline:3px solid #0b57a4;outline-offset:2px}
h1{font-size:1.6rem;margin:1rem 0 .3rem} h2{font-size:1.3rem;border-bottom:2px solid #ddd;padding-bottom:.2em;margin:2rem 0 .6rem}
h3{font-size:1.08rem;margin:1.4rem 0 .4rem}
code{font-family:ui-monospace,"DejaVu Sans Mono",Menlo,Consolas,monospace;font-size:.9em}
p,li,dd,figcaption,summary,code,pre,cite{overflow-wrap:anywhere}
td,th,td code,th code{overflow-wrap:break-word}
table.claims td,table.claims th,table.claims code{overflow-wrap:anywhere}
.meta{color:#444;margin:.2rem 0 1rem}
.muted{color:#5c5c5c}
.quick{background:#fff4c2;border:1px solid #b58a00;padding:.1em .4em;border-radius:3px}
.layout{display:block}
nav#contents{font-size:.92rem;background:#f7f7f8;border:1px solid #e2e2e2;border-radius:6px;padding:.4rem .9rem;margin:0 0 1rem}
nav#contents h2{font-size:1rem;border:0;margin:.4rem 0}
nav#contents ol{margin:.2rem 0;padding-left:1.3em} nav#contents li{margin:.15rem 0}
nav#contents details{margin:.1rem 0 .3rem} nav#contents details li{font-size:.86rem}
nav#contents .badge{font-size:.78rem;padding:0 .3em}
nav#contents .sym{color:var(--accent);font-weight:700}
.badge{display:inline-block;white-space:nowrap;color:var(--fg);background:var(--bg);border:1px solid var(--accent);
 border-radius:999px;padding:.05em .5em;font-size:.85rem;font-weight:600;line-height:1.35}
.badge.st-other{border-style:dashed}
td.status .badge{white-space:normal;max-width:100%;border-radius:.8em;overflow-wrap:anywhere}
.badge .n{font-variant-numeric:tabular-nums}
.legend{margin:.4rem 0 1rem;padding-left:0;list-style:none} .legend li{margin:.25rem 0}
table{border-collapse:collapse;width:100%;font-size:.9rem;margin:.6rem 0 1rem}
th,td{border:1px solid #cfcfcf;padding:.35em .5em;vertical-align:top;text-align:left}
thead th{background:#f1f1f3} td.num,th.num{text-align:right;font-variant-numeric:tabular-nums}
.scroll{overflow-x:auto;max-width:100%}
.scroll>table.extra{width:auto;min-width:50%}
#summary table th.paper{background:#fafafa;font-weight:normal}
#summary table td:first-child{min-width:12em} #summary table thead .badge{white-space:normal} #summary table thead th.num{vertical-align:bottom}
#summary table td.zero{color:#6a6a6a}
#summary tr.paper-total td,#summary tr.paper-total th{font-weight:600}
#summary table tfoot td,#summary table tfoot th{font-weight:700;background:#f6f6f6}
#filters{background:#fff;border:1px solid #d8d8d8;border-radius:6px;
 padding:.45rem .7rem;margin:1rem 0;display:flex;flex-wrap:wrap;gap:.4rem .9rem;align-items:center;font-size:.9rem}
#filters fieldset{border:0;margin:0;padding:0;display:flex;flex-wrap:wrap;gap:.3rem .6rem;align-items:center}
#filters legend{float:left;font-weight:600;margin-right:.3rem}
#filters label{display:inline-flex;align-items:center;gap:.25rem;cursor:pointer}
#filters button,#filters select{font:inherit;padding:.15em .5em}
#filters label.paper{max-width:100%;min-width:0} #paper-filter{min-width:0;max-width:100%;flex:0 1 auto;text-overflow:ellipsis}
#filter-count{font-weight:600}
section.paper,.claim{scroll-margin-top:.6rem}
.vh{position:absolute!important;width:1px;height:1px;overflow:hidden;clip:rect(0 0 0 0);white-space:nowrap}
table.claims{table-layout:fixed}
table.claims col.c-status{width:11em} table.claims col.c-claim{width:27%} table.claims col.c-where{width:11%}
table.claims col.c-unit{width:6.5em} table.claims col.c-tol{width:15%}
table.claims td[data-label=Unit]{overflow-wrap:break-word}
table.claims tbody{border-top:2px solid #bdbdbd}
table.claims td.status{border-left:6px solid var(--accent)}
table.claims tr.expl td{border-left:6px solid var(--accent);background:#fcfcfc}
.cid{font-weight:600;text-decoration:none} .cid:hover{text-decoration:underline}
.ctext{margin-top:.2em}
.kv{display:block}.kv .k{color:#4a4a4a}
.explanation{margin:.1em 0;white-space:pre-line;max-width:110ch}
.why{margin:.3em 0 0;color:#444;font-size:.88rem;max-width:110ch}
.lbl{font-weight:600;color:#333}
.claim:target td{background:#fff9db}
.none-match{font-style:italic;color:#555}
.figures{display:flex;flex-wrap:wrap;gap:1rem;align-items:flex-start}
figure.fig{margin:.5rem 0;flex:1 1 100%;max-width:100%;min-width:0}
figure.fig .zoom{display:block;cursor:zoom-in;text-align:center}
figure.fig img{max-width:100%;height:auto;border:1px solid #ddd;background:#fff}
figure.fig .close{display:none}
figcaption{font-size:.88rem;color:#333;margin-top:.3rem}
figure.fig:target .zoom{position:fixed;inset:0;z-index:50;background:rgba(15,15,15,.92);overflow:auto;display:flex;
 padding:3rem 1rem 1rem;cursor:default}
figure.fig:target .zoom img{max-width:none;margin:auto;border:0}
figure.fig:target .close{display:block;position:fixed;top:.5rem;right:.8rem;z-index:51;background:#fff;color:#111;
 border-radius:4px;padding:.3em .8em;font-weight:700;text-decoration:none}
pre{white-space:pre-wrap;background:#fdeeee;border:1px solid #e9b9b9;padding:.5em;font-size:.82rem}
.errors summary{cursor:pointer}
@media (min-width:1100px){
 .layout{display:grid;grid-template-columns:15.5rem minmax(0,1fr);gap:1.4rem;align-items:start}
 nav#contents{position:sticky;top:.5rem;max-height:calc(100vh - 1rem);overflow:auto;margin-top:1rem}
}
@media (max-width:760px){
 body{padding:0 .6rem 2rem}
 #summary table, table.claims,#summary table tbody,table.claims tbody,#summary table tfoot,table.claims tfoot,#summary table tr,table.claims tr,#summary table td,table.claims td,#summary table th,table.claims th{display:block;width:auto}
 #summary table, table.claims{border:0}
 #summary table thead, table.claims thead,#summary table colgroup,table.claims colgroup{display:none}
 #summary table td, table.claims td,#summary table th,table.claims th{border:0;padding:.2em .4em}
 table.claims td[data-label]{position:relative;padding-left:7em;min-height:1.7em}
 table.claims td[data-label]::before{content:attr(data-label);position:absolute;left:.4em;top:.2em;width:6.3em;
  font-weight:600;color:#444}
 #summary table tr{display:flex;flex-wrap:wrap;gap:.15em .9em;align-items:baseline}
 #summary table tr>*:first-child{flex:1 1 100%}
 #summary table td.num{display:inline-flex;gap:.35em;text-align:left}
 #summary table td.num::before{content:attr(data-label);color:#444}
 #summary table td.zero{display:none}
 table.claims tbody{border:1px solid #cfcfcf;border-left:6px solid var(--accent);border-radius:4px;margin:0 0 .8rem;
  padding:.3em 0;background:#fff}
 table.claims td.status,table.claims tr.expl td{border-left:0;background:transparent}
 table.claims tr.expl td{border-top:1px solid #e4e4e4;margin-top:.3em;padding-top:.4em}
 #summary table tbody{border:1px solid #cfcfcf;border-radius:4px;margin:0 0 .7rem}
 #summary table tfoot{border:2px solid #bdbdbd;border-radius:4px}
 #summary table tr{border-top:1px solid #e4e4e4;padding:.2em 0}
}
@media print{
 body{max-width:none;padding:0;font-size:10pt}
 .layout{display:block}
 nav#contents,#filters,figure.fig .close{display:none!important}
 figure.fig:target .zoom{position:static;background:none;padding:0;display:block}
 figure.fig:target .zoom img{max-width:100%}
 .claim,figure,tr{break-inside:avoid} h2,h3{break-after:avoid}
 a{color:inherit;text-decoration:none}
 .badge,td.status,tr.expl td{-webkit-print-color-adjust:exact;print-color-adjust:exact}
 .scroll{overflow:visible}
}
"""

# Filter by status and by paper. Without JavaScript the controls stay hidden and every claim shows.
_JS = """
(function(){
var f=document.getElementById('filters');if(!f)return;f.hidden=false;
var claims=document.querySelectorAll('.claim'),secs=document.querySelectorAll('section.paper');
var boxes=f.querySelectorAll('input[name=status]'),paper=document.getElementById('paper-filter');
var out=document.getElementById('filter-count');
function apply(){var on={},shown=0,p=paper.value;boxes.forEach(function(b){on[b.value]=b.checked;});
secs.forEach(function(s){var sp=!p||s.getAttribute('data-paper')===p,n=0;s.hidden=!sp;
s.querySelectorAll('.claim').forEach(function(c){var v=sp&&on[c.getAttribute('data-status')]===true;c.hidden=!v;if(v)n++;});
var t=s.querySelector('table.claims'),m=s.querySelector('.none-match');if(t){t.hidden=!n;if(m)m.hidden=!!n;}shown+=n;});
out.textContent='Showing '+shown+' of '+claims.length+' claims';}
function set(only){boxes.forEach(function(b){b.checked=only===null||b.value===only;});apply();}
f.addEventListener('change',apply);
f.querySelectorAll('button[data-only]').forEach(function(b){b.addEventListener('click',function(){set(b.getAttribute('data-only'));});});
document.getElementById('filter-reset').addEventListener('click',function(){paper.value='';set(null);});
function reveal(){var id=decodeURIComponent(location.hash.slice(1)),el=id&&document.getElementById(id);
if(!el)return;for(var a=el;a;a=a.parentElement){if(a.hidden){paper.value='';set(null);el.scrollIntoView();return;}}}
window.addEventListener('hashchange',reveal);
document.addEventListener('keydown',function(e){if(e.key!=='Escape')return;var id=decodeURIComponent(location.hash.slice(1)),
el=id&&document.getElementById(id);if(el&&el.classList.contains('fig'))location.hash=el.querySelector('.close').getAttribute('href');});
apply();reveal();
})();
"""


# -- the page -------------------------------------------------------------------------------------------


def _provenance(c: Any) -> list[str]:
    """Paragraphs for a claim's needs, calibrated inputs, assumptions and sensitivity (if any)."""
    out = []
    if getattr(c, "needs", None):
        out.append(f"<p class='why'><span class='lbl'>Would decide it.</span> {_e(c.needs)}</p>")
    inputs = dict(getattr(c, "inputs", None) or {})
    cal = inputs.get("calibrated") or []
    if cal:
        items = "; ".join(
            f"{_e(k.get('parameter'))}, calibrated to {_e(k.get('figure'))} ({_e(', '.join(k.get('to') or ()))}) "
            f"in {_e(k.get('source'))}"
            for k in cal
        )
        out.append(f"<p class='why'><span class='lbl'>Calibrated inputs.</span> {items}</p>")
    assumptions = inputs.get("assumptions") or []
    if assumptions:
        items = "; ".join(f"{_e(a.get('name'))} ({_e(a.get('doc'))})" for a in assumptions)
        out.append(f"<p class='why'><span class='lbl'>Our assumptions.</span> {items}</p>")
    sens = list(getattr(c, "sensitivity", None) or [])
    if sens:
        items = "; ".join(
            f"{_e(x.get('alternative'))}: {_e(status_label(x.get('verdict', '')))}"
            + (f" ({_e(_plain(x['our_value']))})" if x.get("our_value") is not None else "")
            for x in sens
        )
        out.append(f"<p class='why'><span class='lbl'>Sensitivity.</span> {items}</p>")
    return out


def _claim_rows(c: Any) -> str:
    cid = _e(c.id)
    cls = _status_class(c.status)
    row = (
        f"<tbody class='claim {cls}' id='{cid}' data-status='{_e(c.status)}'><tr>"
        f"<td class='status' data-label='Status'>{_badge(c.status)}</td>"
        f"<td data-label='Claim'><a class='cid' href='#{cid}'><code>{cid}</code></a>"
        f"<div class='ctext'>{_e(c.claim)}</div></td>"
        f"<td data-label='Where'>{_e(c.where)}</td>"
        f"<td data-label='Paper'>{_fmt(c.paper_value)}</td><td data-label='Ours'>{_fmt(c.our_value)}</td>"
        f"<td data-label='Unit'>{_e(c.unit)}</td><td data-label='Tolerance'>{_tol(dict(c.tolerance))}</td></tr>"
    )
    tol = dict(c.tolerance)
    extra = []
    if c.explanation:
        extra.append(f"<p class='explanation'><span class='lbl'>Explanation.</span> {_e(c.explanation)}</p>")
    if tol.get("why"):
        extra.append(f"<p class='why'><span class='lbl'>Tolerance.</span> {_e(tol['why'])}</p>")
    extra.extend(_provenance(c))
    if extra:
        row += f"<tr class='expl'><td colspan='7'>{''.join(extra)}</td></tr>"
    return row + "</tbody>"


def _figure(f: Any, key: str) -> str:
    fid = _e(f"fig-{_slug(key)}-{_slug(f.name)}")
    caption = f"<b>{_e(f.name)}</b>: {_e(f.caption)}"
    try:
        data = Path(f.path).read_bytes()
    except OSError as exc:
        return (
            f"<figure class='fig missing'><p class='muted'>figure file {_e(f.path)} could not be read "
            f"({_e(exc.strerror or exc)})</p><figcaption>{caption}</figcaption></figure>"
        )
    size = _png_size(data)
    dims = f" width='{size[0]}' height='{size[1]}'" if size else ""
    basis = f" style='flex-basis:{size[0]}px'" if size else ""
    b64 = base64.b64encode(data).decode("ascii")
    return (
        f"<figure class='fig' id='{fid}'{basis}>"
        f"<a class='zoom' href='#{fid}' title='open full size'><img alt='{_e(f.name)}: {_e(f.caption)}'{dims} "
        f"src='data:image/png;base64,{b64}'></a>"
        f"<a class='close' href='#{fid}-cap' aria-label='close full-size figure'>\u2715 close</a>"
        f"<figcaption id='{fid}-cap'>{caption} <a class='open' href='#{fid}'>(full size)</a></figcaption></figure>"
    )


def _section(s: Any) -> str:
    key = _e(s.key)
    counts = Counter(c.status for c in s.claims)
    cite = _citation(s.paper)
    out = [
        f"<section class='paper' id='{key}' data-paper='{_e(s.paper)}'>",
        f"<h2><a href='#{key}' class='cid'>{_e(s.title)}</a></h2>",
        f"<p class='sec-meta'>Paper: <code>{_e(s.paper)}</code>"
        + (f" \u2014 {cite}" if cite else ".")
        + "<br>"
        + f"Section <code>{key}</code>, {len(s.claims)} claim{'s' if len(s.claims) != 1 else ''}"
        + (": " + " ".join(_badge(st, counts[st]) for st in _statuses(counts)) if counts else "")
        + f"; ran {s.seconds:.1f} s.</p>",
    ]
    out.extend(f"<p class='note'>{_e(n)}</p>" for n in s.notes)
    if s.claims:
        out.append(
            "<table class='claims'><colgroup><col class='c-status'><col class='c-claim'><col class='c-where'>"
            "<col class='c-paper'><col class='c-ours'><col class='c-unit'><col class='c-tol'></colgroup>"
            "<thead><tr><th scope='col'>Status</th><th scope='col'>Claim</th><th scope='col'>Where</th>"
            "<th scope='col'>Paper</th><th scope='col'>Ours</th><th scope='col'>Unit</th>"
            "<th scope='col'>Tolerance</th></tr></thead>"
        )
        out.extend(_claim_rows(c) for c in s.claims)
        out.append("</table><p class='none-match' hidden>No claim of this section matches the filter.</p>")
    else:
        out.append("<p class='muted'>No claims in this section.</p>")
    for t in s.tables:
        out.append(f"<h3>{_e(t['title'])}</h3><div class='scroll'><table class='extra'><thead><tr>")
        out.extend(f"<th scope='col'>{_e(h)}</th>" for h in t["columns"])
        out.append("</tr></thead><tbody>")
        for row in t["rows"]:
            out.append("<tr>" + "".join(f"<td{_num_class(v)}>{_fmt(v)}</td>" for v in row) + "</tr>")
        out.append("</tbody></table></div>")
    if s.figures:
        out.append("<div class='figures'>" + "".join(_figure(f, s.key) for f in s.figures) + "</div>")
    out.append("</section>")
    return "\n".join(out)


def _summary(sections: list[Section], totals: Counter, statuses: list[str], n_errors: int) -> str:
    head = "".join(f"<th scope='col' class='num'>{_badge(st)}</th>" for st in statuses)
    out = ["<section id='summary'><h2>Summary</h2>"]
    if statuses:
        out.append(
            "<ul class='legend'>"
            + "".join(
                f"<li>{_badge(st)} {_e((STATUS_STYLE.get(st) or OTHER_STYLE)[4] or 'a status this report does not know')}"
                "</li>"
                for st in statuses
            )
            + "</ul>"
        )
    out.append(
        f"<div class='scroll'><table><thead><tr><th scope='col'>Section</th>"
        f"<th scope='col' class='num'>Claims</th>{head}</tr></thead>"
    )
    papers: dict[str, list[Any]] = {}
    for s in sections:
        papers.setdefault(s.paper, []).append(s)
    for paper, secs in papers.items():
        cite = _citation(paper)
        out.append(
            f"<tbody><tr><th colspan='{2 + len(statuses)}' scope='rowgroup' class='paper'>"
            f"{cite + ' ' if cite else ''}<code>{_e(paper)}</code></th></tr>"
        )
        for s in secs:
            c = Counter(x.status for x in s.claims)
            cells = "".join(
                f"<td class='num{' zero' if not c[st] else ''}' data-label='{_e(status_label(st))}'>{c[st]}</td>"
                for st in statuses
            )
            out.append(
                f"<tr><td data-label='Section'><a href='#{_e(s.key)}'>{_e(s.title)}</a> "
                f"<code class='muted'>{_e(s.key)}</code></td>"
                f"<td class='num' data-label='Claims'>{len(s.claims)}</td>{cells}</tr>"
            )
        if len(secs) > 1:
            c = Counter(x.status for s in secs for x in s.claims)
            cells = "".join(
                f"<td class='num{' zero' if not c[st] else ''}' data-label='{_e(status_label(st))}'>{c[st]}</td>"
                for st in statuses
            )
            out.append(
                f"<tr class='paper-total'><th scope='row' data-label='Paper'>Paper total</th>"
                f"<td class='num' data-label='Claims'>{sum(c.values())}</td>{cells}</tr>"
            )
        out.append("</tbody>")
    cells = "".join(f"<td class='num' data-label='{_e(status_label(st))}'>{totals[st]}</td>" for st in statuses)
    out.append(
        f"<tfoot><tr><th scope='row' data-label='All'>All sections</th>"
        f"<td class='num' data-label='Claims'>{sum(totals.values())}</td>{cells}</tr></tfoot></table></div>"
    )
    if n_errors:
        out.append(
            f"<p><a href='#errors'>{n_errors} provider{'s' if n_errors != 1 else ''} failed</a>; "
            "their claims are absent.</p>"
        )
    out.append("</section>")
    return "\n".join(out)


def _contents(sections: list[Section], n_errors: int) -> str:
    out = ["<nav id='contents' aria-label='Contents'><h2>Contents</h2><ol>", "<li><a href='#summary'>Summary</a></li>"]
    if n_errors:
        out.append(f"<li><a href='#errors'>Errors ({n_errors})</a></li>")
    for s in sections:
        out.append(f"<li><a href='#{_e(s.key)}'>{_e(s.title)}</a>")
        if s.claims:
            out.append(f"<details><summary>{len(s.claims)} claim{'s' if len(s.claims) != 1 else ''}</summary><ol>")
            out.extend(
                f"<li><a href='#{_e(c.id)}'>{_e(c.id)}</a> "
                f"<span class='sym {_status_class(c.status)}' title='{_e(status_label(c.status))}' "
                f"aria-hidden='true'>{(STATUS_STYLE.get(c.status) or OTHER_STYLE)[0]}</span>"
                f"<span class='vh'> ({_e(status_label(c.status))})</span></li>"
                for c in s.claims
            )
            out.append("</ol></details>")
        out.append("</li>")
    out.append("</ol></nav>")
    return "\n".join(out)


def _filters(sections: list[Section], totals: Counter, statuses: list[str]) -> str:
    boxes = "".join(
        f"<label><input type='checkbox' name='status' value='{_e(st)}' checked> {_badge(st, totals[st])}</label>"
        for st in statuses
    )
    papers = list(dict.fromkeys(s.paper for s in sections))
    opts = "".join(
        f"<option value='{_e(p)}'>{_e(_short(p) + ': ' if _short(p) else '')}{_e(p)}</option>" for p in papers
    )
    only = "<button type='button' data-only='differs'>only differs</button>" if "differs" in statuses else ""
    return (
        f"<div id='filters' role='search' aria-label='Filter the claims' hidden>"
        f"<fieldset><legend>Status</legend>{boxes}</fieldset>"
        f"<label class='paper'>Paper <select id='paper-filter'><option value=''>all papers</option>{opts}</select></label>"
        f"{only}<button type='button' id='filter-reset'>show all</button>"
        f"<output id='filter-count' aria-live='polite'></output></div>"
    )


def _errors(errors: list[tuple[str, str]]) -> str:
    out = [
        "<section id='errors' class='errors'><h2>Errors</h2>",
        f"<p>{len(errors)} provider{'s' if len(errors) != 1 else ''} or claim function"
        f"{'s' if len(errors) != 1 else ''} raised; their claims are absent from the report.</p>",
    ]
    for p, tb in errors:
        last = next((ln for ln in reversed(tb.strip().splitlines()) if ln.strip()), "")
        out.append(
            f"<details open><summary><code>{_e(p)}</code> raised: {_e(last)}</summary><pre>{_e(tb)}</pre></details>"
        )
    out.append("</section>")
    return "\n".join(out)


def render(
    sections: list[Section],
    errors: list[tuple[str, str]],
    *,
    quick: bool | str = False,
    now: str | None = None,
    results_sha256: str | None = None,
) -> str:
    """The report's HTML (what :func:`write_report` writes).

    ``quick``: the run's mode (``"mixed"`` when the sections of a merged directory ran in both);
    ``results_sha256``: the SHA-256 of the ``results.json`` this report shows, named in a
    ``<meta name='aquarom-results-sha256'>`` so that a reader (or the next run) can check they match.
    """
    totals: Counter = Counter(c.status for s in sections for c in s.claims)
    statuses = _statuses(totals)
    n = sum(totals.values())
    now = now or _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    counts_text = ", ".join(f"{totals[st]} {status_label(st)}" for st in statuses)
    n_papers = len({s.paper for s in sections})
    parts = [
        "<!doctype html>",
        "<html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<meta name='aquarom-results-sha256' content='{results_sha256}'>" if results_sha256 else "",
        f"<title>aquarom reproduction report: {n} claims{' (' + counts_text + ')' if counts_text else ''}</title>",
        f"<style>{_CSS}{_status_css()}</style></head><body>",
        "<header id='top'><h1>aquarom: reproduction of the published models</h1>",
        f"<p class='meta'>{n} claims in {len(sections)} section{'s' if len(sections) != 1 else ''} from {n_papers} "
        f"paper{'s' if n_papers != 1 else ''}{': ' + _e(counts_text) if counts_text else ''}. Generated {_e(now)}"
        + (
            " <span class='quick'>quick mode (some sections)</span>"
            if quick == "mixed"
            else (" <span class='quick'>quick mode</span>" if quick else "")
        )
        + ". Each claim gives its evidence; a claim that differs says why.</p></header>",
        "<div class='layout'>",
        _contents(sections, len(errors)),
        "<main>",
        _summary(sections, totals, statuses, len(errors)),
        _filters(sections, totals, statuses) if n else "",
        _errors(errors) if errors else "",
        *(_section(s) for s in sections),
        "</main></div>",
        f"<script>{_JS}</script>",
        "</body></html>",
    ]
    return "\n".join(p for p in parts if p)


def write_report(out: Path, sections: list[Section], errors: list[tuple[str, str]], *, quick: bool = False) -> Path:
    """Write ``out/report.html`` (atomically); returns its path."""

    path = Path(out) / "report.html"
    text = render(sections, errors, quick=quick)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path
