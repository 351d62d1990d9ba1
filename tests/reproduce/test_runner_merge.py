"""``reproduce --out DIR``: a run merges into DIR (nothing of another target lost, no stale figure, the
report always matches results.json), resumes from its journal, and refuses a directory it did not write."""

from __future__ import annotations

import json
import os

import pytest

from aquarom import reproduce as rp
from aquarom.errors import AquaromError
from aquarom.reproduce import runner

from . import _fake_providers as fake
from ._outdir import check


@pytest.fixture
def targets(monkeypatch, tmp_path):
    mod = fake.__name__
    monkeypatch.setattr(rp, "TARGETS", {"fake": (f"{mod}:FAKE",), "other": (f"{mod}:OTHER",)})
    log = tmp_path / "calls.log"
    monkeypatch.setenv("FAKE_LOG", str(log))
    for var in ("FAKE_FAIL", "FAKE_FIG_TAG", "FAKE_VALUE", "FAKE_SLEEP"):
        monkeypatch.delenv(var, raising=False)

    def calls() -> list[str]:
        text = log.read_text() if log.exists() else ""
        log.unlink(missing_ok=True)
        return [ln for ln in text.splitlines() if not ln.endswith(" done")]

    return calls


def _ids(out) -> list[str]:
    return [c["id"] for c in check(out)]


def test_second_target_is_merged_not_replacing_the_first(targets, tmp_path):
    out = tmp_path / "results"
    rp.run(["fake"], out)
    first = _ids(out)
    assert first == ["fake.a", "fake.b", "fake.b2", "fake.c"]
    rp.run(["other"], out)
    assert _ids(out) == [*first, "other.x", "other.y"]
    html = (out / "report.html").read_text()
    assert "a note of the fake section" in html and "a fake table" in html and "Fake paper B" in html
    assert {p.name for p in (out / "figures").iterdir()} == {
        "fake_a.png",
        "fake_c_v1.png",
        "fake_material.png",
        "other_x.png",
    }
    # the other order gives the same report order (sections follow TARGETS, not run order)
    out2 = tmp_path / "results2"
    rp.run(["other"], out2)
    rp.run(["fake"], out2)
    assert _ids(out2) == _ids(out)


def test_claim_id_run_updates_that_claim_and_keeps_the_others(targets, tmp_path, monkeypatch):
    out = tmp_path / "r"
    rp.run(["all"], out)
    before = {c["id"]: c for c in check(out)}
    targets()
    monkeypatch.setenv("FAKE_VALUE", "9.0")
    sections, errors = rp.run(["fake.b"], out)
    assert targets() == ["fake_b"] and not errors
    assert [c.id for s in sections for c in s.claims] == ["fake.b"]
    after = {c["id"]: c for c in check(out)}
    assert list(after) == list(before)
    assert after["fake.b"]["our_value"] == 9.0 and after["fake.b"]["status"] == "differs"
    assert after["fake.b2"] == before["fake.b2"] and after["other.x"] == before["other.x"]
    # material and its figure survive a claim-id run that does not run it
    assert (out / "figures" / "fake_material.png").exists()
    assert "a fake table" in (out / "report.html").read_text()


def test_renamed_figure_leaves_no_stale_file(targets, tmp_path, monkeypatch):
    out = tmp_path / "r"
    rp.run(["fake"], out)
    assert (out / "figures" / "fake_c_v1.png").exists()
    monkeypatch.setenv("FAKE_FIG_TAG", "v2")
    rp.run(["fake.c"], out)
    check(out)
    assert not (out / "figures" / "fake_c_v1.png").exists() and (out / "figures" / "fake_c_v2.png").exists()
    assert "fake_c_v1" not in (out / "report.html").read_text()


