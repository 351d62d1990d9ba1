"""The model-based AQUA attitude controllers (aquarom.aqua.control): linearisation, LQR, PID, metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.aqua.control import (
    LQRController,
    PIDController,
    command_limit,
    disturbance_metrics,
    linearize,
    simulate_closed_loop,
    step_metrics,
)
from aquarom.aqua.model import AxisState, step
from aquarom.aqua.params import preset
from aquarom.errors import ParameterError

AXES = ("pitch", "roll", "yaw")


def _riccati_by_iteration(A, B, Q, R, tol=1e-13, max_iter=200_000):
    """The discrete Riccati recursion P <- Q + A'PA - A'PB (R + B'PB)^-1 B'PA, iterated to convergence."""
    P = Q.copy()
    for _ in range(max_iter):
        G = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        Pn = Q + A.T @ P @ A - A.T @ P @ B @ G
        if np.max(np.abs(Pn - P)) <= tol * np.max(np.abs(Pn)):
            return Pn
        P = Pn
    raise AssertionError("Riccati recursion did not converge")


@pytest.mark.parametrize("axis", AXES)
def test_lqr_gain_equals_the_iterated_riccati_solution(axis):
    c = LQRController(preset(axis), dt=0.01)
    P = _riccati_by_iteration(c.A, c.B, c.Q, c.R)
    K = np.linalg.solve(c.R + c.B.T @ P @ c.B, c.B.T @ P @ c.A)
    np.testing.assert_allclose(c.K, K, rtol=1e-6)
    # the ARE residual of the controller's own P, and a stable closed loop
    A, B, Q, R, Pc = c.A, c.B, c.Q, c.R, c.P
    res = A.T @ Pc @ A - Pc - A.T @ Pc @ B @ np.linalg.solve(R + B.T @ Pc @ B, B.T @ Pc @ A) + Q
    assert np.max(np.abs(res)) <= 1e-8 * np.max(np.abs(Pc))
    assert np.max(np.abs(np.linalg.eigvals(A - B @ c.K))) < 1.0


@pytest.mark.parametrize("axis", AXES)
def test_linearisation_predicts_a_small_step_of_the_nonlinear_model(axis):
    m = preset(axis).replace(flipper=preset(axis).flipper.replace(m_off=0.0))
    lin = linearize(m)

    def error(eps):
        x0 = eps * np.array([0.2, 0.01, 0.003])  # y [%], phi [rad], v [rad/s]: small
        u = eps * 0.3
        s0 = AxisState(filter_pct=x0[0], surface=x0[0] / 100 * m.surface_angle_max, angle=x0[1], rate=x0[2])
        new, _ = step(s0, u, m)
        got = np.array([new.filter_pct, new.angle, new.rate])
        pred = lin.A @ x0 + lin.B[:, 0] * u
        return np.max(np.abs(got - pred) / np.abs(got))

    # the neglected terms (K2 theta_dot|theta_dot|, the RK4 vs exact body) are small and of second order
    assert error(1.0) < 1e-4
    assert error(0.1) < 0.2 * error(1.0) or error(0.1) < 1e-11
    # a controller period of k model periods is k single periods
    lin10 = linearize(m, dt=10 * m.filter.period)
    A1, B1 = lin.A, lin.B
    A, B = np.eye(3), np.zeros((3, 1))
    for _ in range(10):
        A, B = A1 @ A, A1 @ B + B1
    np.testing.assert_allclose(lin10.A, A, rtol=1e-12)
    np.testing.assert_allclose(lin10.B, B, rtol=1e-12)


def test_command_limit_is_where_the_torque_limit_caps_the_steady_moment():
    m = preset("yaw")
    f = m.flipper
    lim = command_limit(m)
    assert lim == pytest.approx(100 * f.t_sat / (f.k1 * m.surface_angle_max))
    assert 70 < lim < 80  # the paper's yaw saturation past about 75 %
    assert command_limit(m.replace(flipper=f.replace(t_sat=math.inf))) == 100.0


def _independent_metrics(angle, command, t, r, band):
    """Step metrics measured again, written differently (loops, no shared helper)."""
    s = angle / r
    t10 = next(t[i] for i in range(len(s)) if s[i] >= 0.1)
    t90 = next(t[i] for i in range(len(s)) if s[i] >= 0.9)
    settle = 0.0
    for i in range(len(s) - 1, -1, -1):
        if abs(s[i] - 1.0) > band:
            settle = t[i + 1]
            break
    return t90 - t10, max(0.0, 100.0 * (max(s) - 1.0)), settle, float(max(abs(c) for c in command))


@pytest.mark.parametrize("axis", AXES)
@pytest.mark.parametrize("kind", ["pid", "lqr"])
def test_closed_loop_meets_the_step_metrics_it_reports(axis, kind):
    """Re-simulate the loop on the compiled environment kernel and measure the metrics independently."""
    gym = pytest.importorskip("gymnasium")  # noqa: F841 - the environment is the independent plant
    from aquarom.envs.aqua import AquaAttitudeEnv

    m = preset(axis)
    dt = 0.01
    ctrl = PIDController(m, dt=dt) if kind == "pid" else LQRController(m, dt=dt)
    r = 0.3
    rep = step_metrics(ctrl, m, reference=r, duration=8.0, dt=dt)
    env = AquaAttitudeEnv(model=m, reference=r, frame_skip=10, max_episode_steps=800)
    obs, _ = env.reset(seed=0)
    ctrl.reset()
    angle, cmd = [], []
    for _ in range(800):
        angle.append(obs[0])
        a = ctrl.act(obs)
        cmd.append(a[0])
        obs, *_ = env.step(a)
    t = np.arange(800) * dt
    rise, over, settle, peak = _independent_metrics(np.array(angle), cmd, t, r, rep.band)
    assert rise == pytest.approx(rep.rise_time, abs=dt + 1e-9)
    assert over == pytest.approx(rep.overshoot, abs=1e-6)
    assert settle == pytest.approx(rep.settling_time, abs=dt + 1e-9)
    assert peak == pytest.approx(rep.peak_command, abs=1e-9)
    # and the loop does what a baseline must: settles within the run, small steady error, bounded command
    assert math.isfinite(rep.settling_time) and rep.settling_time < 8.0
    assert abs(rep.steady_state_error) < 0.02 * r
    assert rep.peak_command <= command_limit(m) + 1e-12


@pytest.mark.parametrize("kind", ["pid", "lqr"])
def test_integral_action_rejects_a_moment_step(kind):
    m = preset("pitch")
    ctrl = PIDController(m, dt=0.01) if kind == "pid" else LQRController(m, dt=0.01)
    d = 0.3 * m.flipper.t_sat
    dm = disturbance_metrics(ctrl, m, disturbance=d, duration=10.0, disturbance_time=1.0, dt=0.01)
    assert dm.peak_deviation > dm.tolerance  # the disturbance did push the axis off
    assert math.isfinite(dm.recovery_time)
    assert abs(dm.steady_state_error) < dm.tolerance / 5


def test_anti_windup_limits_overshoot_on_a_saturated_step():
    """A big yaw step saturates the command; back-calculation keeps the overshoot below an unclamped integrator's."""
    m = preset("yaw")
    pid = PIDController(m, dt=0.01)
    run = simulate_closed_loop(pid, m, reference=1.0, duration=12.0, dt=0.01)
    assert np.max(np.abs(run.command)) == pytest.approx(command_limit(m))

    class NoAntiWindup(PIDController):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            self.tt = math.inf

    raw = simulate_closed_loop(NoAntiWindup(m, dt=0.01), m, reference=1.0, duration=12.0, dt=0.01)
    assert np.max(run.angle) < np.max(raw.angle)


def test_policies_reset_their_state():
    m = preset("roll")
    for c in (PIDController(m), LQRController(m)):
        obs = np.array([0.0, 0.0, 0.002])  # small: no command limit
        first = [c.act(obs)[0] for _ in range(5)]
        c.reset()
        again = [c.act(obs)[0] for _ in range(5)]
        assert first == again
        assert first[0] != first[-1]  # there is internal state to reset


def test_bad_input_is_refused_before_computing():
    m = preset("pitch")
    with pytest.raises(ParameterError, match="dt = 0.0015"):
        LQRController(m, dt=0.0015)
    with pytest.raises(ParameterError, match="model must be an AxisModel"):
        PIDController("pitch")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="angle_error_max"):
        LQRController(m, angle_error_max=0.0)
    with pytest.raises(ParameterError, match="band"):
        step_metrics(PIDController(m), m, band=1.5)
