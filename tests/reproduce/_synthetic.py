"""Sections for the report tests: a small synthetic run, and a loader for a finished run's directory."""

from __future__ import annotations

import html
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from aquarom.claims import Figure, Section, compare_exact, compare_number, inconsistent
from aquarom.refs import AQUA, QUADRUPED

STATUSES = ("reproduced", "calibrated", "illustrated", "differs", "not_checkable", "a-status-from-the-future")

LONG = (
    (
        "The paper contradicts itself: Table I gives pitch 200 ms and roll 250 ms, the text of section III roll "
        "'around 200 ms' and pitch 'still an excellent response time (250 ms)'. We follow the text: its two "
        "statements agree with each other and section VI says the roll body 'starts rotation much faster'. "
    )
    * 6
    + "Unbreakable: "
    + "x" * 180
    + " and an id: aqua.response_time.table_vs_text.with.a.very.long.suffix."
)


@dataclass(frozen=True)
class FakeClaim:
    """A claim with any status string (``Claim`` refuses one outside its vocabulary; the report reads fields)."""

    id: str
    paper: str
    where: str
    claim: str
    paper_value: Any
    our_value: Any
    unit: str
    tolerance: dict = field(default_factory=dict)
    status: str = "reproduced"
    explanation: str | None = None
    details: dict = field(default_factory=dict)

    @property
    def reproduced(self) -> bool:
        return self.status == "reproduced"


def _figure(out: Path, name: str, width_in: float, height_in: float) -> Figure:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(width_in, height_in), dpi=100)
    ax.plot([0, 1, 2, 3], [0, 1, 0.5, 2], label="ours")
    ax.plot([0, 1, 2, 3], [0.2, 0.9, 0.7, 1.8], "--", label="paper")
    ax.set_title(name)
    ax.legend()
    path = out / "figures" / f"{name}.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return Figure(name, "ours against the paper, a caption long enough to wrap on a phone.", path)


def synthetic_sections(out: Path) -> tuple[list[Section], list[tuple[str, str]]]:
    """Three sections (two papers and one paper without a record), every status, a failed provider."""
    a, q = AQUA.file, QUADRUPED.file
    claims_a = [
        compare_number(
            "aqua.table1.pitch",
            paper=a,
            where="Table I",
            claim="pitch response time",
            paper_value=200,
            our_value=250,
            unit="ms",
            rel=0.05,
            why_tolerance="5 %: the paper gives round numbers",
            if_differs=LONG,
        ),
        compare_number(
            "aqua.text.pitch_response_time",
            paper=a,
            where="section III",
            claim="pitch response time",
            paper_value=250,
            our_value=250.0000001,
            unit="ms",
            rel=0.05,
            why_tolerance="round numbers",
        ),
        FakeClaim(
            "aqua.fit.k1",
            a,
            "Table II",
            "K1 fitted to the 100 % log",
            1.25,
            1.2500004,
            "-",
            {"rel": 0.01, "why": "fitted"},
            "calibrated",
            "Calibrated: the fit targets this value.",
        ),
        FakeClaim(
            "aqua.fig6.shape",
            a,
            "Fig. 6",
            "step response shape",
            "overshoot then plateau",
            "see figure",
            "-",
            {"match": "visual"},
            "illustrated",
            "Shown in the figure below.",
        ),
        inconsistent(
            "aqua.response_time.table_vs_text",
            paper=a,
            where="Table I vs section III",
            claim="response times of pitch and roll",
            paper_value={"Table I": {"pitch_ms": 200, "roll_ms": 250}, "section III": {"roll_ms": 200}},
            our_value={"pitch_ms (preset 'pitch')": 249.9999999921125, "roll_ms": 199.99999999323228},
            unit="ms",
            explanation="Table and text disagree. " + LONG,
        ),
    ]
    claims_q = [
        compare_exact(
            "quadruped.fig8.direction",
            paper=q,
            where="Fig. 8",
            claim="walking direction",
            paper_value="forward",
            our_value="forward",
        ),
        FakeClaim(
            "quadruped.sec5.power",
            q,
            "section 5",
            "peak power",
            42.0,
            None,
            "W",
            {"abs": 1, "why": "-"},
            "not_checkable",
            "The paper gives no torque log, so the power cannot be computed.",
        ),
        FakeClaim(
            "quadruped.sec6.future",
            q,
            "section 6",
            "a claim with a status the report does not know",
            1,
            1,
            "-",
            {"match": "exact"},
            "a-status-from-the-future",
            None,
        ),
        compare_number(
            "quadruped.table1.depth_integral",
            paper=q,
            where="Table 1",
            claim="penetration depth",
            paper_value=0.031,
            our_value=0.0123456789,
            unit="m",
            abs=0.002,
            rel=0.1,
            why_tolerance="figure reading accuracy",
            if_differs="Integral model gives a shallower depth.",
        ),
    ]
    claims_x = [
        FakeClaim(
            "other.paper.claim.with.many.dots.in.its.id.and.more.dots",
            "no-such-paper.txt",
            "p. 3",
            "a claim of a paper without a record in aquarom.refs",
            [1.0, 2.0],
            [1.1, 2.1],
            "m",
            {"range": [0.9, 2.2], "why": "range"},
            "differs",
            LONG,
        ),
    ]
    sections = [
        Section(
            "aqua",
            "AQUA six-flipper robot (synthetic)",
            a,
            claims_a,
            figures=[_figure(out, "aqua_wide", 16, 5), _figure(out, "aqua_small", 5, 4)],
            notes=["Conventions: positive pitch = nose up. " * 5],
            tables=[
                {
                    "title": "A wide extra table",
                    "columns": [f"column {i}" for i in range(14)],
                    "rows": [[i * 1.23456 for i in range(14)], ["text"] * 14],
                }
            ],
            seconds=1.5,
        ),
        Section(
            "quadruped.multibody",
            "Quadruped multibody (synthetic)",
            q,
            claims_q,
            figures=[_figure(out, "quadruped_mb_small", 5, 4)],
            seconds=0.25,
        ),
        Section("other", "A paper without a citation record", "no-such-paper.txt", claims_x),
    ]
    errors = [
        (
            "aquarom.fake.reproduce:reproduce",
            "Traceback (most recent call last):\n  File ...\nRuntimeError: boom " + "y" * 200,
        )
    ]
    return sections, errors


