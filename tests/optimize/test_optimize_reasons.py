"""Failure reasons in optimisation histories, journals and trial stores (and the files written before them)."""

from __future__ import annotations

import json
import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.optimize import Space, TrialStore, optimize
from aquarom.results import BatchResult, Reason

HERE = Path(__file__).parent
SPACE = Space.from_bounds({"a": (-3.0, 3.0), "b": (-4.0, 0.0)})


def bowl_with_causes(points):
    """(a - 1)^2 + 3 (b + 2)^2; max_steps where a < -1, blow_up where b > -0.5, a NaN 'success' where a > 2.5."""
    a, b = points["a"], points["b"]
    f = (a - 1.0) ** 2 + 3 * (b + 2.0) ** 2
    reason = np.where(a < -1, Reason.MAX_STEPS, np.where(b > -0.5, Reason.BLOW_UP, Reason.SUCCESS))
    f = np.where(reason != Reason.SUCCESS, np.nan, np.where(a > 2.5, np.nan, f))
    msg = tuple(Reason(int(r)).describe("failed at t = 1 s") if r else "" for r in reason)
    return BatchResult({"f": f}, reason, msg)


def test_history_records_the_reason_of_every_failure():
    r = optimize(bowl_with_causes, SPACE, "f", direction="min", x0={"a": -2.0, "b": -0.2}, step=0.3, starts=3, seed=4)
    h = r.history
    X = {"a": h["a"].to_numpy(), "b": h["b"].to_numpy()}
    want = bowl_with_causes(X)
    expected = [Reason(int(c)).label for c in want.reason]
    expected = ["non_finite" if (e == "success" and x > 2.5) else e for e, x in zip(expected, X["a"])]
    assert list(h["reason"]) == expected
    assert (h.loc[h["reason"] != "success", "status"] == "failed").all()
    assert {"max_steps", "blow_up"} <= set(h["reason"])
    assert r.failures() == {k: v for k, v in h["reason"].value_counts().items() if k != "success"}
    assert r.to_dict()["failures"] == r.failures()
    assert r.x["a"] == pytest.approx(1.0, abs=0.02) and r.x["b"] == pytest.approx(-2.0, abs=0.02)


def test_journal_records_reasons_and_a_resumed_run_keeps_them(tmp_path):
    j = tmp_path / "j.jsonl"
    kw = dict(direction="min", x0={"a": -2.0, "b": -0.2}, step=0.3, starts=3, seed=4, max_evals=50, journal=j)
    full = optimize(bowl_with_causes, SPACE, "f", **kw)
    assert {"max_steps", "blow_up"} & set(full.history["reason"])
    lines = j.read_text().splitlines()
    assert all("reason" in json.loads(line) for line in lines[1:])
    j.write_text("\n".join(lines[:8]) + "\n")
    resumed = optimize(bowl_with_causes, SPACE, "f", **kw)
    assert resumed.info["replayed_evals"] == sum(len(json.loads(line)["values"]) for line in lines[1:8])
    assert list(resumed.history["reason"]) == list(full.history["reason"])


def test_a_journal_written_before_reasons_resumes():
    """The journal of aquarom 0.1 (no reasons; tests/sweeps/data/make_v1_fixtures.py) is replayed: failures as model_error."""
    src = HERE / "data" / "journal_v1.jsonl"
    lines = src.read_text().splitlines()
    assert not any("reason" in json.loads(line) for line in lines[1:])
    n_failed = sum(json.loads(line)["status"].count("failed") for line in lines[1:])
    assert n_failed >= 1

    def failing_bowl(points):  # the evaluator the journal was written with
        a, b = points["a"], points["b"]
        bad = a < -2.0
        f = np.where(bad, np.nan, (a - 1) ** 2 + 3 * (b + 2) ** 2)
        return {"f": f}, ~bad, ["diverged" if x else "" for x in bad]

    calls = {"n": 0}

    def counting(points):
        calls["n"] += points["a"].size
        return failing_bowl(points)

    import tempfile

    with tempfile.TemporaryDirectory() as d:
        j = Path(d) / "j.jsonl"
        shutil.copy(src, j)
        r = optimize(
            counting, SPACE, "f", direction="min", x0={"a": -2.5, "b": -3.0}, step=0.2, max_evals=40, journal=j
        )
    assert calls["n"] == 0 and r.info["replayed_evals"] == 40  # everything replayed, nothing re-evaluated
    assert r.failures() == {"model_error": n_failed}
    fresh = optimize(failing_bowl, SPACE, "f", direction="min", x0={"a": -2.5, "b": -3.0}, step=0.2, max_evals=40)
    assert list(fresh.history["reason"]) == list(r.history["reason"]) and fresh.x == r.x


