"""Gait setpoints, results, envelope, failures."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from aquarom.errors import AquaromDeprecationWarning, ParameterError
from aquarom.quadruped.fivebar import forward_kinematics
from aquarom.quadruped.gait import TRAJECTORY_PRESETS
from aquarom.quadruped.multibody import (
    JOINT_NAMES,
    QuadrupedGait,
    RobotParams,
    RunTooShortError,
    StepOptions,
    gait_from_preset,
    joint_setpoints,
    requirement_envelope,
    simulate,
    stride_amplitude_for_speed,
)
from aquarom.results import Reason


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
    for c in (
        "x",
        "vx",
        "LF_q1",
        "LF_q2_rate",
        "RH_q2_torque",
        "LH_penetration",
        "RF_normal",
        "LF_stick",
        "LF_closure",
        "speed",
    ):
        assert c in df.columns
    assert df.attrs["units"]["LF_q1_torque"] == "N m"
    for name in r.names:
        assert r.unit(name), name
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
        assert j["peak_torque_n_m"] == pytest.approx(np.max(np.abs(tau[:, c])))
        assert j["rms_torque_n_m"] == pytest.approx(np.sqrt(np.mean(tau[:, c] ** 2)))
        assert j["rms_torque_n_m"] <= j["peak_torque_n_m"]
        assert j["peak_speed_rad_s"] == pytest.approx(np.max(np.abs(om[:, c])))
    d = env.design()
    assert d["torque_n_m"] == max(j["peak_torque_n_m"] for j in env.joints.values())
    assert d["speed_rpm"] == pytest.approx(d["speed_rad_s"] * 60 / (2 * math.pi))
    p = env.to_json(tmp_path / "req.json")
    doc = json.loads(p.read_text())
    assert doc["schema"] == "aquarom.quadruped.requirements/1"
    assert set(doc["joints"]) == set(JOINT_NAMES)
    assert doc["design"]["torque_n_m"] == pytest.approx(d["torque_n_m"])
    assert set(doc["joints"]["LF_q2"]) == {
        "peak_torque_n_m",
        "rms_torque_n_m",
        "peak_speed_rad_s",
        "rms_speed_rad_s",
        "peak_power_w",
    }
    # the old spellings stay in the file's design block for one release (readers of either spelling)
    for old, new in (("torque_N_m", "torque_n_m"), ("rms_torque_N_m", "rms_torque_n_m"), ("power_W", "power_w")):
        assert doc["design"][old] == doc["design"][new]
    fig = env.figure()
    assert fig.axes and type(fig).__name__ == "Figure"


def test_unreachable_gait_is_a_failed_result():
    g = QuadrupedGait(TRAJECTORY_PRESETS["table3"], "walk", "table3")  # about O: outside the workspace
    r = simulate("paper", g, soil="firm_mud", duration=1.0)
    assert r.status == "failed" and "workspace" in r.message
    assert r.reason is Reason.LEFT_WORKSPACE and Reason.LEFT_WORKSPACE.hint in r.message
    with pytest.raises(Exception, match="workspace"):
        r.raise_for_status()


def test_explicit_step_too_large_is_refused(still_gait):
    r = simulate("paper", still_gait, soil="firm_mud", duration=0.1, solver=StepOptions(dt=1e-3, contact="explicit"))
    assert r.status == "failed"
    assert "soil damper stability limit" in r.message and "implicit" in r.message
    assert r.reason is Reason.STEP_TOO_LARGE and Reason.STEP_TOO_LARGE.hint in r.message
    assert r.t.size == 0  # refused before stepping


def test_falling_over_is_detected(walk_gait):
    """A narrow stance tips over on the paper's rigid-like firm mud: the run fails and says so."""
    from aquarom.quadruped.multibody import stride_amplitude_for_speed as amp

    g = walk_gait.with_amplitude(amp_x=-amp(0.2, 4.0))
    r = simulate(RobotParams(hip_y=0.12, trunk_width=0.2), g, soil="firm_mud", duration=6.0)
    assert r.status == "failed" and "fell over" in r.message
    assert r.reason is Reason.FELL_OVER and Reason.FELL_OVER.hint in r.message
    assert r.t.size > 10 and np.max(np.abs(r["qx"])) > 0.3  # what was computed is kept: the trunk did tip


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(duration=-1.0), "duration"),
        (dict(duration=1.0, ramp_time=-1.0), "ramp_time"),
    ],
)
def test_bad_arguments(still_gait, kw, match):
    with pytest.raises(ParameterError, match=match):
        simulate("paper", still_gait, soil="firm_mud", **kw)


def test_bad_parameters():
    with pytest.raises(ParameterError, match="total_mass"):
        RobotParams(total_mass=0.5)
    with pytest.raises(ParameterError, match="log_dt"):
        StepOptions(dt=1e-3, log_dt=1e-4)
    with pytest.raises(ParameterError, match="contact"):
        StepOptions(contact="magic")
    with pytest.raises(ParameterError, match="gait"):
        QuadrupedGait(TRAJECTORY_PRESETS["walk_demo"], "gallop")


def test_blow_up_is_a_failed_result(still_gait):
    """The paper's damper explicitly at 1e4 x its stability step (the refusal overridden): the run blows up, and says so."""
    with pytest.warns(Warning, match="stability limit"):
        r = simulate(
            "paper",
            still_gait,
            soil="firm_mud",
            duration=0.1,
            solver=StepOptions(dt=1e-4, contact="explicit", log_dt=1e-4, settle_time=0.0, check_step=False),
        )
    assert r.status == "failed" and r.reason is Reason.BLOW_UP
    assert "blew up" in r.message and Reason.BLOW_UP.hint in r.message
    with pytest.raises(Exception, match="blow_up"):
        r.raise_for_status()


