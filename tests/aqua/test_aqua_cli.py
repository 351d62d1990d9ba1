"""The `aquarom aqua` commands: JSON parsed and checked against the library, bad input rejected."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from aquarom.aqua.characterization import characterize
from aquarom.aqua.params import PRESETS, preset


def test_presets_json(cli):
    d = cli.json("aqua", "presets")
    names = [p["name"] for p in d["presets"]]
    assert names == PRESETS.names()
    yaw = d["presets"][names.index("yaw")]
    assert yaw["params"]["flipper"]["m_off"] == -0.03 and yaw["targets"]["saturation_knee_pct"] == 75.0
    one = cli.json("aqua", "presets", "pitch")
    assert one["presets"][0]["params"] == preset("pitch").to_dict()
    code, out, err = cli("aqua", "presets")
    assert code == 0 and "pitch" in out


def test_simulate_json_out_and_plot(cli, tmp_path):
    out, png = tmp_path / "traj.csv", tmp_path / "sim.png"
    d = cli.json(
        "aqua",
        "simulate",
        "--axis",
        "pitch",
        "--command",
        "100",
        "--step-at",
        "0.5",
        "--duration",
        "3",
        "--out",
        out,
        "--plot",
        png,
    )
    s = d["summary"]
    assert s["steady_rate_deg_s"] == pytest.approx(20.0, rel=1e-6)
    assert s["response_time_s"] == pytest.approx(
        characterize(preset("pitch"), [100], curve=False).response(100.0).response_time, abs=2e-3
    )
    df = pd.read_csv(out)
    assert list(df.columns) == [
        "time_s",
        "command_pct",
        "filter_pct",
        "surface_deg",
        "moment_n_m",
        "angle_deg",
        "rate_deg_s",
    ]
    assert len(df) == d["n_steps"] == 3000
    assert df["angle_deg"].iloc[-1] == pytest.approx(s["final_angle_deg"])
    assert png.stat().st_size > 1000
    # --set overrides (short and dotted names)
    d2 = cli.json(
        "aqua", "simulate", "--axis", "pitch", "--set", "c1=15.135312690531792", "--set", "flipper.k1=5.045104230177264"
    )
    assert d2["summary"]["steady_rate_deg_s"] == pytest.approx(10.0, rel=1e-6)


def test_characterize_json_matches_library(cli, tmp_path):
    png = tmp_path / "ch.png"
    d = cli.json("aqua", "characterize", "--axis", "yaw", "--plot", png)
    ch = characterize(preset("yaw"))
    assert d["saturation_command_pct"] == pytest.approx(75.0)
    assert [r["command_pct"] for r in d["rows"]] == [25.0, 50.0, 75.0, 100.0, -25.0, -50.0, -75.0, -100.0]
    for row, r in zip(d["rows"], ch.responses):
        assert row["steady_rate_deg_s"] == pytest.approx(math.degrees(r.steady_rate))
        assert row["response_time_s"] == pytest.approx(r.response_time)
    assert d["offset_rate_deg_s"] < 0 and png.exists()


@pytest.fixture(scope="module")
def synth_logs(tmp_path_factory):
    from aquarom.cli import main

    d = tmp_path_factory.mktemp("logs")
    assert (
        main(
            [
                "aqua",
                "synth",
                "--axis",
                "pitch",
                "--out",
                str(d / "est_{seed}.csv"),
                "--seed",
                "1,2",
                "--duration",
                "20",
                "--level",
                "100",
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "aqua",
                "synth",
                "--axis",
                "pitch",
                "--out",
                str(d / "val.parquet"),
                "--seed",
                "3",
                "--duration",
                "20",
                "--level",
                "50,100",
                "--pattern",
                "levels",
            ]
        )
        == 0
    )
    return d


def test_synth_writes_valid_logs(cli, tmp_path):
    d = cli.json(
        "aqua",
        "synth",
        "--axis",
        "roll",
        "--out",
        tmp_path / "r_{seed}.csv",
        "--seed",
        "4,5",
        "--duration",
        "5",
        "--hold",
        "0.3,0.6",
    )
    assert [f["seed"] for f in d["files"]] == [4, 5]
    for f in d["files"]:
        df = pd.read_csv(f["path"], comment="#")
        assert list(df.columns) == ["time_s", "command_pct", "angle_deg", "rate_deg_s"]
        assert len(df) == f["rows"] == 501
    again = cli.json(
        "aqua",
        "synth",
        "--axis",
        "roll",
        "--out",
        tmp_path / "again.csv",
        "--seed",
        "4",
        "--duration",
        "5",
        "--hold",
        "0.3,0.6",
    )
    assert pd.read_csv(again["files"][0]["path"], comment="#").equals(
        pd.read_csv(d["files"][0]["path"], comment="#")
    )  # seeded


def test_fit_json(cli, synth_logs, tmp_path):
    out, png = tmp_path / "fit.json", tmp_path / "fit.png"
    d = cli.json(
        "aqua",
        "fit",
        synth_logs / "est_1.csv",
        synth_logs / "est_2.csv",
        "--axis",
        "pitch",
        "--validate",
        synth_logs / "val.parquet",
        "--out",
        out,
        "--plot",
        png,
    )
    p = {x["name"]: x for x in d["parameters"]}
    truth = preset("pitch")
    assert p["k1"]["value"] == pytest.approx(truth.flipper.k1, rel=0.03) and p["k1"]["free"]
    assert p["c1"]["value"] == pytest.approx(truth.body.c1, rel=0.03) and p["c1"]["se"] > 0
    assert p["c2"]["free"] is False and p["c2"]["value"] == 0.0
    assert [m["role"] for m in d["estimation"] + d["validation"]] == ["estimation", "estimation", "validation"]
    assert d["validation_summary"]["max_error_deg"] < 2.0
    assert any("I is fixed" in n for n in d["notes"])
    assert json.loads(out.read_text())["parameters"] == d["parameters"] and png.exists()


def test_fit_compare_damping(cli, synth_logs):
    d = cli.json(
        "aqua",
        "fit",
        synth_logs / "est_1.csv",
        "--axis",
        "pitch",
        "--damping",
        "compare",
        "--validate",
        synth_logs / "val.parquet",
    )
    assert [r["damping"] for r in d["rows"]] == ["linear", "linear+quadratic"]
    assert set(d["preferred"]) == {"aic", "bic", "validation"}
    assert d["selected"] == "linear"  # the logs were made with linear damping: the simpler law is kept
    assert "BIC by more than 2" in d["rule"]


def test_bad_log_is_rejected_and_nothing_written(cli, tmp_path, synth_logs):
    bad = tmp_path / "bad.csv"
    pd.read_csv(synth_logs / "est_1.csv", comment="#").drop(columns=["angle_deg"]).to_csv(bad, index=False)
    out = tmp_path / "fit.json"
    code, stdout, err = cli("aqua", "fit", synth_logs / "est_1.csv", bad, "--axis", "pitch", "--out", out)
    assert code == 2 and stdout == ""
    assert str(bad) in err and "angle_deg" in err
    assert not out.exists()


@pytest.mark.parametrize(
    "args, fragment",
    [
        (("aqua", "simulate", "--axis", "pitch", "--set", "c1=-1"), "Body.c1 = -1"),
        (("aqua", "simulate", "--axis", "heave"), "--axis 'heave' is not valid"),
        (("aqua", "simulate", "--axis", "pitch", "--preset", "yaw"), "'yaw' is a yaw preset"),
        (("aqua", "simulate", "--axis", "pitch", "--preset", "nope"), "unknown AQUA axis preset 'nope'"),
        (("aqua", "simulate", "--command", "120"), "--command 120 % is outside the valid range"),
        (("aqua", "characterize", "--commands", "25,0"), "must be non-zero"),
        (("aqua", "synth", "--out", "x.txt"), "--out 'x.txt' has extension '.txt'; valid: .csv"),
        (("aqua", "synth", "--out", "a.csv", "--seed", "1,2"), "must contain '{seed}'"),
        (("aqua", "fit", "nolog.csv", "--axis", "pitch"), "no such file"),
        (("aqua", "fit", "nolog.csv", "--bound", "k1=3"), "NAME=LOW:HIGH"),
        (("aqua", "fit", "nolog.csv", "--damping", "cubic"), "--damping 'cubic' is not valid"),
    ],
)
def test_cli_errors(cli, tmp_path, monkeypatch, args, fragment):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli(*args)
    assert code == 2
    assert fragment in " ".join(err.split())
    assert list(tmp_path.iterdir()) == []


def test_simulate_replays_a_log(cli, synth_logs):
    d = cli.json("aqua", "simulate", "--axis", "pitch", "--log", synth_logs / "est_1.csv")
    df = pd.read_csv(synth_logs / "est_1.csv", comment="#")
    assert d["input"].startswith("command of") and d["n_steps"] == int(round(df["time_s"].iloc[-1] / 0.001)) + 1
    # the replayed (noise-free) model ends near the logged angle minus the 1 deg IMU bias
    assert d["summary"]["final_angle_deg"] == pytest.approx(df["angle_deg"].iloc[-1] - 1.0, abs=1.5)


def test_simulate_solver_and_backend_options(cli):
    base = ("aqua", "simulate", "--axis", "roll", "--command", "60", "--duration", "1.5")
    rk4 = cli.json(*base)
    assert rk4["model"] == "aqua.axis" and rk4["backend"] == "compiled" and rk4["solver"]["method"] == "rk4"
    ref = cli.json(*base, "--backend", "reference")
    assert ref["backend"] == "reference"
    assert ref["summary"]["final_angle_deg"] == pytest.approx(rk4["summary"]["final_angle_deg"], rel=1e-10)
    eul = cli.json(*base, "--solver", "euler", "--substeps", "4")
    assert eul["solver"] == {"name": "euler", "method": "euler", "substeps": 4, "max_abs": 1e6}
    # a different integrator: close (1 ms periods), not identical
    assert eul["summary"]["final_angle_deg"] != rk4["summary"]["final_angle_deg"]
    assert eul["summary"]["final_angle_deg"] == pytest.approx(rk4["summary"]["final_angle_deg"], rel=1e-2)
    for args, fragment in (
        ((*base, "--solver", "rk2"), "--solver 'rk2' is not valid"),
        ((*base, "--backend", "gpu"), "backend = 'gpu' is not valid"),
        ((*base, "--substeps", "0"), "substeps"),
    ):
        code, out, err = cli(*args)
        assert code == 2 and out == "" and fragment in " ".join(err.split())