def all_claims(sections: list[Section]) -> list[Any]:
    return [c for s in sections for c in s.claims]


# -- a finished run, from its directory ---------------------------------------------------------------


def load_sections(results_dir: Path) -> list[Section]:
    """Sections of a finished run: claims from ``results.json``, grouped by ``run.json``; titles, notes,
    extra tables and figure captions read back from the run's old ``report.html`` where it has them.
    Test code only (for comparing layouts on real content)."""
    from aquarom.claims import Claim

    results_dir = Path(results_dir)
    claims = [Claim(**c) for c in json.loads((results_dir / "results.json").read_text())]
    run = json.loads((results_dir / "run.json").read_text())
    old = (results_dir / "report.html").read_text() if (results_dir / "report.html").exists() else ""
    old = re.sub(r"base64,[A-Za-z0-9+/=]+", "", old)
    blocks = re.split(r"<h2>", old)[1:]
    blocks = [b for b in blocks if not b.startswith("Errors")]
    sections, i = [], 0
    for k, meta in enumerate(run["sections"]):
        s = Section(
            meta["key"], meta["key"], meta["paper"], claims[i : i + meta["claims"]], seconds=meta.get("seconds", 0.0)
        )
        i += meta["claims"]
        if k < len(blocks):
            b = blocks[k]
            s.title = html.unescape(b.split("</h2>", 1)[0])
            head = b.split("<table>", 1)[0]
            s.notes = [html.unescape(re.sub("<[^>]+>", "", n)) for n in re.findall(r"<p>(.*?)</p>", head)[1:]]
            for title, body in re.findall(r"<h3>(.*?)</h3><table>(.*?)</table>", b, flags=re.S):
                rows = re.findall(r"<tr>(.*?)</tr>", body, flags=re.S)
                cols = [html.unescape(x) for x in re.findall(r"<th>(.*?)</th>", rows[0])] if rows else []
                s.tables.append(
                    {
                        "title": html.unescape(title),
                        "columns": cols,
                        "rows": [[html.unescape(x) for x in re.findall(r"<td>(.*?)</td>", r)] for r in rows[1:]],
                    }
                )
            for name, cap in re.findall(r"<figcaption><b>(.*?)</b>: (.*?)</figcaption>", b, flags=re.S):
                s.figures.append(
                    Figure(
                        html.unescape(name), html.unescape(cap), results_dir / "figures" / f"{html.unescape(name)}.png"
                    )
                )
        sections.append(s)
    return sections
