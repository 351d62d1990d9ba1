"""CLI JSON of `aquarom quadruped leg|seabed|actuator|joint`, the old top-level spelling, and the quick reproduction."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aquarom.quadruped import PAPER_LEG, forward_kinematics


def test_leg_ik_fk_roundtrip(cli):
    d = cli.json("quadruped", "leg", "ik", "--x", "0.08", "--y", "-0.43", "--fy", "-47.175")
    q = np.radians(d["q_deg"])
    assert np.allclose(forward_kinematics(PAPER_LEG, q), [0.08, -0.43], atol=1e-9)
    assert d["torque_n_m"][1] > d["torque_n_m"][0] > 0
    f = cli.json("quadruped", "leg", "fk", "--q1-deg", str(d["q_deg"][0]), "--q2-deg", str(d["q_deg"][1]))
    assert f["foot_m"] == pytest.approx([0.08, -0.43], abs=1e-9)
    assert d["paper_Q_deg"] == pytest.approx([(-a) % 360 for a in d["q_deg"]])


def test_leg_ik_outside_is_a_one_line_error(cli):
    code, out, err = cli("quadruped", "leg", "ik", "--x", "0", "--y", "0")
    assert code == 2 and out == ""
    assert "outside the workspace" in err and "nearest reachable point" in err and "Traceback" not in err


def test_leg_workspace_and_trajectory(cli, tmp_path):
    fig = tmp_path / "ws.png"
    d = cli.json("quadruped", "leg", "workspace", "--n", "81", "--plot", str(fig))
    assert fig.stat().st_size > 1000
    assert d["table3_bias_about_O_reachable"] is False and d["area_m2"] > 0.1
    t = cli.json("quadruped", "leg", "trajectory", "--trajectory", "walk-demo", "--gait", "trot")
    assert t["stride_m"] == pytest.approx(0.08) and t["implied_speed_m_s"] == pytest.approx(0.04 * 4 / math.pi)
    assert t["phase_offsets"]["RH"] == 0.0 and t["phase_offsets"]["RF"] == 0.5
    code, _, err = cli("quadruped", "leg", "trajectory", "--trajectory", "table3")
    assert code == 2 and "leaves the workspace at t = 0 s" in err


def test_seabed_commands(cli):
    d = cli.json(
        "quadruped",
        "seabed",
        "contact",
        "--penetration",
        "0.001",
        "--rate",
        "0.0",
        "--slip",
        "0.01",
        "--load",
        "47.175",
    )
    assert d["normal_force_n"] == pytest.approx(0.62e-3)
    assert d["friction_force_n"] == pytest.approx(-0.62 * 0.62e-3)
    assert d["bearing_limit_n"] == pytest.approx(26.1972) and d["load_over_limit"] > 1 and d["warnings"]
    p = cli.json("quadruped", "seabed", "penetration", "--duration", "2", "--dt", "0.002")
    assert p["v_range"] == pytest.approx(6.52e-8, rel=2e-3)
    assert cli.json("quadruped", "seabed", "penetration", "--t-end", "2", "--dt", "0.002") == p
    code, _, err = cli("quadruped", "seabed", "contact", "--set", "stiffness=-1")
    assert code == 2 and "stiffness = -1" in err


def test_actuator_commands(cli, tmp_path):
    d = cli.json("quadruped", "actuator", "size", "--torque", "16.02", "--speed-rpm", "4.32")
    assert d["stages"] == 3 and d["feasible"] and d["output_speed_rpm"] == pytest.approx(1120 / 216)
    assert d["table5_stage_check"]["ratio_ring_fixed"] == 4.0
    p = cli.json("quadruped", "actuator", "pwm", "--rpm", "0", "--map", "paper")
    assert p["pwm_us"] == pytest.approx(1501.0)
    fig = tmp_path / "pwm.png"
    t = cli.json("quadruped", "actuator", "pwm", "--pwm-us", "1580", "--map", "table", "--plot", str(fig))
    assert t["speed_rpm"] == pytest.approx(1090.0) and fig.exists()
    code, _, err = cli("quadruped", "actuator", "pwm", "--pwm-us", "2100")
    assert code == 2 and "2100 us is outside the ESC's range [1100, 1900]" in err
    code, _, err = cli("quadruped", "actuator", "pwm", "--rpm", "2000")
    assert code == 2 and "2000 rpm is beyond" in err


def test_joint_track(cli):
    d = cli.json("quadruped", "joint", "track", "--joint", "q2", "--cycles", "0.5", "--map", "table")
    assert d["mse"]["deg"] == pytest.approx(d["mse"]["rad"] * (180 / math.pi) ** 2)
    assert 1100 <= d["pwm_range_us"][0] <= d["pwm_range_us"][1] <= 1900


def test_old_top_level_spelling_still_works_and_says_it_is_deprecated(cli):
    new = cli.json("quadruped", "leg", "fk", "--q1-deg", "-5", "--q2-deg", "-180")
    code, out, err = cli("leg", "fk", "--q1-deg", "-5", "--q2-deg", "-180", "--json")
    assert code == 0 and json.loads(out) == new
    assert "deprecated" in err.lower() and "leg" in err
    for group in ("seabed", "actuator", "joint"):
        code, out, err = cli(group, "--help")
        assert code == 0 and "deprecated" in (out + err).lower()
    code, out, _ = cli("--help")
    assert code == 0 and "quadruped" in out and " leg " not in out  # hidden from the top-level help


def test_requirements_file_in_either_spelling(cli, tmp_path):
    from aquarom.quadruped.actuator import REQUIREMENTS_SCHEMA, load_requirements

    new = {
        "schema": REQUIREMENTS_SCHEMA,
        "design": {"torque_n_m": 16.02, "speed_rad_s": 0.4524, "rms_torque_n_m": 9.0, "power_w": 5.0},
    }
    old = {
        "schema": REQUIREMENTS_SCHEMA,
        "design": {"torque_N_m": 16.02, "speed_rad_s": 0.4524, "rms_torque_N_m": 9.0, "power_W": 5.0},
    }
    outs = []
    for name, doc in (("new.json", new), ("old.json", old)):
        path = tmp_path / name
        path.write_text(json.dumps(doc))
        assert load_requirements(path)["design"]["torque_n_m"] == 16.02
        outs.append(cli.json("quadruped", "actuator", "size", "--requirements", str(path), "--basis", "rms"))
    assert outs[0]["design"]["torque_n_m"] == outs[1]["design"]["torque_n_m"] == 16.02
    assert outs[0]["stages"] == outs[1]["stages"] and outs[0]["requirement"] == outs[1]["requirement"]
    assert outs[1]["requirement"]["rms_torque"] == 9.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**old, "design": {**old["design"], "torque_n_m": 1.0}}))
    code, _, err = cli("quadruped", "actuator", "size", "--requirements", str(bad))
    assert code == 2 and "disagree" in err


def test_quick_reproduction(tmp_path):
    from aquarom.reproduce import run

    sections, errors = run(["quadruped"], tmp_path, quick=True)
    assert not errors
    claims = json.loads((tmp_path / "results.json").read_text())
    ids = {c["id"]: c for c in claims}
    for key in (
        "quadruped.eq7.f_limit",
        "quadruped.sec31.mud_mass",
        "quadruped.sec43.gearbox_speed",
        "quadruped.sec43.gearbox_torque",
        "quadruped.table1.v_range",
        "quadruped.table1.depth_paper_method",
        "quadruped.eq9.value_at_0rpm",
        "quadruped.fig17.mse_q1",
        "quadruped.fig18.mse_q2",
    ):
        assert key in ids
    assert ids["quadruped.eq7.f_limit"]["status"] == "reproduced"
    assert ids["quadruped.table1.depth_integral"]["status"] == "differs"
    assert all(c["status"] == "reproduced" or c.get("explanation") for c in claims)
    assert (tmp_path / "report.html").read_text().count("<img") >= 8
