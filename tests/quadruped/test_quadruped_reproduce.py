"""The family's reproduction is a claim registry: 34 claims with stable ids, runnable one at a time."""

from __future__ import annotations

from aquarom import refs
from aquarom.claims import ClaimRegistry, Context
from aquarom.quadruped.reproduce import CLAIMS, reproduce


def test_registry_is_the_provider_and_lists_every_claim():
    assert reproduce is CLAIMS and isinstance(CLAIMS, ClaimRegistry)
    assert CLAIMS.key == "quadruped" and CLAIMS.paper is refs.QUADRUPED
    ids = CLAIMS.ids()
    assert len(ids) == len(set(ids)) == 34
    assert all(i.startswith("quadruped.") and not i.startswith("quadruped.mb.") for i in ids)
    # every claim function is small: one claim each (the two MSE figures share a helper, not a function)
    assert all(len(e.ids) == 1 for e in CLAIMS.entries(claims_only=True))
    assert {e.name for e in CLAIMS.entries(tag="material")} >= {"conventions_notes", "tracking_figures"}


def test_one_claim_runs_alone_without_material(tmp_path):
    ctx = Context(tmp_path)
    section = CLAIMS.run(ctx, only=["quadruped.eq7.f_limit", "quadruped.table5.stage_ratio"])
    assert not section.errors
    assert [c.id for c in section.claims] == ["quadruped.eq7.f_limit", "quadruped.table5.stage_ratio"]
    assert section.claims[0].status == "reproduced" and section.claims[1].status == "differs"
    assert section.claims[0].paper == refs.QUADRUPED.file
    assert not section.figures and not section.notes  # material runs only with the whole section
