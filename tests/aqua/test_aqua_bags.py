"""AQUA logs from ROS bags: the same experiment as the CSV path, all axes in one pass, `aqua fit BAG --map` via the CLI."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from aquarom.aqua.bags import experiments_from_bag, load_recordings
from aquarom.aqua.logs import load_log
from aquarom.aqua.params import preset
from aquarom.aqua.synth import synthesize
from aquarom.errors import AquaromWarning, ParameterError
from aquarom.recordings import convert_quat, quat_from_euler, write_bag

SRC = Path(__file__).resolve().parents[2] / "src"

MAP = """
frame = "{frame}"
[attitude]
topic = "/imu/data"
[commands.pitch]
topic = "/aqua/cmd/pitch"
field = "data"
scale = 100.0
[commands.roll]
topic = "/aqua/cmd/roll"
field = "data"
scale = 100.0
"""


def _bag(tmp_path, storage="mcap", frame="ENU", duration=8.0, gap=None):
    """A pitch log and a roll log of the presets, recorded together as one bag (commands as fractions)."""
    dp = synthesize(preset("pitch"), duration=duration, rate_hz=100.0, seed=1)
    dr = synthesize(preset("roll"), duration=duration, rate_hz=100.0, seed=2)
    t = dp.time_s.to_numpy()
    pitch, roll = np.radians(dp.angle_deg.to_numpy()), np.radians(dr.angle_deg.to_numpy())
    q_ned = quat_from_euler(roll, pitch, np.zeros_like(t))
    rate_ned = np.column_stack([np.radians(dr.rate_deg_s), np.radians(dp.rate_deg_s), np.zeros_like(t)])
    if frame == "ENU":
        q, rate = convert_quat(q_ned, "NED", "ENU"), rate_ned * [1, -1, -1]
    else:
        q, rate = q_ned, rate_ned
    keep = np.ones(t.size, bool) if gap is None else ~((t >= gap[0]) & (t < gap[0] + gap[1]))
    cmds = {
        "/aqua/cmd/pitch": (t, dp.command_pct.to_numpy() / 100.0),
        "/aqua/cmd/roll": (t, dr.command_pct.to_numpy() / 100.0),
    }
    path = tmp_path / ("run.bag" if storage == "ros1" else "run")
    write_bag(path, t[keep], q[keep], rate=rate[keep], commands=cmds, storage=storage)
    mp = tmp_path / "map.toml"
    mp.write_text(MAP.format(frame=frame))
    dp.to_csv(tmp_path / "pitch.csv", index=False, float_format="%.12g")
    return path, mp, dp, dr


@pytest.mark.parametrize("storage, frame", [("mcap", "ENU"), ("sqlite3", "NED"), ("ros1", "ENU")])
def test_a_bag_gives_the_experiments_of_the_csv_path(tmp_path, storage, frame):
    path, mp, dp, dr = _bag(tmp_path, storage, frame)
    exps = experiments_from_bag(path, mp)
    assert set(exps) == {"pitch", "roll"}  # every commanded axis from one recording, one pass
    csv = load_log(tmp_path / "pitch.csv")
    e = exps["pitch"]
    assert e.n == csv.n and e.t == pytest.approx(csv.t, abs=1e-9)
    assert e.command_pct == pytest.approx(csv.command_pct, abs=1e-9)
    assert e.angle == pytest.approx(csv.angle, abs=1e-9)
    assert e.rate is not None and csv.rate is not None and e.rate == pytest.approx(csv.rate, abs=1e-9)
    r = exps["roll"]
    assert r.angle == pytest.approx(np.radians(dr.angle_deg.to_numpy()), abs=1e-9)
    assert r.command_pct == pytest.approx(dr.command_pct.to_numpy(), abs=1e-9)


def test_a_bag_needs_a_mapping_and_the_axis_must_be_commanded(tmp_path):
    path, mp, *_ = _bag(tmp_path, duration=3.0)
    with pytest.raises(ParameterError, match="is a ROS bag: give --map"):
        load_recordings([path])
    with pytest.raises(ParameterError, match=r"no \[commands.yaw\] table"):
        load_recordings([path], mapping=mp, axis="yaw")
    mixed = load_recordings([path, tmp_path / "pitch.csv"], mapping=mp, axis="pitch")
    assert mixed[0].angle == pytest.approx(mixed[1].angle, abs=1e-9)


def test_a_gap_in_the_attitude_is_warned_and_noted(tmp_path):
    path, mp, *_ = _bag(tmp_path, duration=4.0, gap=(2.0, 0.3))
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        e = experiments_from_bag(path, mp, ["pitch"])["pitch"]
    msgs = [str(x.message) for x in w if issubclass(x.category, AquaromWarning)]
    assert len(msgs) == 1 and "1 gap(s)" in msgs[0] and "0.31 s at 1.99 s" in msgs[0]
    assert any("gap" in n for n in e.notes)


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


def test_aqua_fit_bag_with_map_equals_the_csv_fit(tmp_path):
    path, mp, *_ = _bag(tmp_path, duration=8.0)
    a = _cli("aqua", "fit", path, "--map", mp, "--axis", "pitch", "--single-start", "--json", cwd=tmp_path)
    assert a.returncode == 0, a.stderr
    b = _cli("aqua", "fit", tmp_path / "pitch.csv", "--axis", "pitch", "--single-start", "--json", cwd=tmp_path)
    assert b.returncode == 0, b.stderr
    ea = {e["name"]: e["value"] for e in json.loads(a.stdout)["parameters"]}
    eb = {e["name"]: e["value"] for e in json.loads(b.stdout)["parameters"]}
    assert ea.keys() == eb.keys() and all(ea[k] == pytest.approx(eb[k], rel=1e-6, abs=1e-9) for k in ea)


@pytest.mark.parametrize(
    "edit, needle",
    [
        (lambda m: m.replace('"/imu/data"', '"/imu"'), "no topic '/imu' in the bag; topics present: /imu/data"),
        (lambda m: m.replace('topic = "/imu/data"', 'topic = "/aqua/cmd/roll"'), "not one of sensor_msgs/msg/Imu"),
        (lambda m: m.replace('field = "data"', 'field = "value"', 1), "no numeric field 'value'"),
    ],
)
def test_bad_mappings_give_one_error_line_and_exit_2(tmp_path, edit, needle):
    path, mp, *_ = _bag(tmp_path, duration=2.0)
    mp.write_text(edit(mp.read_text()))
    r = _cli("aqua", "fit", path, "--map", mp, cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.stderr
    assert "Traceback" not in r.stderr


def test_a_truncated_bag_and_a_foreign_file_at_the_cli(tmp_path):
    path, mp, *_ = _bag(tmp_path, duration=4.0)
    f = next(path.glob("*.mcap"))
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    r = _cli("aqua", "fit", path, "--map", mp, cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "truncated" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    png = tmp_path / "photo.mcap"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(64))
    r = _cli("aqua", "fit", png, "--map", mp, cwd=tmp_path)
    assert r.returncode == 2 and "is a PNG image, not a mcap bag" in r.stderr


def test_a_bag_as_a_multi_axis_recording_fits_every_commanded_axis(tmp_path):
    """`recording_from_bag` = the per-axis experiments; `fit_axes` on it = the single-axis fit of the CSV log."""
    from aquarom.aqua.bags import recording_from_bag
    from aquarom.aqua.identify import fit, fit_axes

    path, mp, dp, dr = _bag(tmp_path, "mcap", "ENU")
    rec = recording_from_bag(path, mp)
    exps = experiments_from_bag(path, mp)
    assert set(rec.commands) == {"pitch", "roll"} and len(rec.sha256) == 64
    for a in ("pitch", "roll"):
        e = rec.experiment(a, a)
        assert e.angle == pytest.approx(exps[a].angle, abs=1e-12)
        assert e.command_pct == pytest.approx(exps[a].command_pct, abs=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AquaromWarning)
        start = {a: preset(a).replace(**{"flipper.k1": 1.4 * preset(a).flipper.k1}) for a in ("pitch", "roll")}
        res = fit_axes(rec, start, axes=("pitch", "roll"), multistart=False)
        # fit_axes' default Jacobian is the sensitivities', fit's the differences': compare like with like
        alone = fit([load_log(tmp_path / "pitch.csv")], start["pitch"], multistart=False, jacobian="sensitivities")
    for name in ("c1", "k1", "k2", "t_sat"):
        # the CSV holds 12 significant digits and the optimiser stops at its tolerance: 1e-4 relative
        assert res["pitch"].estimate(name).value == pytest.approx(alone.estimate(name).value, rel=1e-4), name
    # the roll axis, from the same bag in the same call, is the single-axis fit of its experiment
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AquaromWarning)
        roll = fit([exps["roll"]], start["roll"], multistart=False, jacobian="sensitivities")
    assert res["roll"].ssr == pytest.approx(roll.ssr, rel=1e-6)


def test_aqua_fit_bag_with_map_and_axes_fits_both_axes_and_exports(tmp_path):
    """`aqua fit BAG --map M --axes all --export`: every commanded axis, the model file names the bag's hash."""
    path, mp, *_ = _bag(tmp_path, duration=8.0)
    out = tmp_path / "model.json"
    a = _cli("aqua", "fit", path, "--map", mp, "--axes", "all", "--single-start", "--export", out, cwd=tmp_path)
    assert a.returncode == 0, a.stderr
    doc = json.loads(out.read_text())
    text = json.dumps(doc)
    assert "pitch" in text and "roll" in text
    b = _cli("aqua", "fit", path, "--axes", "all", "--single-start", cwd=tmp_path)  # a bag needs its map
    assert b.returncode == 2 and b.stderr.startswith("error:") and "--map" in b.stderr
