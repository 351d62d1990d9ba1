"""The examples run, and the reproduction provider writes well-formed, derived claims."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from aquarom.claims import VERDICTS

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "examples").glob("swimmer_*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(path, tmp_path):
    args = [sys.executable, str(path), "--small"]
    if path.name == "swimmer_quickstart.py":
        args += ["--plot", str(tmp_path / "q.png")]
    out = subprocess.run(args, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "cm/s" in out.stdout
    if path.name == "swimmer_quickstart.py":
        assert (tmp_path / "q.png").stat().st_size > 10_000


@pytest.fixture(scope="module")
def quick_section(tmp_path_factory):
    """The swimmer registry run once, quick, into a temporary directory: ``(section, out)``."""
    from aquarom.claims import Context
    from aquarom.swimmer.reproduce import reproduce

    out = tmp_path_factory.mktemp("swimmer-repro")
    return reproduce.run(Context(out, quick=True)), out


def test_reproduction_quick(quick_section):
    section, tmp_path = quick_section
    assert not section.errors, section.errors
    claims = [c.to_dict() for c in section.claims]
    ids = [c["id"] for c in claims]
    assert len(ids) == len(set(ids)) >= 12 and all(i.startswith("trident.") for i in ids)
    by_id = {c["id"]: c for c in claims}
    for c in claims:
        assert c["paper"] == "trident-three-link-swimmer.txt" and c["status"] in VERDICTS
        if c["status"] == "differs":
            assert c["explanation"]
    # claims that follow from geometry and arithmetic alone
    assert by_id["trident.pf.rowing.no_net_motion"]["status"] == "reproduced"
    assert by_id["trident.reynolds"]["status"] == "reproduced"
    assert by_id["trident.duty_typo"]["status"] == "differs"
    assert {t["title"][:20] for t in section.tables}  # the convention tables are there
    assert (tmp_path / "figures" / "trident_turns.png").exists()
    assert section.key == "swimmer" and section.notes


def test_reproduction_rowing_hypotheses(quick_section):
    """The speed claim carries every hypothesis' numbers, and the evidence is self-consistent."""
    section, tmp_path = quick_section
    assert not section.errors, section.errors
    claims = {c.id: c.to_dict() for c in section.claims}
    c = claims["trident.sc.rowing.speed_vs_robot"]
    d = c["details"]
    hyp = d["hypotheses"]
    for key in (
        "baseline",
        "paper_form",
        "cp_1.0",
        "strip",
        "ideal_k5000",
        "slender_added_mass",
        "no_recoil_cp_0.5",
        "no_recoil_cp_1.0",
    ):
        assert key in hyp
    for h in hyp.values():
        for basis in ("total", "per_link"):
            v = h[basis]
            assert math.isfinite(v["speed_cm_s"]) and v["ratio"] == pytest.approx(v["speed_cm_s"] / 2.5)
    # the claim's value is the baseline run's
    assert c["our_value"] == pytest.approx(hyp["baseline"]["total"]["ratio"])
    # ideal tracking has converged in the PD stiffness (k = 500 vs 5000)
    for basis in ("total", "per_link"):
        assert hyp["ideal_k500"][basis]["speed_cm_s"] == pytest.approx(
            hyp["ideal_k5000"][basis]["speed_cm_s"], rel=0.05
        )
    # energy: Kirchhoff balances, the paper form is off by its documented defect
    e = d["energy_balance"]
    for basis in ("total", "per_link"):
        k, p = e[f"kirchhoff/{basis}"], e[f"paper/{basis}"]
        assert abs(k["residual_j"]) < 1e-6 * k["positive_work_j"]
        assert p["residual_j"] == pytest.approx(p["paper_form_energy_j"], rel=1e-3)
        assert p["residual_j"] > 0.02 * p["net_work_j"]
    # the commanded sweep is 30 deg; tracking numbers are physical
    for v in d["tracking"].values():
        assert 0 < v["achieved_sweep_deg"] < 60 and 0 <= v["torque_limited_fraction"] <= 1
    titles = [t["title"] for t in section.tables]
    assert any("under each hypothesis" in t for t in titles) and any("Joint tracking" in t for t in titles)
    for word in (
        "paper's printed added-mass force",
        "strip theory",
        "ideal-tracking",
        "Slender-body",
        "does not recoil",
    ):
        assert word in c["explanation"]
    assert (tmp_path / "figures" / "trident_rowing_hypotheses.png").exists()


def test_the_provider_is_a_registry_and_one_claim_runs_alone(tmp_path):
    from aquarom import reproduce as rp
    from aquarom.claims import ClaimRegistry
    from aquarom.swimmer.reproduce import reproduce

    assert isinstance(reproduce, ClaimRegistry) and reproduce.paper.file == "trident-three-link-swimmer.txt"
    assert rp.find_claim("trident.reynolds") == "aquarom.swimmer.reproduce:reproduce"
    sections, errors = rp.run(["trident.reynolds"], tmp_path, quick=True)
    assert not errors
    claims = json.loads((tmp_path / "results.json").read_text())
    assert [c["id"] for c in claims] == ["trident.reynolds"] and claims[0]["status"] == "reproduced"
    assert not sections[0].tables and not sections[0].figures  # material runs with a whole target only
