"""Logs in the wrong units are refused with the evidence and the override; the override lets them through.

Each case writes a real CSV of a synthetic pitch log with one column in other units (a
fractional command, radians, rad/s, milliseconds) or a duplicated column, and checks the
library (:func:`aquarom.aqua.logs.load_log`) and the CLI in a subprocess (one ``error:``
line naming the column, exit 2, no traceback, nothing written).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aquarom.aqua.logs import check_plausible, experiment_from_arrays, load_log
from aquarom.aqua.params import preset
from aquarom.aqua.synth import synthesize
from aquarom.errors import DataFormatError

SRC = Path(__file__).resolve().parents[2] / "src"


@pytest.fixture(scope="module")
def frame():
    return synthesize(preset("pitch"), duration=6.0, level=100.0, hold=(1.0, 1.5), seed=5)


def _write(path: Path, df) -> Path:
    df.to_csv(path, index=False, float_format="%.9g")
    return path


# column edits that make a log implausible, the column the message must name, and a word of the evidence
CASES = {
    "fraction": (lambda d: d.assign(command_pct=d.command_pct / 100.0), "command_pct", "fraction"),
    "radians": (lambda d: d.assign(angle_deg=np.radians(d.angle_deg)), "angle_deg", "radians"),
    "rate_rad_s": (lambda d: d.assign(rate_deg_s=np.radians(d.rate_deg_s)), "rate_deg_s", "rad/s"),
    "milliseconds": (lambda d: d.assign(time_s=d.time_s * 1000.0), "time_s", "milliseconds"),
}


def _cli(*args, cwd):
    env = dict(os.environ, PYTHONPATH=str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run(
        [sys.executable, "-c", "import sys; from aquarom.cli import main; sys.exit(main())", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=300,
    )


def test_a_plausible_log_passes(frame, tmp_path):
    exp = load_log(_write(tmp_path / "ok.csv", frame))
    assert exp.n == len(frame) and np.max(np.abs(exp.command_pct)) == 100.0


@pytest.mark.parametrize("case", sorted(CASES))
def test_implausible_log_is_refused_naming_column_evidence_and_override(case, frame, tmp_path):
    edit, column, word = CASES[case]
    path = _write(tmp_path / f"{case}.csv", edit(frame))
    with pytest.raises(DataFormatError) as exc:
        load_log(path)
    msg = str(exc.value)
    assert repr(column) in msg and word in msg and str(path) in msg
    assert "--no-plausibility-checks" in msg and "plausibility=False" in msg
    # the override lets the same file through, with its values as written
    exp = load_log(path, plausibility=False)
    assert exp.n == len(frame)
    # the arrays path refuses it too
    d = edit(frame)
    with pytest.raises(DataFormatError, match=column):
        experiment_from_arrays(d.time_s, d.command_pct, d.angle_deg, d.rate_deg_s)


def test_small_degree_motions_and_slow_but_real_logs_pass():
    """No false alarm: a 10 % command log (small angles in degrees) and a 5 Hz log load fine."""
    m = preset("pitch")
    for kw in ({"level": 10.0}, {"rate_hz": 5.0}):
        df = synthesize(m, duration=8.0, seed=7, **kw)
        check_plausible(df, "x")
        exp = experiment_from_arrays(df.time_s, df.command_pct, df.angle_deg, df.rate_deg_s)
        assert exp.n == len(df)


def test_duplicated_column_is_refused_naming_it(frame, tmp_path):
    path = tmp_path / "dup.csv"
    body = frame.assign(angle_deg_2=frame.angle_deg + 5.0)
    text = body.to_csv(index=False, float_format="%.9g").replace("angle_deg_2", "angle_deg", 1)
    path.write_text(text)
    with pytest.raises(DataFormatError) as exc:
        load_log(path)
    assert "'angle_deg' appears more than once" in str(exc.value) and "angle_deg.1" in str(exc.value)
    with pytest.raises(DataFormatError, match="appears more than once"):
        load_log(path, plausibility=False)  # not a plausibility question: never accepted


@pytest.mark.parametrize("case", sorted(CASES))
def test_cli_refuses_with_one_error_line(case, frame, tmp_path):
    edit, column, word = CASES[case]
    path = _write(tmp_path / f"{case}.csv", edit(frame))
    out = tmp_path / "fit.json"
    proc = _cli("aqua", "fit", path, "--out", out, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), proc.stderr
    assert column in lines[0] and word in lines[0] and "--no-plausibility-checks" in lines[0]
    assert "Traceback" not in proc.stderr and not out.exists()


def test_cli_override_lets_the_log_through(frame, tmp_path):
    path = _write(tmp_path / "frac.csv", CASES["fraction"][0](frame))
    refused = _cli("aqua", "simulate", "--log", path, "--json", cwd=tmp_path)
    assert refused.returncode == 2 and "command_pct" in refused.stderr
    ok = _cli("aqua", "simulate", "--log", path, "--no-plausibility-checks", "--json", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    assert "fraction" not in ok.stderr
    doc = json.loads(ok.stdout)
    assert doc["n_steps"] > 0 and str(path) in doc["input"]