def test_failing_function_drops_its_old_claims_and_says_why(targets, tmp_path, monkeypatch):
    out = tmp_path / "r"
    rp.run(["fake"], out)
    monkeypatch.setenv("FAKE_FAIL", "fake_c")
    _, errors = rp.run(["fake"], out)
    assert [p for p, _ in errors] == ["fake:fake_c"]
    assert _ids(out) == ["fake.a", "fake.b", "fake.b2"]  # no stale fake.c shown as current
    assert not (out / "figures" / "fake_c_v1.png").exists()
    html = (out / "report.html").read_text()
    assert "fake_c failed on purpose" in html
    state = json.loads((out / "run.json").read_text())
    assert [e["provider"] for e in state["errors"]] == ["fake:fake_c"]
    monkeypatch.delenv("FAKE_FAIL")
    _, errors = rp.run(["fake.c"], out)
    assert not errors and _ids(out) == ["fake.a", "fake.b", "fake.b2", "fake.c"]
    assert json.loads((out / "run.json").read_text())["errors"] == []
    assert "failed on purpose" not in (out / "report.html").read_text()


def test_resume_skips_functions_of_the_same_code_and_mode(targets, tmp_path, monkeypatch):
    out = tmp_path / "r"
    rp.run(["all"], out)
    assert sorted(targets()) == sorted(["fake_a", "fake_b", "fake_c", "fake_material", "other_x", "other_y"])
    results = (out / "results.json").read_text()
    rp.run(["all"], out, resume=True)
    assert targets() == [] and (out / "results.json").read_text() == results
    rp.run(["fake"], out)  # without --resume: computed again
    assert sorted(targets()) == ["fake_a", "fake_b", "fake_c", "fake_material"]
    rp.run(["other"], out, resume=True, quick=True)  # another mode: computed again
    assert sorted(targets()) == ["other_x", "other_y"]
    assert "quick mode (some sections)" in (out / "report.html").read_text()
    monkeypatch.setattr(runner, "_CODE_KEY", "0.0.0+changedcode")  # another code version: computed again
    rp.run(["fake.a"], out, resume=True)
    assert targets() == ["fake_a"]
    state = json.loads((out / "run.json").read_text())
    rec = {r["entry"]: r for s in state["sections"] for r in s["records"]}
    assert rec["fake_a"]["code"] == "0.0.0+changedcode" and rec["fake_b"]["code"] != "0.0.0+changedcode"
    assert rec["other_x"]["quick"] is True and rec["fake_a"]["quick"] is False
    check(out)


def test_resume_reruns_a_function_whose_figure_is_gone(targets, tmp_path):
    out = tmp_path / "r"
    rp.run(["fake"], out)
    targets()
    (out / "figures" / "fake_a.png").unlink()
    rp.run(["fake"], out, resume=True)
    assert targets() == ["fake_a"]
    check(out)


def test_leftovers_of_a_killed_run_are_cleaned_and_a_lagging_report_repaired(targets, tmp_path):
    out = tmp_path / "r"
    rp.run(["fake"], out)
    stale_report = (out / "report.html").read_text()
    rp.run(["other"], out)
    (out / "report.html").write_text(stale_report)  # as if killed between renaming results.json and report.html
    (out / ".results.json.k2j4h_x9.tmp.json").write_text("[{")
    (out / ".report.html.ab12cd34.tmp.html").write_text("<html")
    (out / "figures" / ".other_x.png.zz9a1b2c.tmp.png").write_bytes(b"\x89PNG")
    (out / "figures" / "orphan.png").write_bytes(b"\x89PNG")
    (out / ".reproduce-staging").mkdir()
    (out / ".reproduce-staging" / "half.png").write_bytes(b"")
    targets()
    rp.run(["all"], out, resume=True)  # nothing to compute, but the directory is made whole again
    assert targets() == []
    assert _ids(out) == ["fake.a", "fake.b", "fake.b2", "fake.c", "other.x", "other.y"]


def test_written_files_follow_the_umask(targets, tmp_path):
    out = tmp_path / "r"
    old = os.umask(0o022)
    try:
        rp.run(["fake"], out)
    finally:
        os.umask(old)
    for p in (out / "results.json", out / "report.html", out / "run.json", out / "figures" / "fake_a.png"):
        assert p.stat().st_mode & 0o777 == 0o644, p


