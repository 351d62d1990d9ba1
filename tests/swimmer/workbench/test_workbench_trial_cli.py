"""``aquarom swimmer trial new|ask|tell|status|export``: the pool procedure through the CLI."""

from __future__ import annotations

import math

import pandas as pd
import pytest


def test_manual_procedure_through_the_cli(wb, tmp_path):
    db = tmp_path / "pool.db"
    info = wb.json("trial", "new", "--store", db, "--max-trials", "40")
    assert info["parameters"]["names"] == ["theta_offset", "theta_max", "period", "duty"]
    assert info["parameters"]["upper"][1] == pytest.approx(math.pi / 2)
    first = wb.json("trial", "ask", "--store", db)
    again = wb.json("trial", "ask", "--store", db)
    assert again["ask"]["id"] == first["ask"]["id"] == 1 and again["ask"]["reused"]
    # the first trial is the centre of the bounds, shown in degrees
    assert first["params_display"]["theta_max_deg"] == pytest.approx(45.0)
    assert first["params_display"]["period"] == pytest.approx(2.625)
    for _ in range(7):
        a = wb.json("trial", "ask", "--store", db)
        p = a["ask"]["params"]
        value = 0.5 - (p["period"] - 1.4) ** 2 - (p["duty"] - 0.22) ** 2 - (p["theta_max"] - 0.7) ** 2
        told = wb.json("trial", "tell", "--store", db, "--ask", a["ask"]["id"], str(value), "--notes", "by hand")
        assert told["tell"]["value"] == pytest.approx(value)
    st = wb.json("trial", "status", "--store", db, "--plot", tmp_path / "conv.png")
    assert st["trials_told"] == 7 and len(st["simplex"]) == 5 and (tmp_path / "conv.png").stat().st_size > 1000
    ex = wb.json("trial", "export", "--store", db, "--out", tmp_path / "h.csv")
    df = pd.read_csv(ex["out"], comment="#")
    assert len(df) == 7 and (df["notes"] == "by hand").all()
    assert df["best_so_far"].iloc[-1] == pytest.approx(df["value"].max())


def test_tell_errors_through_the_cli(wb, tmp_path):
    db = tmp_path / "pool.db"
    wb.json("trial", "new", "--store", db)
    code, out, err = wb("trial", "tell", "--store", db, "0.1")
    assert code == 2 and "no open ask" in err
    wb.json("trial", "ask", "--store", db)
    code, out, err = wb("trial", "tell", "--store", db, "--ask", "5", "0.1")
    assert code == 2 and "matches no ask" in err
    wb.json("trial", "tell", "--store", db, "--ask", "1", "0.1")
    code, out, err = wb("trial", "tell", "--store", db, "--ask", "1", "0.2")
    assert code == 2 and "already told" in err
    code, out, err = wb("trial", "new", "--store", db)
    assert code == 2 and "already exists" in err


@pytest.mark.parametrize(
    "args, match",
    [
        (["--param", "theta_max_deg=90:0"], "inverted"),
        (["--param", "theta_max_deg=0:120"], "outside the valid range"),
        (["--param", "stroke_rate=1:2"], "unknown parameter 'stroke_rate'"),
        (["--param", "drag_transverse=100:200"], "can only change the gait"),
        (["--param", "period=1:2", "--x0", "period=9"], "outside its bounds"),
    ],
)
def test_bad_study_definitions(wb, tmp_path, args, match):
    db = tmp_path / "x.db"
    code, out, err = wb("trial", "new", "--store", db, *args)
    assert code == 2 and match in err
    assert not db.exists()


def test_a_failed_trial_is_told_with_its_reason(wb, tmp_path):
    db = tmp_path / "pool.db"
    wb.json("trial", "new", "--store", db)
    wb.json("trial", "ask", "--store", db)
    t = wb.json("trial", "tell", "--store", db, "--reason", "fell_over", "--notes", "capsized")
    assert t["tell"]["status"] == "failed" and t["tell"]["reason"] == "fell_over"
    wb.json("trial", "ask", "--store", db)
    t = wb.json("trial", "tell", "--store", db, "--failed")
    assert t["tell"]["reason"] == "model_error"  # no cause given
    wb.json("trial", "ask", "--store", db)
    code, out, err = wb("trial", "tell", "--store", db, "--reason", "wet")
    assert code == 2 and "unknown failure reason 'wet'" in err
    code, out, err = wb("trial", "tell", "--store", db, "--reason", "max_steps", "0.2")
    assert code == 2 and "not both" in err
    st = wb.json("trial", "status", "--store", db)
    assert st["failures"] == {"fell_over": 1, "model_error": 1} and st["trials_failed"] == 2
    code, out, err = wb("trial", "status", "--store", db)
    assert code == 0 and "fell_over: 1" in out


def test_rehearse_creates_a_missing_store(wb, tmp_path):
    db = tmp_path / "rehearsal.db"
    r = wb.json("trial", "rehearse", "--store", db, "--trials", "3", "--seed", "1")
    assert db.exists() and r["trials_run"] == 3 and r["trials_told"] == 3
    assert r["parameters"]["names"] == ["theta_offset", "theta_max", "period", "duty"]
    assert r["failures"] == {}  # every rehearsal trial of the paper's bounds simulates
    again = wb.json("trial", "rehearse", "--store", db, "--trials", "2", "--seed", "1")
    assert again["trials_told"] == 5  # the same store, continued


def test_the_old_swim_group_still_works_and_says_it_is_deprecated(capsys, tmp_path):
    from aquarom.cli import main

    code = main(["swim", "trial", "new", "--store", str(tmp_path / "old.db")])
    c = capsys.readouterr()
    assert code == 0 and (tmp_path / "old.db").exists()
    assert "deprecated" in (c.err + c.out).lower()
