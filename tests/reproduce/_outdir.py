"""Checks of a reproduction output directory: whole, consistent, nothing stale, no leftovers."""

from __future__ import annotations

import hashlib
import html
import json
import re
from pathlib import Path


def report_claims(out: Path) -> dict[str, str]:
    """``{claim id: status}`` as ``report.html`` shows them."""
    text = (Path(out) / "report.html").read_text(encoding="utf-8")
    return {
        html.unescape(i): html.unescape(s)
        for i, s in re.findall(r"<tbody class='claim [^']*' id='([^']*)' data-status='([^']*)'>", text)
    }


def check(out: Path, *, killed: bool = False) -> list[dict]:
    """Assert ``out`` is whole and consistent; returns the claims of ``results.json``.

    results.json parses and the report shows exactly its claims with their statuses (and names
    its SHA-256); run.json is aquarom's layout and holds the same claims; every figure file is
    referenced and every referenced one exists; no temporary file or staging folder is left (after a
    kill, ``killed=True``: none is visible; hidden ones, ``.*``, are the next run's to clean).
    """
    out = Path(out)
    raw = (out / "results.json").read_text(encoding="utf-8")
    claims = json.loads(raw)
    assert isinstance(claims, list)
    assert report_claims(out) == {c["id"]: c["status"] for c in claims}
    sha = hashlib.sha256(raw.encode()).hexdigest()
    assert f"<meta name='aquarom-results-sha256' content='{sha}'>" in (out / "report.html").read_text()
    state = json.loads((out / "run.json").read_text())
    assert state["program"] == "aquarom reproduce" and state["layout"] == 1
    in_state = [c for s in state["sections"] for r in s["records"] for c in r["claims"]]
    if not (killed and state.get("pending")):  # a killed run's journal may be ahead of its last report
        assert in_state == claims and not state.get("pending")
    assert [s["claims"] for s in state["sections"]] == [
        sum(len(r["claims"]) for r in s["records"]) for s in state["sections"]
    ]
    referenced = {f["file"] for s in state["sections"] for r in s["records"] for f in r["figures"]}
    figs = [p for p in (out / "figures").glob("*") if not p.name.startswith(".")] if (out / "figures").exists() else []
    assert {f"figures/{p.name}" for p in figs} == referenced
    everything = [*out.iterdir(), *out.glob("figures/*")]
    visible = [p.name for p in everything if not p.name.startswith(".") and ".tmp" in p.name]
    hidden = [p.name for p in everything if p.name.startswith(".")]
    assert not visible, visible
    if not killed:
        assert not hidden, hidden
    return claims