@pytest.mark.parametrize(
    "setup, match",
    [
        (lambda d: (d / "results.json").write_text("[1, 2, 3]\n"), "holds results.json but no run.json"),
        (lambda d: (d / "report.html").write_text("<p>mine</p>"), "holds report.html but no run.json"),
        (
            lambda d: ((d / "figures").mkdir(), (d / "figures" / "holiday.png").write_bytes(b"x")),
            "figures/ folder but no run.json",
        ),
        (
            lambda d: (d / "run.json").write_text('{"quick": false, "sections": [], "errors": []}'),
            "older aquarom's layout",
        ),
        (
            lambda d: (d / "run.json").write_text('{"program": "aquarom reproduce", "layout": 2, "sections": []}'),
            "layout 2",
        ),
        (lambda d: (d / "run.json").write_text('{"program": "someone else"}'), "not an aquarom reproduction state"),
        (lambda d: (d / "run.json").write_text("{half"), "not readable JSON"),
    ],
)
def test_foreign_directory_is_refused_before_anything_runs(targets, tmp_path, setup, match):
    out = tmp_path / "foreign"
    out.mkdir()
    setup(out)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    with pytest.raises(AquaromError, match=match):
        rp.run(["fake"], out)
    assert targets() == []
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


def test_out_that_is_a_file_is_refused(targets, tmp_path):
    out = tmp_path / "afile"
    out.write_text("keep me")
    with pytest.raises(AquaromError, match="not a directory"):
        rp.run(["fake"], out)
    assert out.read_text() == "keep me" and targets() == []


def test_other_files_in_out_are_left_alone(targets, tmp_path):
    out = tmp_path / "r"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    rp.run(["fake"], out)
    assert (out / "notes.txt").read_text() == "mine"
    check(out)


def _layout0(out) -> bytes:
    """A directory as aquarom 0.1.0 wrote it: results.json a list of claims, report.html, figures/, no run.json."""
    (out / "figures").mkdir(parents=True)
    (out / "figures" / "old_fig.png").write_bytes(b"\x89PNG old")
    claims = [{"id": "fake.a", "paper": "A", "paper_value": 1.0, "our_value": 1.0, "status": "reproduced"}]
    (out / "results.json").write_text(json.dumps(claims))
    (out / "report.html").write_text("<html>0.1.0</html>")
    return (out / "results.json").read_bytes()


def test_an_aquarom_010_directory_is_taken_over_by_a_complete_run_only(targets, tmp_path):
    out = tmp_path / "results"
    before = _layout0(out)
    # a partial run would keep only its own claims: refused, with the remedy, nothing changed
    with pytest.raises(AquaromError, match=r"aquarom 0\.1\.0.*reproduce all --out"):
        rp.run(["fake"], out)
    assert (out / "results.json").read_bytes() == before and (out / "figures" / "old_fig.png").exists()
    assert not (out / runner.STATE).exists()
    # a run of every target recomputes every claim: it converts the directory, the old figure goes
    rp.run(["all"], out)
    ids = _ids(out)
    assert "fake.a" in ids and "other.x" in ids
    assert not (out / "figures" / "old_fig.png").exists()
    assert json.loads((out / runner.STATE).read_text())["layout"] == runner.LAYOUT


def test_a_claim_functions_aquarom_warnings_become_one_note_each_in_the_report(targets, tmp_path, monkeypatch):
    out = tmp_path / "results"
    monkeypatch.setenv("FAKE_WARN", "fake_a")
    with pytest.warns(UserWarning, match="plain warning"):  # not aquarom's: passed on
        rp.run(["fake"], out)
    check(out)
    html = (out / "report.html").read_text()
    note = "fake_a went past a physical limit"
    assert html.count(note) == 1 and "PhysicalLimitWarning" in html
    state = json.loads((out / runner.STATE).read_text())
    notes = [n for s in state["sections"] for r in s["records"] for n in r.get("notes", ())]
    assert sum(note in n for n in notes) == 1