def test_every_evaluation_failing_names_the_causes():
    def broken(points):
        n = points["a"].size
        return BatchResult({"f": np.full(n, np.nan)}, np.full(n, Reason.BLOW_UP), ("state beyond max_abs",) * n)

    with pytest.raises(ParameterError, match=r"every evaluation failed \(\d+: blow_up \d+\)"):
        optimize(broken, SPACE, "f", max_evals=10)


def test_trial_store_records_the_outcome_reason(tmp_path):
    st = TrialStore.create(tmp_path / "s.db", SPACE, objective="f", max_trials=20)
    a = st.ask()
    t = st.tell(ask_id=a.id, failed=True, notes="wall")
    assert t.reason == "model_error"  # a failure told without its cause
    b = st.ask()
    assert st.tell(ask_id=b.id, reason=Reason.FELL_OVER).status == "failed"  # a cause implies a failure
    c = st.ask()
    st.tell(0.3, ask_id=c.id)
    d = st.ask()
    st.tell(ask_id=d.id, failed=True, reason="max_steps")
    h = st.history()
    assert list(h["reason"]) == ["model_error", "fell_over", "success", "max_steps"]
    s = st.status()
    assert s["failures"] == {"model_error": 1, "fell_over": 1, "max_steps": 1} and s["trials_failed"] == 3
    with pytest.raises(ValueError, match="unknown failure reason"):
        st.tell(ask_id=st.ask().id, failed=True, reason="wet")
    with pytest.raises(ParameterError, match="cannot have reason 'success'"):
        st.tell(ask_id=st.ask().id, failed=True, reason="success")
    # the failures still count as the worst value: the optimiser state replays identically
    assert st.optimizer().n_evals == 4


def test_a_trial_store_written_before_reasons_opens_and_continues(tmp_path):
    db = tmp_path / "t.db"
    shutil.copy(HERE / "data" / "trials_v1.db", db)
    with sqlite3.connect(db) as c:
        assert "reason" not in {r[1] for r in c.execute("PRAGMA table_info(tells)")}
        before = c.execute("SELECT ask_id, value, status FROM tells ORDER BY ask_id").fetchall()
    with TrialStore(db) as st:
        h = st.history()
        assert list(h["reason"][:6]) == ["success"] * 3 + ["model_error"] + ["success"] * 2
        assert h["ask_status"].iloc[-1] == "open" and h["reason"].iloc[-1] == ""
        a = st.ask()
        assert a.reused and a.id == 7  # the open ask of the old store
        st.tell(ask_id=a.id, reason="left_workspace")
        nxt = st.ask()
        assert nxt.id == 8
    with sqlite3.connect(db) as c:
        assert c.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert (
            c.execute("SELECT ask_id, value, status FROM tells WHERE ask_id <= 6 ORDER BY ask_id").fetchall() == before
        )
        # migrated to version 2 (corrections): identified by application_id and user_version; an older
        # aquarom refuses it as written by a newer one instead of misreading corrected values
        assert c.execute("SELECT value FROM meta WHERE key = 'version'").fetchone()[0] == "2"
        assert c.execute("PRAGMA application_id").fetchone()[0] == 0x41515453
        assert c.execute("PRAGMA user_version").fetchone()[0] == 2
    with TrialStore(db) as st:
        assert st.status()["failures"] == {"model_error": 1, "left_workspace": 1}
