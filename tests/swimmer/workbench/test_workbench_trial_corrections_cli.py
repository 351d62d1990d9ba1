"""`swimmer trial tell` refuses implausible values; `amend`, `retract`, `history` through the CLI (subprocesses)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", "import sys; from aquarom.cli import main; sys.exit(main())", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=cwd,
    )


def _ok(*args: str, cwd: Path) -> dict:
    r = _cli(*args, "--json", cwd=cwd)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def _one_error(r: subprocess.CompletedProcess) -> str:
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("error:"), r.stderr
    assert "Traceback" not in r.stderr
    return lines[0]


def test_tell_1e308_refused_force_stores_it_flagged_and_amend_fixes_it(tmp_path):
    db = "s.db"
    T = ("swimmer", "trial")
    _ok(*T, "new", "--store", db, "--param", "period=0.5:3", "--param", "duty=0.2:0.8", cwd=tmp_path)
    for v in ("0.11", "0.21", "0.16"):
        _ok(*T, "ask", "--store", db, cwd=tmp_path)
        _ok(*T, "tell", "--store", db, v, cwd=tmp_path)
    _ok(*T, "ask", "--store", db, cwd=tmp_path)
    msg = _one_error(_cli(*T, "tell", "--store", db, "1e308", cwd=tmp_path))
    assert "1e+308" in msg and "plausible range [-1.99, 2.31] m" in msg and "--force" in msg
    s = _ok(*T, "status", "--store", db, cwd=tmp_path)
    assert s["trials_told"] == 3 and s["open_ask"]["id"] == 4  # nothing stored
    told = _ok(*T, "tell", "--store", db, "1e308", "--force", cwd=tmp_path)
    assert told["best"]["value"] == 1e308
    s = _ok(*T, "status", "--store", db, cwd=tmp_path)
    assert s["trials_forced"] == 1 and s["best"]["trial"] == 4
    # amend: a value is refused as implausible too, then fixed
    _one_error(_cli(*T, "amend", "4", "31", "--store", db, "--reason", "cm as m", cwd=tmp_path))
    r = _cli(*T, "amend", "4", "0.31", "--store", db, cwd=tmp_path)  # --reason is required (a usage error)
    assert r.returncode == 2 and "--reason" in r.stderr and "Traceback" not in r.stderr
    out = _ok(*T, "amend", "4", "0.31", "--store", db, "--reason", "cm typed as m", cwd=tmp_path)
    assert out["best"]["value"] == 0.31 and out["best"]["trial"] == 4
    out = _ok(*T, "retract", "1", "--store", db, "--reason", "the battery was flat", cwd=tmp_path)
    assert out["trial"] == 1
    log = _ok(*T, "history", "--store", db, cwd=tmp_path)["log"]
    assert [(e["trial"], e["action"]) for e in log] == [
        (1, "tell"),
        (2, "tell"),
        (3, "tell"),
        (4, "tell"),
        (4, "amend"),
        (1, "retract"),
    ]
    assert log[3]["value"] == 1e308 and log[3]["forced"] and log[4]["note"] == "cm typed as m"
    assert log[5]["note"] == "the battery was flat"
    # the human table shows the amendment
    r = _cli(*T, "history", "--store", db, cwd=tmp_path)
    assert r.returncode == 0 and "amend" in r.stdout + r.stderr and "retract" in r.stdout + r.stderr
    # retracted trial 1: its point is asked again
    a = _ok(*T, "ask", "--store", db, cwd=tmp_path)
    assert a["ask"]["id"] == 5 and a["ask"]["kind"] == "initial"


def test_told_twice_points_to_amend_and_errors_are_one_line(tmp_path):
    db = "s.db"
    T = ("swimmer", "trial")
    _ok(*T, "new", "--store", db, cwd=tmp_path)
    _ok(*T, "ask", "--store", db, cwd=tmp_path)
    _ok(*T, "tell", "--store", db, "0.2", cwd=tmp_path)
    msg = _one_error(_cli(*T, "tell", "--store", db, "--ask", "1", "0.3", cwd=tmp_path))
    assert "already told" in msg and "trial amend 1" in msg
    msg = _one_error(_cli(*T, "amend", "9", "0.3", "--store", db, "--reason", "x", cwd=tmp_path))
    assert "no such trial" in msg
    msg = _one_error(_cli(*T, "tell", "--store", db, "nan", cwd=tmp_path))
    assert "finite" in msg or "nan" in msg.lower()
