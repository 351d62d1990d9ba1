"""``aquarom swimmer compare-models`` through subprocesses: the table, the map, the files, bad input."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[3] / "src")


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run(
        [sys.executable, "-m", "aquarom.cli", "swimmer", "compare-models", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
        cwd=cwd,
    )


def test_table_map_and_files(tmp_path):
    out, mp, fig = tmp_path / "table.csv", tmp_path / "map.json", tmp_path / "speed.png"
    p = _cli(
        "--model", "sc", "--model", "pf", "--gait", "rowing", "--gait", "sinusoid", "--strokes", "1",
        "--periods", "0.5,1.5", "--duties", "0.2,0.6", "--map-strokes", "1",
        "--out", str(out), "--map-out", str(mp), "--plot", str(fig), "--json",
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    rows = doc["table"]["rows"]
    assert [(r["gait"], r["model"]) for r in rows] == [
        ("rowing", "sc"), ("rowing", "pf"), ("sinusoid", "sc"), ("sinusoid", "pf"),
    ]  # fmt: skip
    assert all(r["status"] == "success" for r in rows)
    with out.open() as f:
        table = list(csv.DictReader(f))
    assert len(table) == 4 and float(table[2]["forward_speed_m_s"]) == rows[2]["forward_speed_m_s"]
    m = json.loads(mp.read_text())
    assert m["period_s"] == [0.5, 1.5] and list(m["speed_difference"]) == ["sc|pf"]
    assert doc["map"]["speed_difference"] == m["speed_difference"]
    assert fig.stat().st_size > 1000


def _one_error(p: subprocess.CompletedProcess, *words: str) -> None:
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), p.stderr
    assert "Traceback" not in p.stderr and p.stdout == ""
    for w in words:
        assert w in lines[0]


def test_bad_input_is_one_error_line_and_writes_nothing(tmp_path):
    out = tmp_path / "t.csv"
    _one_error(_cli("--model", "navier", "--out", str(out)), "navier")
    _one_error(_cli("--model", "sc", "--periods", "0.5,nan", "--out", str(out)), "--periods")
    _one_error(_cli("--model", "sc", "--gait", "moonwalk", "--out", str(out)), "moonwalk")
    _one_error(_cli("--model", "sc", "--out", str(tmp_path / "missing" / "t.csv")), "--out")
    _one_error(_cli("--model", "sc", "--out", str(tmp_path / "t.txt")), "--out")
    _one_error(_cli("--model", "sc", "--plot", str(tmp_path / "p.png")), "--grid")
    assert list(tmp_path.iterdir()) == []
