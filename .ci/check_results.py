"""Check a reproduction output directory: results.json schema, report, every paper present."""

from __future__ import annotations

import json
import sys
from pathlib import Path

REQUIRED = {
    "id",
    "paper",
    "where",
    "claim",
    "paper_value",
    "our_value",
    "unit",
    "tolerance",
    "status",
    "basis",
    "inputs",
}
VERDICTS = ("reproduced", "calibrated", "illustrated", "differs", "not_checkable")
AGREES = {"paper": "reproduced", "calibrated": "calibrated", "illustration": "illustrated"}
PAPERS = {
    "aqua-flipper-rotational-model.txt",
    "trident-three-link-swimmer.txt",
    "underwater-quadruped-5r-legs.txt",
}


def main(out: str) -> int:
    d = Path(out)
    claims = json.loads((d / "results.json").read_text())
    problems: list[str] = []
    if not isinstance(claims, list) or not claims:
        problems.append("results.json is not a non-empty list")
        claims = []
    ids = [c.get("id") for c in claims]
    if len(set(ids)) != len(ids):
        problems.append("duplicate claim ids")
    for c in claims:
        missing = REQUIRED - set(c)
        if missing:
            problems.append(f"{c.get('id')}: missing keys {sorted(missing)}")
        cid, st = c.get("id"), c.get("status")
        if st not in VERDICTS:
            problems.append(f"{cid}: bad status {st!r}")
        if st in ("differs", "not_checkable") and not c.get("explanation"):
            problems.append(f"{cid}: {st} without explanation")
        if st == "not_checkable" and not c.get("needs"):
            problems.append(f"{cid}: not_checkable without 'needs' (the data that would decide it)")
        cal = (c.get("inputs") or {}).get("calibrated") or []
        if st == "calibrated" and not cal:
            problems.append(f"{cid}: calibrated without its calibration record (inputs.calibrated)")
        if c.get("basis") not in AGREES:
            problems.append(f"{cid}: bad basis {c.get('basis')!r}")
        elif st in AGREES.values() and st != AGREES[c["basis"]]:
            problems.append(f"{cid}: status {st!r} does not follow from basis {c['basis']!r}")
        if st == "reproduced" and any(cid in k.get("to", ()) or k.get("figure") == c.get("where") for k in cal):
            problems.append(f"{cid}: reproduced, but rests on a parameter calibrated to this figure")
    seen = {c.get("paper") for c in claims}
    for p in sorted(PAPERS - seen):
        problems.append(f"no claims from {p}")
    run = json.loads((d / "run.json").read_text())
    if run.get("errors"):
        problems.append(f"providers failed: {[e['provider'] for e in run['errors']]}")
    html = (d / "report.html").read_text()
    if "<table>" not in html:
        problems.append("report.html has no table")
    counts = ", ".join(f"{sum(c.get('status') == v for c in claims)} {v}" for v in VERDICTS)
    print(f"results.json: {len(claims)} claims, {counts}, papers: {', '.join(sorted(seen))}")
    for p in problems:
        print("PROBLEM:", p, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "results"))
