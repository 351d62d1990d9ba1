"""Claim verdicts: derived from agreement and basis, with each claim's provenance declared.

Static checks run over every registry's declarations (``ClaimRegistry.add(..., basis=...,
calibrated=[...])``) without running a claim; the cheap claims (tag ``quick``, families
without a MuJoCo run) also run in quick mode.
"""

from __future__ import annotations

import json

import pytest

from aquarom import reproduce as rp
from aquarom.claims import (
    VERDICTS,
    Assumption,
    Calibrated,
    Claim,
    ClaimRegistry,
    Context,
    compare_exact,
    compare_number,
    inconsistent,
    not_checkable,
    sensitivity,
    verdict,
)
from aquarom.reproduce.report import STATUS_STYLE

P = "aqua-flipper-rotational-model.txt"
REGISTRIES = rp.registries()
ENTRIES = [(key, e) for key, reg in REGISTRIES.items() for e in reg.entries(claims_only=True)]
#: providers whose quick-tagged claims are cheap enough to run here (the multibody ones run MuJoCo)
CHEAP = ("aquarom.aqua.reproduce:reproduce", "aquarom.swimmer.reproduce:reproduce")


def _num(**kw):
    base = dict(
        paper=P, where="Fig. 3", claim="c", paper_value=1.0, our_value=1.0, unit="-", rel=0.1, why_tolerance="w"
    )
    base.update(kw)
    return compare_number("x.a", **base)


# -- the vocabulary ------------------------------------------------------------------------------


def test_verdict_follows_from_agreement_and_basis():
    assert verdict(True) == "reproduced"
    assert verdict(True, "calibrated") == "calibrated"
    assert verdict(True, "illustration") == "illustrated"
    for basis in ("paper", "calibrated", "illustration"):
        assert verdict(False, basis) == "differs"
    with pytest.raises(ValueError):
        verdict(True, "tuned")


def test_report_legend_covers_the_vocabulary():
    assert tuple(STATUS_STYLE) == VERDICTS


def test_constructors_keep_their_keywords_and_default_to_paper():
    c = _num()
    assert c.status == "reproduced" and c.basis == "paper" and c.reproduced and c.agrees
    assert c.to_dict()["inputs"] == {"paper": [], "assumptions": [], "calibrated": []}
    assert "sensitivity" not in c.to_dict() and "needs" not in c.to_dict()
    assert (
        compare_exact("x.b", paper=P, where="s", claim="c", paper_value=1, our_value=2, if_differs="e").status
        == "differs"
    )


def test_calibrated_and_illustrated():
    cal = Calibrated("K1", "x.a", "Fig. 3 (20 deg/s)", "calibrate.py")
    c = _num(basis="calibrated", calibrated=[cal])
    assert c.status == "calibrated" and not c.reproduced and c.agrees
    assert c.to_dict()["inputs"]["calibrated"] == [cal.to_dict()]
    assert _num(basis="illustration").status == "illustrated"
    bad = _num(basis="calibrated", calibrated=[cal], our_value=3.0, if_differs="off")
    assert bad.status == "differs" and bad.basis == "calibrated"


def test_reproduced_cannot_rest_on_a_calibration_to_its_own_figure():
    with pytest.raises(ValueError, match="calibrated to this very figure"):
        _num(calibrated=[Calibrated("K1", "x.a", "elsewhere", "src")])  # calibrated to this claim
    with pytest.raises(ValueError, match="calibrated to this very figure"):
        _num(calibrated=[Calibrated("K1", "x.other", "Fig. 3", "src")])  # to this claim's figure
    # a calibration to another figure is a consequence of the model, not a calibration of this claim
    assert _num(calibrated=[Calibrated("K1", "x.other", "Table I", "src")]).status == "reproduced"
    with pytest.raises(ValueError):
        Claim("x.c", P, "Fig. 3", "c", 1, 1, "-", {}, "calibrated", basis="calibrated")  # no record
    with pytest.raises(ValueError):
        Claim("x.c", P, "Fig. 3", "c", 1, 1, "-", {}, "reproduced", basis="illustration")  # not derived


def test_not_checkable_says_what_would_decide_it():
    c = not_checkable(
        "x.n", paper=P, where="Fig. 5", claim="c", paper_value="?", unit="-", needs="the raw logs", explanation="none"
    )
    assert c.status == "not_checkable" and c.to_dict()["needs"] == "the raw logs"
    with pytest.raises(ValueError):
        Claim("x.n", P, "Fig. 5", "c", 1, None, "-", {}, "not_checkable", explanation="why")  # no needs
    assert c.with_provenance(basis="illustration").status == "not_checkable"


def test_inconsistent_is_always_differs():
    c = inconsistent("x.i", paper=P, where="s", claim="c", paper_value=1, our_value=2, unit="-", explanation="e")
    assert c.with_provenance(basis="calibrated", calibrated=[Calibrated("p", "y", "f", "s")]).status == "differs"


def test_with_provenance_derives_the_verdict_again():
    a = Assumption("our reading", "README.md, X", ("the other reading",))
    c = _num().with_provenance(
        basis="calibrated",
        assumptions=[a],
        calibrated=[Calibrated("K1", "x.a", "Fig. 3", "s")],
        sensitivity=[sensitivity(a.name, a.alternatives[0], agrees=False, our_value=2.0)],
    )
    assert c.status == "calibrated"
    assert c.inputs["assumptions"] == [a.to_dict()]
    assert c.sensitivity == [
        {"assumption": a.name, "alternative": "the other reading", "verdict": "differs", "our_value": 2.0}
    ]
    assert Claim(**json.loads(json.dumps(c.to_dict()))) == c  # results.json rows read back
    with pytest.raises(ValueError, match="conflicts"):
        c.with_provenance(basis="illustration")


