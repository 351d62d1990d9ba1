"""The AQUA claim registry: every quick claim runs on its own and says what it is."""

from __future__ import annotations

import json

import pytest

from aquarom import refs
from aquarom.aqua import reproduce as rp
from aquarom.claims import Claim, ClaimRegistry, Context

QUICK = rp.CLAIMS.entries(tag="quick", claims_only=True)


@pytest.fixture(scope="module")
def ctx(tmp_path_factory):
    """One context for all quick claims, so the presets are characterised once (ctx.memo)."""
    return Context(tmp_path_factory.mktemp("aqua-claims"), quick=True)


def test_the_provider_is_the_registry():
    assert isinstance(rp.reproduce, ClaimRegistry) and rp.reproduce is rp.CLAIMS
    assert rp.CLAIMS.key == "aqua" and rp.CLAIMS.paper is refs.AQUA
    ids = rp.CLAIMS.ids()
    assert len(ids) == len(set(ids)) == 27
    assert all(i.startswith("aqua.") for i in ids)
    assert "aqua.table1.pitch" in rp.CLAIMS
    # every claim function is quick, or says why not (a fit or a grid search)
    for e in rp.CLAIMS.entries(claims_only=True):
        assert {"quick", "fit", "slow"} & set(e.tags), e.name
    assert len(QUICK) >= 15
    assert len(rp.CLAIMS.entries(tag="calibrated")) == 9


@pytest.mark.parametrize("entry", QUICK, ids=lambda e: e.ids[0])
def test_quick_claim(entry, ctx):
    claims = rp.CLAIMS.run_entry(entry, ctx)  # checks ids and paper against the declaration
    assert [c.id for c in claims] == list(entry.ids)
    for c in claims:
        assert isinstance(c, Claim) and c.paper == refs.AQUA.file
        json.dumps(c.to_dict(), allow_nan=False)  # one row of results.json
        assert c.agrees or c.explanation  # a difference always carries its evidence
        # a calibration target is true by construction of the stored presets: it must agree, as 'calibrated'
        if "calibrated" in entry.tags:
            assert c.status == "calibrated", (
                f"{c.id}: the stored preset no longer meets its calibration target: {c.explanation}"
            )
            assert c.inputs["calibrated"], c.id
            assert (c.explanation or "").startswith(rp.CAL)


def test_one_claim_runs_alone(tmp_path):
    section = rp.CLAIMS.run(Context(tmp_path, quick=True), only={"aqua.text.roll_response_time"})
    assert not section.errors
    assert [c.id for c in section.claims] == ["aqua.text.roll_response_time"]
    assert section.claims[0].status == "calibrated" and not section.figures  # no material without asking
