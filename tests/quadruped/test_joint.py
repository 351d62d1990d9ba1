"""PID joint position loop: closed forms for a linear plant, fast vs slow path, dead band, saturation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from aquarom.errors import AquaromDeprecationWarning, ParameterError
from aquarom.integrate import FixedStep
from aquarom.quadruped.joint import (
    PAPER_DRIVE,
    PID_PRESETS,
    TABLE6_SETPOINTS,
    JointDriveParams,
    JointLoop,
    JointSetpoint,
    LinearPWMMap,
    PIDGains,
    simulate_joint,
    simulate_joint_reference,
    tracking_mse,
    tune_pid,
)
from aquarom.quadruped.pwm import PAPER_PWM_MAP, table_pwm_map
from aquarom.results import Reason

SLOPE = 2.0  # rad/s of motor speed per us
LIN = LinearPWMMap(SLOPE)


def _step(amplitude):
    return lambda t: (np.full_like(t, amplitude), np.zeros_like(t))


def test_pi_on_integrator_matches_continuous_closed_form():
    # theta' = SLOPE u, u = kp e + ki int e: closed loop (a s + b)/(s^2 + a s + b), a = SLOPE kp, b = SLOPE ki;
    # critically damped a = 2 w, b = w^2: step response 1 - e^{-wt} + w t e^{-wt}
    w = 5.0
    gains = PIDGains(kp=2 * w / SLOPE, ki=w * w / SLOPE, kd=0.0, derivative_filter=0.0)
    drive = JointDriveParams(gear_ratio=1.0, time_constant=0.0, sample_time=1e-4, feedforward="off")
    t = np.arange(20001) * drive.sample_time
    ref = lambda tt: (np.where(tt > 0, 1.0, 0.0), np.zeros_like(tt))  # noqa: E731
    r = simulate_joint(drive, ref, gains=gains, duration=t[-1], command_map=LIN, plant_map=LIN)
    assert np.array_equal(r.t, t)
    th = r["theta"]
    exact = 1 - np.exp(-w * t) + w * t * np.exp(-w * t)
    assert np.max(np.abs(th - exact)) < 5 * w * drive.sample_time


def test_discrete_loop_matches_transfer_function():
    T, kp, ki, kd, tf = 0.01, 0.8, 2.0, 0.05, 0.02
    gains = PIDGains(kp=kp, ki=ki, kd=kd, derivative_filter=tf)
    drive = JointDriveParams(gear_ratio=1.0, time_constant=0.0, sample_time=T, feedforward="off")
    t = np.arange(600) * T
    # independent z-domain model: P = SLOPE T / (z - 1);
    # C = kp + ki T z/(z-1) + kd (1 - z^-1) / (tf + T - tf z^-1)
    z = np.poly1d([1, 0])
    num_p, den_p = np.poly1d([SLOPE * T]), np.poly1d([1, -1])
    # C over the common denominator (z - 1)((tf + T) z - tf)
    dC = np.poly1d([1, -1]) * np.poly1d([tf + T, -tf])
    nC = kp * dC + ki * T * z * np.poly1d([tf + T, -tf]) + kd * np.poly1d([1, -1]) ** 2
    num = nC * num_p
    den = dC * den_p + num
    # a step from rest: r = 0 at t = 0, 1 afterwards
    ref = lambda tt: (np.where(tt > 0, 1.0, 0.0), np.zeros_like(tt))  # noqa: E731
    r2 = simulate_joint(drive, ref, gains=gains, duration=t[-1], command_map=LIN, plant_map=LIN)
    u = np.where(t > 0, 1.0, 0.0)
    _, y2 = signal.dlsim((num.coeffs, den.coeffs, T), u)
    assert np.allclose(r2["theta"], y2[:, 0], atol=1e-9)


@pytest.mark.parametrize("backlash,counts", [(0.0, 0), (0.01, 4096)])
def test_compiled_loop_matches_plain_python(backlash, counts):
    sp = TABLE6_SETPOINTS["q1"]
    drive = PAPER_DRIVE.replace(backlash=backlash, encoder_counts=counts)
    duration = 1500 * drive.sample_time
    r = simulate_joint(drive, sp, gains="paper-q1", duration=duration)
    ref = simulate_joint(drive, sp, gains="paper-q1", duration=duration, backend="reference")
    assert r.ok and ref.ok and r.t.size == 1501
    assert (r.info["backend"], ref.info["backend"]) == ("compiled", "reference")
    np.testing.assert_array_equal(r.t, ref.t)
    assert r.state_names == ref.state_names and set(r.outputs) == set(ref.outputs)
    # the compiled loop interpolates a 0.25 us table of the plant map; the reference evaluates it exactly
    assert np.max(np.abs(r["theta"] - ref["theta"])) < 1e-6 * np.max(np.abs(ref["theta"])) + 1e-9
    assert np.max(np.abs(r["q"] - ref["q"])) < 1e-8
    for name in ("omega", "pwm", "q_meas", "error"):
        scale = np.max(np.abs(ref[name])) + 1e-12
        assert np.max(np.abs(r[name] - ref[name])) < 1e-5 * scale, name
    np.testing.assert_array_equal(r["q_ref"], ref["q_ref"])
    np.testing.assert_array_equal(r["pwm_ff"], ref["pwm_ff"])


def test_backlash_bounds_joint_to_motor_offset():
    drive = PAPER_DRIVE.replace(backlash=0.02)
    r = simulate_joint(drive, TABLE6_SETPOINTS["q2"], gains=PID_PRESETS["paper-q2"], cycles=1.0)
    gap = r["q"] - r["theta"] / drive.gear_ratio
    assert np.max(np.abs(gap)) <= 0.01 + 1e-12
    assert np.max(np.abs(gap)) > 0.009  # the play is taken up at reversals


def test_dead_band_leaves_a_bounded_steady_error():
    kp = 20.0  # us/rad of motor angle
    drive = PAPER_DRIVE.replace(gear_ratio=1.0, feedforward="off", time_constant=0.01)
    ref = lambda tt: (np.where(tt > 0, 3.0, 0.0), np.zeros_like(tt))  # noqa: E731
    r = simulate_joint(drive, ref, gains=PIDGains(kp=kp, ki=0.0, kd=0.0), duration=30.0, plant_map=table_pwm_map())
    assert r.ok and r.t.size == 3001
    e_end = abs(r["error"][-1])
    assert 0 < e_end <= drive.motor.dead_band_us / kp + 1e-9  # stuck inside the dead band
    assert abs(r["omega"][-1]) < 1e-6


def test_pwm_saturates_inside_the_esc_window():
    drive = PAPER_DRIVE.replace(gear_ratio=1.0, feedforward="off")
    ref = lambda tt: (np.where(tt > 0, 50.0, 0.0), np.zeros_like(tt))  # noqa: E731
    r = simulate_joint(
        drive, ref, gains=PIDGains(kp=1e4, ki=1e3, kd=0.0), duration=3.99, plant_map=table_pwm_map(extrapolate=True)
    )
    assert r.ok and r.t.size == 400
    assert r["pwm"].max() == pytest.approx(1900.0) and r["pwm"].min() >= 1100.0


def test_eq9_command_map_ignores_the_dead_band():
    sp = TABLE6_SETPOINTS["q2"]
    r9 = simulate_joint(PAPER_DRIVE, sp, gains="paper-q2", cycles=2, command_map=PAPER_PWM_MAP)
    rt = simulate_joint(PAPER_DRIVE, sp, gains="paper-q2", cycles=2, command_map=table_pwm_map())
    assert tracking_mse(rt) < 0.1 * tracking_mse(r9)
    assert tracking_mse(r9, unit="deg") == pytest.approx(tracking_mse(r9) / (math.pi / 180) ** 2)


def test_tuning_does_not_worsen_tracking():
    sp = TABLE6_SETPOINTS["q1"]
    res = tune_pid(PAPER_DRIVE, sp, initial=PID_PRESETS["paper-q1"], cycles=0.5, max_evaluations=40)
    assert res.mse <= res.initial_mse
    assert res.evaluations >= 10 and len(res.history) == res.evaluations


def test_bad_input():
    too_fast = JointSetpoint(amplitude=2.0, frequency=2.0)  # 216 x 4 rad/s = 825 rad/s at the motor
    with pytest.raises(ParameterError, match="beyond the motor's rated 1120 rpm"):
        simulate_joint(PAPER_DRIVE, too_fast, cycles=2)
    with pytest.raises(ParameterError, match="1950 us is outside the ESC's range"):
        PAPER_PWM_MAP.speed(1950.0)
    with pytest.raises(ParameterError, match="give one run length"):
        simulate_joint(PAPER_DRIVE, "q1", cycles=1, duration=2.0)
    with pytest.raises(ParameterError, match="give the run length"):
        simulate_joint(PAPER_DRIVE, "q1")
    with pytest.raises(ParameterError, match="cycles needs a JointSetpoint"):
        simulate_joint(PAPER_DRIVE, _step(0.1), cycles=1)
    with pytest.raises(ParameterError, match="duration = -1"):
        simulate_joint(PAPER_DRIVE, "q1", duration=-1.0)
    with pytest.raises(ParameterError, match="backend"):
        simulate_joint(PAPER_DRIVE, "q1", cycles=1, backend="fast")
    with pytest.raises(ParameterError, match="solver"):
        simulate_joint(PAPER_DRIVE, "q1", cycles=1, solver=FixedStep())
    with pytest.raises(ParameterError, match="unknown joint setpoint preset 'q3'"):
        simulate_joint(PAPER_DRIVE, "q3", cycles=1)
    with pytest.raises(ParameterError, match="max_abs"):
        JointLoop(max_abs=0.0)
    with pytest.raises(ParameterError, match="kp"):
        PIDGains(kp=-1.0)


def _jump(amplitude):
    return lambda t: (np.where(t > 0, amplitude, 0.0), np.zeros_like(t))


def _failed_step(backend):
    # a 0.5 rad joint step through the paper's drive: the PID asks for more than the table's 1580 us
    return simulate_joint(PAPER_DRIVE, _jump(0.5), duration=1.0, backend=backend)


@pytest.mark.parametrize("backend", ["compiled", "reference"])
def test_pwm_beyond_the_motor_table_fails_with_motor_limit(backend):
    ref_pulse = _jump(0.5)
    r = simulate_joint(PAPER_DRIVE, ref_pulse, duration=1.0, backend=backend)
    assert not r.ok and r.reason is Reason.MOTOR_LIMIT
    assert "left the plant map's range 1420-1580 us" in r.message and Reason.MOTOR_LIMIT.hint in r.message
    # what was computed up to the offending command is kept: the last sample is the first beyond the table
    assert r.t.size >= 2 and r["pwm"][-1] > 1580.0 and np.all(r["pwm"][:-1] <= 1580.0 + 1e-9)
    with pytest.raises(Exception, match="motor_limit"):
        r.raise_for_status()
    # with a table map that continues to the ESC's limits the same run succeeds
    ok = simulate_joint(
        PAPER_DRIVE, ref_pulse, duration=1.0, backend=backend, plant_map=table_pwm_map(extrapolate=True)
    )
    assert ok.ok and ok["pwm"].max() > 1580.0


def test_failure_is_the_same_on_both_backends():
    a, b = _failed_step("compiled"), _failed_step("reference")
    assert a.reason is b.reason is Reason.MOTOR_LIMIT
    np.testing.assert_array_equal(a.t, b.t)
    assert a.message == b.message


def test_unstable_loop_blows_up_with_a_reason():
    # a linear plant without saturation and a destabilising derivative gain: the angle grows without bound
    drive = JointDriveParams(gear_ratio=1.0, time_constant=0.0, sample_time=0.01, feedforward="off")
    gains = PIDGains(kp=0.0, ki=0.0, kd=5.0, derivative_filter=0.0)
    for backend in ("compiled", "reference"):
        r = simulate_joint(
            drive,
            _jump(1.0),
            gains=gains,
            duration=5.0,
            solver=JointLoop(max_abs=1e3),
            command_map=LIN,
            plant_map=LIN,
            backend=backend,
        )
        assert not r.ok and r.reason is Reason.BLOW_UP, backend
        assert "max_abs = 1000 rad" in r.message and np.all(np.abs(r["theta"]) <= 1e3)
        # an overflowing plant (1e308 rad/s per us) turns the angle into inf: a non-finite state
        huge = LinearPWMMap(1e308)
        with np.errstate(over="ignore", invalid="ignore"):
            nan = simulate_joint(
                drive,
                _jump(1.0),
                gains=PIDGains(kp=10.0, ki=0.0, kd=0.0),
                duration=1.0,
                command_map=huge,
                plant_map=huge,
                backend=backend,
            )
        assert not nan.ok and nan.reason is Reason.NON_FINITE, backend
        assert np.all(np.isfinite(nan.states)) and 1 <= nan.t.size <= 3


def test_result_records_the_contract():
    r = simulate_joint("paper", "q1", cycles=0.2, solver="zoh")
    assert r.info["model"] == "quadruped.joint" and r.info["backend"] == "compiled"
    assert r.info["solver"] == {"name": "zoh", **JointLoop().to_dict(), "step_s": PAPER_DRIVE.sample_time}
    assert r.params == PAPER_DRIVE and r.info["gains"] == PID_PRESETS["paper-q1"].to_dict()
    assert r.t[-1] == pytest.approx(round(0.2 * TABLE6_SETPOINTS["q1"].period / 0.01) * 0.01)
    # presets by either spelling
    assert PID_PRESETS["paper_q2"] == PID_PRESETS["paper-q2"]


def test_old_order_and_keywords_still_work_and_warn():
    sp = TABLE6_SETPOINTS["q1"]
    new = simulate_joint(PAPER_DRIVE, sp, gains="paper-q2", cycles=2)
    with pytest.warns(AquaromDeprecationWarning, match=r"simulate_joint\(setpoint, gains, drive"):
        old = simulate_joint(sp, PID_PRESETS["paper-q2"], PAPER_DRIVE)  # the old default: 2 cycles
    np.testing.assert_array_equal(old.states, new.states)
    t = np.arange(101) * PAPER_DRIVE.sample_time
    with pytest.warns(AquaromDeprecationWarning) as rec:
        old_t = simulate_joint(sp, t=t)
    assert any("t=..." in str(w.message) for w in rec) and all(w.filename == __file__ for w in rec)
    np.testing.assert_array_equal(old_t.t, t)
    with pytest.warns(AquaromDeprecationWarning) as rec:
        old_ref = simulate_joint(sp, t=t, compiled=False)
    assert any("compiled=" in str(w.message) for w in rec)
    assert old_ref.info["backend"] == "reference"
    with pytest.warns(AquaromDeprecationWarning, match="simulate_joint_reference"):
        d = simulate_joint_reference(sp, PID_PRESETS["paper-q1"], PAPER_DRIVE, t=t)
    assert isinstance(d, dict) and set(d) == {"t", "theta", "omega", "q", "pwm", "q_ref"}
    ref = simulate_joint(PAPER_DRIVE, sp, duration=1.0, backend="reference")
    np.testing.assert_array_equal(d["theta"], ref["theta"])
    with pytest.warns(AquaromDeprecationWarning, match="tune_pid"):
        res = tune_pid(sp, PAPER_DRIVE, cycles=0.1, max_evaluations=5)
    assert res.evaluations >= 1
    with pytest.raises(ParameterError, match="uniform"):
        with pytest.warns(AquaromDeprecationWarning):
            simulate_joint(TABLE6_SETPOINTS["q1"], t=np.array([0.0, 0.01, 0.03]))


def test_loop_kernel_reads_its_parameters_by_name():
    from aquarom.quadruped.joint import LoopParams, _loop_compiled

    kern = _loop_compiled()
    assert kern.targetoptions["fastmath"] is False
    simulate_joint(PAPER_DRIVE, "q2", cycles=0.05)
    # the parameters reach the kernel as one NamedTuple of floats (a field of another type would compile another one)
    assert kern.signatures and all(
        f"LoopParams(float64 x {len(LoopParams._fields)})" in str(sig) for sig in kern.signatures
    )