def test_registry_applies_the_declared_provenance(tmp_path):
    reg = ClaimRegistry("x", title="t", paper=rp.registries()["aquarom.aqua.reproduce:reproduce"].paper)
    cal = Calibrated("K1", "x.a", "Fig. 3 (the max rate)", "src")

    @reg.add("x.a", basis="calibrated", calibrated=[cal], inputs=("tau",))
    def _a(ctx):
        return _num()

    (c,) = reg.run_entry(reg.entries()[0], Context(tmp_path, quick=True))
    assert c.status == "calibrated" and c.inputs["paper"] == ["tau"]
    with pytest.raises(ValueError):
        reg.add("x.b", basis="calibrated")


# -- every registry's claims -----------------------------------------------------------------------


@pytest.mark.parametrize("key,entry", ENTRIES, ids=lambda x: x if isinstance(x, str) else x.ids[0])
def test_declared_provenance(key, entry):
    """A claim that may come out ``reproduced`` does not rest on a parameter calibrated to it."""
    assert entry.basis in (None, "paper", "calibrated", "illustration")
    assert entry.paper_inputs or entry.assumptions or entry.calibrated, f"{entry.ids}: no provenance declared"
    for cal in entry.calibrated:
        assert cal.parameter and cal.figure and cal.source and cal.to
        if entry.basis in (None, "paper"):
            assert not set(cal.to) & set(entry.ids), (
                f"{entry.ids} is declared from the paper but {cal.parameter!r} was calibrated to it"
            )
    if entry.basis == "calibrated":
        assert entry.calibrated
    for a in entry.assumptions:
        assert a.name and a.doc  # named, with where it is stated
    if "calibrated" in entry.tags:
        assert entry.basis == "calibrated"


def test_calibration_targets_are_claims():
    """Every calibration names claims that exist (so the target can be looked up)."""
    ids = {i for reg in REGISTRIES.values() for i in reg.ids()}
    for _, e in ENTRIES:
        for cal in e.calibrated:
            assert set(cal.to) <= ids, (e.ids, cal.to)


QUICK = [(k, e) for k, e in ENTRIES if k in CHEAP and "quick" in e.tags]


@pytest.fixture(scope="module")
def ctx(tmp_path_factory):
    return Context(tmp_path_factory.mktemp("verdicts"), quick=True)


@pytest.mark.parametrize("key,entry", QUICK, ids=lambda x: x if isinstance(x, str) else x.ids[0])
def test_quick_claims_carry_their_verdict(key, entry, ctx):
    for c in REGISTRIES[key].run_entry(entry, ctx):
        assert c.status in VERDICTS
        assert c.basis == (entry.basis or "paper")
        d = c.to_dict()
        json.dumps(d, allow_nan=False)
        if c.status == "reproduced":
            for cal in d["inputs"]["calibrated"]:
                assert c.id not in cal["to"] and cal["figure"] != c.where
        for s in d.get("sensitivity", ()):
            assert s["verdict"] in VERDICTS and s["assumption"] and s["alternative"]


# -- outputs: run.json, the report, .ci/check_results.py ----------------------------------------------


def _provider(ctx):
    cal = Calibrated("K1", "v.cal", "Fig. 3 (the max rate)", "calibrate.py")
    a = Assumption("our reading", "README.md, X", ("the other reading",))
    claims = [
        _num(),
        compare_number(
            "v.cal",
            paper=P,
            where="Fig. 3",
            claim="c",
            paper_value=1.0,
            our_value=1.0,
            unit="-",
            rel=0.1,
            why_tolerance="w",
            basis="calibrated",
            calibrated=[cal],
            assumptions=[a],
            sensitivity=[sensitivity(a.name, a.alternatives[0], agrees=False, our_value=2.0)],
        ),
        _num(basis="illustration").with_provenance(paper_inputs=("tau",)),
        not_checkable(
            "v.nc",
            paper=P,
            where="Fig. 5",
            claim="c",
            paper_value="?",
            unit="-",
            needs="the logs",
            explanation="not published",
        ),
    ]
    claims[2] = Claim(**{**claims[2].to_dict(), "id": "v.ill"})
    return rp.Section("v", "Verdicts", P, claims=claims)


def test_outputs_count_per_verdict(tmp_path, monkeypatch):
    import importlib.util
    from pathlib import Path

    monkeypatch.setitem(rp.TARGETS, "v", (f"{__name__}:_provider",))
    rp.run(["v"], tmp_path)
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["sections"][0]["verdicts"] == {
        "reproduced": 1,
        "calibrated": 1,
        "illustrated": 1,
        "differs": 0,
        "not_checkable": 1,
    }
    assert run["sections"][0]["reproduced"] == 1
    html = (tmp_path / "report.html").read_text()
    assert "Calibrated inputs." in html and "Sensitivity." in html and "Would decide it." in html
    spec = importlib.util.spec_from_file_location(
        "check_results", Path(__file__).parents[2] / ".ci" / "check_results.py"
    )
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.PAPERS = {P}
    assert mod.main(str(tmp_path)) == 0
    rows = json.loads((tmp_path / "results.json").read_text())
    rows[1]["inputs"]["calibrated"] = []
    (tmp_path / "results.json").write_text(json.dumps(rows))
    assert mod.main(str(tmp_path)) == 1  # calibrated without its calibration record