def test_closure_drift_is_detected(walking_run, walk_gait):
    """A loop closure that drifts beyond StepOptions.max_closure_error ends the run as constraint_violated."""
    err = walking_run.max_closure_error()
    assert 0 < err < 1e-4  # the default run: far inside the default tolerance (1 mm)
    r = simulate(
        "paper",
        walk_gait,
        soil="soft_clay",
        duration=2.0,
        solver=StepOptions(dt=1e-3, log_dt=0.005, max_closure_error=err / 10),
    )
    assert r.status == "failed" and r.reason is Reason.CONSTRAINT_VIOLATED
    assert "loop closure of leg" in r.message and Reason.CONSTRAINT_VIOLATED.hint in r.message
    assert r.foot_array("closure").max() > err / 10  # it stopped at the first sample over the tolerance
    assert np.all(r.foot_array("closure")[:-1] <= err / 10)


def test_too_short_for_a_gait_cycle(walk_gait):
    """Whole-cycle quantities of a run without a whole cycle after the ramp: too_short (a ParameterError);
    cycles= asks for whole cycles instead."""
    T = walk_gait.period
    short = simulate("paper", walk_gait, soil="soft_clay", duration=1.5 * T, solver=StepOptions(log_dt=0.01))
    assert short.ok  # the run itself is fine
    with pytest.raises(RunTooShortError, match="no whole gait cycle") as exc:
        short.walking_speed()
    assert exc.value.reason is Reason.TOO_SHORT and Reason.TOO_SHORT.hint in str(exc.value)
    assert isinstance(exc.value, ParameterError)
    assert "walking_speed_m_s" not in short.summary()
    r = simulate("paper", walk_gait, soil="soft_clay", cycles=1, solver=StepOptions(log_dt=0.01))
    assert r.info["duration"] == pytest.approx(2 * T + 0.01)
    w = r.walking_window()
    assert r.t[w][-1] - r.t[w][0] == pytest.approx(T, abs=0.011)
    assert r.envelope().cycles == 1


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(duration=1.0, cycles=2), "one run length"),
        (dict(cycles=1.5), "cycles"),
        (dict(duration=1.0, backend="fast"), "backend"),
        (dict(duration=1.0, solver="dopri5"), "solver"),
        (dict(duration=1.0, solver=object()), "solver"),
        (dict(duration=1.0, soil="lava"), "unknown soil"),
        (dict(), "run length"),
    ],
)
def test_bad_call_arguments(still_gait, kw, match):
    with pytest.raises(ParameterError, match=match):
        simulate("paper", still_gait, **kw)
    with pytest.raises(ParameterError, match="robot preset"):
        simulate("gigantic", still_gait, duration=1.0)
    with pytest.raises(ParameterError, match="gait"):
        simulate("paper", None, duration=1.0)


def test_solver_shorthands_and_info(still_gait):
    r = simulate("paper", still_gait, soil="soft-clay", duration=0.02, solver="implicit")
    assert r.ok and r.info["solver"] == StepOptions().describe_solver() and r.info["solver"]["name"] == "euler+implicit"
    assert r.info["model"] == "quadruped.multibody" and r.info["backend"] == "compiled"
    r = simulate("paper", still_gait, soil="firm-mud", duration=0.02, solver="explicit")
    assert r.reason is Reason.STEP_TOO_LARGE


def test_old_call_shape_still_works_and_warns(still_gait):
    """simulate(gait, soil, robot=..., options=...) and SimOptions: the pre-0.2 spellings, for one release."""
    opts = StepOptions(dt=1e-3, log_dt=0.01, settle_time=0.05)
    new = simulate(RobotParams(hip_y=0.26), still_gait, soil="soft_clay", duration=0.05, solver=opts)
    with pytest.warns(AquaromDeprecationWarning) as rec:
        old = simulate(still_gait, "soft_clay", duration=0.05, robot=RobotParams(hip_y=0.26), options=opts)
    said = " | ".join(str(w.message) for w in rec)
    assert "simulate(params, gait" in said and "simulate(robot, gait" in said and "solver=" in said
    assert all(w.filename == __file__ for w in rec)  # the warning points at the caller
    np.testing.assert_array_equal(old.states, new.states)
    assert old.params == new.params
    with pytest.warns(AquaromDeprecationWarning, match="solver="):
        simulate("paper", still_gait, soil="soft_clay", duration=0.05, options=opts)
    with pytest.warns(AquaromDeprecationWarning, match="StepOptions"):
        from aquarom.quadruped.multibody import SimOptions
    assert SimOptions is StepOptions
    with pytest.raises(ParameterError, match="twice"), pytest.warns(AquaromDeprecationWarning):
        simulate("paper", still_gait, duration=0.05, solver=opts, options=opts)


def test_old_result_keys_still_read(walking_run):
    s = walking_run.summary()
    assert "peak_joint_torque_n_m" in s and "peak_joint_torque_N_m" not in s
    with pytest.warns(AquaromDeprecationWarning, match="peak_joint_torque_n_m"):
        assert s["peak_joint_torque_N_m"] == s["peak_joint_torque_n_m"]
    d = walking_run.envelope().design()
    with pytest.warns(AquaromDeprecationWarning, match="torque_n_m"):
        assert d["torque_N_m"] == d["torque_n_m"]
    with pytest.raises(KeyError):
        d["torque_Nm"]
