"""Gait setpoints, results, envelope, failures."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from aquarom.errors import ParameterError
from aquarom.quadruped.fivebar import forward_kinematics
from aquarom.quadruped.gait import TRAJECTORY_PRESETS
from aquarom.quadruped.multibody import (
    JOINT_NAMES,
    QuadrupedGait,
    RobotParams,
    SimOptions,
    gait_from_preset,
    joint_setpoints,
    requirement_envelope,
    simulate,
    stride_amplitude_for_speed,
)


def test_stride_amplitude_formula():
    # duty 0.5: A = v pi / (2 omega); the general form reduces to it
    assert stride_amplitude_for_speed(0.2, 4.0, 0.5) == pytest.approx(0.2 * math.pi / 8)
    # a longer stance at the same speed needs a longer sweep
    assert stride_amplitude_for_speed(0.2, 4.0, 0.75) > stride_amplitude_for_speed(0.2, 4.0, 0.5)
    with pytest.raises(ParameterError, match="duty"):
        stride_amplitude_for_speed(0.2, 4.0, 1.0)


def test_setpoints_reproduce_the_foot_targets():
    """IK setpoints through the forward kinematics give back the foot trajectory, legs phase-shifted."""
    g = gait_from_preset("walk_demo")
    geom = RobotParams().leg
    t = np.linspace(0, 2 * g.period, 401)
    sp = joint_setpoints(g, geom, t)
    feet = forward_kinematics(geom, sp["q"].reshape(-1, 4, 2))
    np.testing.assert_allclose(feet, sp["feet"], atol=1e-9)
    # walk phasing: LF leads LH by a quarter cycle (LH = LF delayed by -T/4 -> LF(t) = LH(t - T/4))
    lf = g.foot_positions(t)[:, 0]
    lh_shift = g.foot_positions(t - g.period / 4)[:, 2]
    np.testing.assert_allclose(lf, lh_shift, atol=1e-12)
    # rates are the time derivative of the angles
    np.testing.assert_allclose(sp["qd"][1:-1], (sp["q"][2:] - sp["q"][:-2]) / (t[2] - t[0]), atol=1e-9)


def test_setpoints_standing_phase_and_ramp():
    g = gait_from_preset("walk_demo")
    t = np.arange(0, 3.0, 1e-3)
    sp = joint_setpoints(g, RobotParams().leg, t, settle_time=0.5, ramp_time=g.period)
    stand = t < 0.5
    assert np.ptp(sp["q"][stand], axis=0).max() == 0.0
    assert np.all(sp["qd"][stand] == 0.0)
    # amplitude grows through the ramp: the first ramp cycle sweeps less than a full cycle later
    first = (t >= 0.5) & (t < 0.5 + g.period)
    later = t >= 0.5 + g.period
    assert np.ptp(sp["feet"][first][:, 0, 0]) < np.ptp(sp["feet"][later][:, 0, 0])


def test_result_to_pandas_and_summary(walking_run):
    r = walking_run
    df = r.to_pandas()
    for c in ("x", "vx", "LF_q1", "LF_q2_rate", "RH_q2_torque", "LH_penetration", "RF_normal", "LF_stick", "LF_closure", "speed"):
        assert c in df.columns
    assert df.attrs["units"]["LF_q1_torque"] == "N m"
    assert df.index.name == "time_s"
    s = r.summary()
    # walking speed = trunk displacement over the analysed whole cycles
    w = r.walking_window()
    assert s["walking_speed_m_s"] == pytest.approx((r["x"][w][-1] - r["x"][w][0]) / (r.t[w][-1] - r.t[w][0]))
    assert s["walking_speed_m_s"] > 0.01  # it walks forwards on soft clay
    assert 0 < s["duty_factor"] < 1


def test_envelope_consistent_with_time_series(walking_run, tmp_path):
    r = walking_run
    env = requirement_envelope(r)
    w = r.walking_window()
    tau = r.joint_array("torque")[w]
    om = r.joint_array("rate")[w]
    for c, name in enumerate(JOINT_NAMES):
        j = env.joints[name]
        assert j["peak_torque_N_m"] == pytest.approx(np.max(np.abs(tau[:, c])))
        assert j["rms_torque_N_m"] == pytest.approx(np.sqrt(np.mean(tau[:, c] ** 2)))
        assert j["rms_torque_N_m"] <= j["peak_torque_N_m"]
        assert j["peak_speed_rad_s"] == pytest.approx(np.max(np.abs(om[:, c])))
    d = env.design()
    assert d["torque_N_m"] == max(j["peak_torque_N_m"] for j in env.joints.values())
    assert d["speed_rpm"] == pytest.approx(d["speed_rad_s"] * 60 / (2 * math.pi))
    p = env.to_json(tmp_path / "req.json")
    doc = json.loads(p.read_text())
    assert doc["schema"] == "aquarom.quadruped.requirements/1"
    assert set(doc["joints"]) == set(JOINT_NAMES)
    assert doc["design"]["torque_N_m"] == pytest.approx(d["torque_N_m"])
    fig = env.figure()
    assert fig.axes
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_unreachable_gait_is_a_failed_result():
    g = QuadrupedGait(TRAJECTORY_PRESETS["table3"], "walk", "table3")  # about O: outside the workspace
    r = simulate(g, "firm_mud", duration=1.0)
    assert r.status == "failed" and "workspace" in r.message
    with pytest.raises(Exception, match="workspace"):
        r.raise_for_status()


def test_explicit_step_too_large_is_refused(still_gait):
    r = simulate(still_gait, "firm_mud", duration=0.1, options=SimOptions(dt=1e-3, contact="explicit"))
    assert r.status == "failed"
    assert "soil damper stability limit" in r.message and "implicit" in r.message


def test_falling_over_is_detected(walk_gait):
    """A narrow stance tips over on the paper's rigid-like firm mud: the run fails and says so."""
    from aquarom.quadruped.multibody import stride_amplitude_for_speed as amp

    g = walk_gait.with_amplitude(amp_x=-amp(0.2, 4.0))
    r = simulate(g, "firm_mud", duration=6.0, robot=RobotParams(hip_y=0.12, trunk_width=0.2))
    assert r.status == "failed" and "fell over" in r.message


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(duration=-1.0), "duration"),
        (dict(duration=1.0, ramp_time=-1.0), "ramp_time"),
    ],
)
def test_bad_arguments(still_gait, kw, match):
    with pytest.raises(ParameterError, match=match):
        simulate(still_gait, "firm_mud", **kw)


def test_bad_parameters():
    with pytest.raises(ParameterError, match="total_mass"):
        RobotParams(total_mass=0.5)
    with pytest.raises(ParameterError, match="log_dt"):
        SimOptions(dt=1e-3, log_dt=1e-4)
    with pytest.raises(ParameterError, match="contact"):
        SimOptions(contact="magic")
    with pytest.raises(ParameterError, match="gait"):
        QuadrupedGait(TRAJECTORY_PRESETS["walk_demo"], "gallop")
