"""Check a reproduction output directory: results.json schema, report, every paper present."""

from __future__ import annotations

import json
import sys
from pathlib import Path

REQUIRED = {"id", "paper", "where", "claim", "paper_value", "our_value", "unit", "tolerance", "status"}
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
        if c.get("status") not in ("reproduced", "differs"):
            problems.append(f"{c.get('id')}: bad status {c.get('status')!r}")
        if c.get("status") == "differs" and not c.get("explanation"):
            problems.append(f"{c.get('id')}: differs without explanation")
    seen = {c.get("paper") for c in claims}
    for p in sorted(PAPERS - seen):
        problems.append(f"no claims from {p}")
    run = json.loads((d / "run.json").read_text())
    if run.get("errors"):
        problems.append(f"providers failed: {[e['provider'] for e in run['errors']]}")
    html = (d / "report.html").read_text()
    if "<table>" not in html:
        problems.append("report.html has no table")
    n_ok = sum(c.get("status") == "reproduced" for c in claims)
    print(
        f"results.json: {len(claims)} claims, {n_ok} reproduced, {len(claims) - n_ok} differ, "
        f"papers: {', '.join(sorted(seen))}"
    )
    for p in problems:
        print("PROBLEM:", p, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "results"))
