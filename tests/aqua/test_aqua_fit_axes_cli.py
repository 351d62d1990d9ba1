"""`aquarom aqua fit REC --axes all --bootstrap N --multiple-shooting S --export model.json`, and its bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from aquarom.aqua.params import preset
from aquarom.aqua.recording import write_recording
from aquarom.aqua.synth import synthesize_recording

SRC = Path(__file__).resolve().parents[2] / "src"


@pytest.fixture(scope="module")
def rec_path(tmp_path_factory):
    d = tmp_path_factory.mktemp("rec")
    df = synthesize_recording({a: preset(a) for a in ("roll", "yaw")}, duration=12.0, seed=9)
    return write_recording(d / "rec.csv", df)


def test_fit_axes_export_and_simulate_it(rec_path, tmp_path, cli):
    model = tmp_path / "model.json"
    code, out, err = cli(
        "aqua",
        "fit",
        rec_path,
        "--axes",
        "all",
        "--bootstrap",
        "40",
        "--multiple-shooting",
        "6",
        "--single-start",
        "--export",
        model,
    )
    assert code == 0, err
    assert "command-to-axis map" in out and "Ljung-Box" in out and "boot" in out
    assert "AQUA roll fit" in out and "AQUA yaw fit" in out
    doc = json.loads(model.read_text())
    assert set(doc["axes"]) == {"roll", "yaw"}
    assert doc["provenance"]["sources"][0]["sha256"]
    assert doc["axes"]["yaw"]["fit"]["multiple_shooting_segment_s"] == 6.0
    sim = cli.json("aqua", "simulate", "--model", model, "--axis", "yaw", "--duration", "1")
    assert sim["axis"] == "yaw"
    assert sim["params"]["flipper"]["k1"] == pytest.approx(doc["axes"]["yaw"]["model"]["flipper"]["k1"])


def test_single_log_fit_shows_the_residual_test(tmp_path, cli):
    from aquarom.aqua.logs import write_log
    from aquarom.aqua.synth import synthesize

    log = write_log(tmp_path / "log.csv", synthesize(preset("pitch"), duration=6.0, seed=2))
    doc = cli.json("aqua", "fit", log, "--single-start", "--bootstrap", "20")
    assert "white_noise" in doc["diagnostics"] and doc["bootstrap"]["resamples"] == 20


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


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--axes", "all", "--bootstrap", "5"], ["--bootstrap", "20"]),
        (["--axes", "all", "--multiple-shooting", "-1"], ["--multiple-shooting"]),
        (["--axes", "all", "--auto-shooting", "--multiple-shooting", "2"], ["--auto-shooting", "--multiple-shooting"]),
        (["--axes", "surge"], ["--axes", "surge"]),
        (["--axes", "all", "--command-map", "roll=heave"], ["--command-map"]),
        (["--command-map", "roll=yaw"], ["--command-map", "--axes"]),
        (["--axes", "all", "--command-map", "roll=yaw,yaw=roll"], ["contradicts", "axis roll", "axis yaw"]),
        (["--axes", "all", "--export", "m.txt"], ["--export", ".json"]),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(rec_path, tmp_path, extra, words):
    out = tmp_path / "model.json"
    args = ["aqua", "fit", rec_path, *extra]
    if "--export" not in extra:
        args += ["--export", out]
    proc = _cli(*args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and "compiling numba" not in ln]
    assert len(lines) == 1 and lines[0].startswith("error:"), proc.stderr
    for w in words:
        assert w in lines[0]
    assert "Traceback" not in proc.stderr and not out.exists() and not (tmp_path / "m.txt").exists()
