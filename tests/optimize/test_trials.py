"""The SQLite hardware-in-the-loop trial store: ask/tell semantics, durability, concurrency, replay."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from aquarom.errors import ParameterError, StoreError
from aquarom.optimize import NelderMead, Space, TrialStore

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from trial_worker import objective  # noqa: E402

SPACE = Space.from_bounds({"a": (-3.0, 3.0), "b": (-4.0, 0.0)})
KW = dict(objective="f", direction="max", step=0.25, xatol=0.01, fatol=0.0, max_trials=40)


def new(tmp_path, name="s.db"):
    return TrialStore.create(tmp_path / name, SPACE, **KW)


def test_same_trials_as_an_in_memory_nelder_mead(tmp_path):
    st = new(tmp_path)
    ref = NelderMead(SPACE.to_unit(SPACE.centre()), step=0.25, xatol=0.01, fatol=0.0, max_evals=40)
    n = 0
    while (a := st.ask()) is not None:
        u = ref.ask()
        np.testing.assert_allclose(SPACE.to_unit([a.params["a"], a.params["b"]]), u, atol=1e-12)
        assert a.kind in ("initial", "reflect", "expand", "contract_inside", "contract_outside", "shrink")
        v = objective(a.params)
        st.tell(v, ask_id=a.id)
        ref.tell(-v)
        n += 1
    assert ref.ask() is None and n == 40
    s = st.status()
    assert s["finished"] and s["stop_reason"] == "max_evals" and s["trials_told"] == 40
    assert s["best"]["params"]["a"] == pytest.approx(1.0, abs=0.05)
    assert s["best"]["params"]["b"] == pytest.approx(-2.0, abs=0.05)
    assert len(s["simplex"]) == 3
    # every asked point within the bounds
    h = st.history()
    assert h["a"].between(-3, 3).all() and h["b"].between(-4, 0).all()


def test_ask_is_idempotent_and_tell_errors_are_clear(tmp_path):
    st = new(tmp_path)
    with pytest.raises(StoreError, match="no open ask"):
        st.tell(1.0)
    a = st.ask()
    assert st.ask().id == a.id and st.ask().reused
    with pytest.raises(StoreError, match=r"ask #7 matches no ask \(asks are #1..#1; open: #1\)"):
        st.tell(1.0, ask_id=7)
    st.tell(-2.5, ask_id=a.id, notes="first")
    with pytest.raises(StoreError, match=r"ask #1 was already told \(success, f = -2.5"):
        st.tell(3.0, ask_id=1)
    with pytest.raises(ParameterError, match="not a finite number"):
        st.tell(float("nan"))
    b = st.ask()
    assert b.id == 2
    st.tell(ask_id=b.id, failed=True, notes="robot hit the wall")
    h = st.history()
    assert list(h["status"]) == ["success", "failed"] and h["notes"].iloc[1] == "robot hit the wall"


def test_reopening_between_every_step_changes_nothing(tmp_path):
    path = tmp_path / "days.db"
    TrialStore.create(path, SPACE, **KW).close()
    for _ in range(25):  # a new process/day for each trial
        with TrialStore(path) as st:
            a = st.ask()
            st.tell(objective(a.params))
    with TrialStore(path) as st:
        days = st.history()
    ref = new(tmp_path, "ref.db")
    for _ in range(25):
        a = ref.ask()
        ref.tell(objective(a.params))
    pd.testing.assert_frame_equal(
        days[["trial", "kind", "a", "b", "value"]], ref.history()[["trial", "kind", "a", "b", "value"]]
    )


def test_kill_minus_9_loses_no_told_trial(tmp_path):
    path = tmp_path / "kill.db"
    TrialStore.create(path, SPACE, **KW).close()
    p = subprocess.Popen([sys.executable, str(HERE / "trial_worker.py"), "loop", str(path), "40"])
    deadline = time.time() + 60
    n = 0
    while time.time() < deadline:
        try:
            with sqlite3.connect(path, timeout=5) as c:
                n = c.execute("SELECT COUNT(*) FROM tells").fetchone()[0]
        except sqlite3.OperationalError:
            n = 0
        if n >= 12:
            break
        time.sleep(0.005)
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    with sqlite3.connect(path) as c:
        assert c.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        told = c.execute("SELECT COUNT(*) FROM asks WHERE status = 'told'").fetchone()[0]
        tells = c.execute("SELECT COUNT(*) FROM tells").fetchone()[0]
        opened = c.execute("SELECT COUNT(*) FROM asks WHERE status = 'open'").fetchone()[0]
    assert told == tells >= 12 and opened <= 1  # no half-written trial: every told ask has its tell
    # resume to the end: the history is exactly that of an uninterrupted study
    subprocess.run([sys.executable, str(HERE / "trial_worker.py"), "loop", str(path), "40"], check=True, timeout=120)
    ref = new(tmp_path, "ref.db")
    while (a := ref.ask()) is not None:
        ref.tell(objective(a.params))
    with TrialStore(path) as st:
        got = st.history()
    pd.testing.assert_frame_equal(
        got[["trial", "kind", "a", "b", "value"]], ref.history()[["trial", "kind", "a", "b", "value"]]
    )


def test_two_processes_telling_at_once(tmp_path):
    path = tmp_path / "race.db"
    with TrialStore.create(path, SPACE, **KW) as st:
        st.ask()
    start = time.time() + 1.0
    procs = [
        subprocess.Popen(
            [sys.executable, str(HERE / "trial_worker.py"), "tell", str(path), str(v), str(start)],
            stdout=subprocess.PIPE,
            text=True,
        )
        for v in (-1.0, -2.0)
    ]
    outs = [p.communicate(timeout=60)[0].strip() for p in procs]
    assert sorted(o.split(":")[0].split()[0] for o in outs) == ["ok", "refused"]
    assert any("already told" in o for o in outs)
    with sqlite3.connect(path) as c:
        assert c.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert c.execute("SELECT COUNT(*) FROM tells").fetchone()[0] == 1


def test_a_tampered_history_is_refused(tmp_path):
    st = new(tmp_path)
    for _ in range(5):
        a = st.ask()
        st.tell(objective(a.params))
    with sqlite3.connect(st.path) as c:
        c.execute("UPDATE asks SET unit_json = '[0.1, 0.1]' WHERE id = 4")
    with pytest.raises(StoreError, match="history entry 4"):
        st.ask()


def test_export_csv_round_trips(tmp_path):
    st = new(tmp_path)
    for _ in range(8):
        a = st.ask()
        st.tell(objective(a.params), notes=f"trial {a.id}")
    st.ask()  # one open
    out = st.export_csv(tmp_path / "h.csv")
    back = pd.read_csv(out, comment="#")
    assert len(back) == 9 and back["ask_status"].iloc[-1] == "open"
    np.testing.assert_allclose(back["value"].iloc[:8], st.history()["value"].iloc[:8])
    assert back["best_so_far"].iloc[7] == pytest.approx(back["value"].iloc[:8].max())


def test_bad_creation(tmp_path):
    with pytest.raises(ParameterError, match="direction"):
        TrialStore.create(tmp_path / "x.db", SPACE, objective="f", direction="up")
    with pytest.raises(ParameterError, match="outside its bounds"):
        TrialStore.create(tmp_path / "x.db", SPACE, objective="f", x0={"a": 9.0, "b": -1.0})
    new(tmp_path, "dup.db")
    with pytest.raises(StoreError, match="already exists"):
        new(tmp_path, "dup.db")
    (tmp_path / "junk.db").write_text("not a database")
    with pytest.raises(StoreError, match="not an aquarom trial store"):
        TrialStore(tmp_path / "junk.db")
    with pytest.raises(StoreError, match="no such trial store"):
        TrialStore(tmp_path / "missing.db")
