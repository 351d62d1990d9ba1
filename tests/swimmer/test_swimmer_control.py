"""The swimmer's policies: open-loop gaits against ``simulate``, the heading controller's closed loop."""

from __future__ import annotations

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.swimmer import simulate
from aquarom.swimmer.control import GaitPolicy, HeadingController

pytest.importorskip("gymnasium")

from aquarom.envs.swimmer import TridentSwimEnv  # noqa: E402


def _displacement(model, gait, interpolation, dt, strokes=10):
    p = GaitPolicy(gait, 2, dt, interpolation)
    env = TridentSwimEnv(model=model, interpolation=interpolation, frame_dt=dt, reset_noise_scale=0.0)
    o, _ = env.reset(options={"joint_angles": p.initial_joint_angles()})
    for _ in range(int(round(strokes * p.gait.period / dt))):
        o = env.step(p.act(o))[0]
    return np.hypot(*env.state[:2])


def _sim_displacement(model, gait, strokes=10):
    r = simulate(gait=gait, model=model, strokes=strokes)
    assert r.ok
    return np.hypot(*r.states[-1][:2])


def test_pf_sinusoid_policy_reproduces_simulate():
    """PF, linear interpolation at 0.04 s: the speed within 1 % (the interpolation of the sinusoid)."""
    ref = _sim_displacement("pf", "sinusoid")
    got = _displacement("pf", "sinusoid", "linear", 0.04)
    assert abs(got / ref - 1) < 0.01


def test_sc_rowing_policy_reproduces_simulate_and_converges_with_the_period():
    """SC rowing: the sampled Buehler clock cuts the 0.3 s power stroke's corners.

    Linear interpolation converges to ``simulate`` (15 % at 0.04 s, 5 % at 0.01 s); the hold
    also lacks the PD damping's rate feed-forward, so it stays within 25 % but does not converge.
    """
    ref = _sim_displacement("sc", "rowing")
    e_lin_04 = abs(_displacement("sc", "rowing", "linear", 0.04) / ref - 1)
    e_lin_01 = abs(_displacement("sc", "rowing", "linear", 0.01) / ref - 1)
    e_hold = abs(_displacement("sc", "rowing", "hold", 0.04) / ref - 1)
    assert e_lin_04 < 0.15
    assert e_lin_01 < 0.05
    assert e_lin_01 < e_lin_04
    assert e_hold < 0.25


def test_gait_policy_clock_and_reset():
    p = GaitPolicy("sinusoid", 2, 0.1, "linear")
    a1 = p.act()
    th = p.gait.evaluate(np.array([0.1]), 2)[0][0]
    assert np.allclose(a1, th)
    p.act()
    p.reset()
    assert np.array_equal(p.act(), a1)
    with pytest.raises(ParameterError, match="interpolation"):
        GaitPolicy(interpolation="cubic")


@pytest.mark.parametrize("target", [0.3, -0.3])
def test_heading_controller_turns_and_holds(target):
    """From heading 0 (joint noise 0.05 rad) to +-0.3 rad: within 0.05 rad after 30 s, held there to 80 s."""
    env = TridentSwimEnv(task="heading", target_heading=target, reset_noise_scale=0.05)
    c = HeadingController(target)
    o, _ = env.reset(seed=1)
    th = []
    for _ in range(2000):
        o = env.step(c.act(o))[0]
        th.append(o[0])
    err = np.abs(np.array(th) - target)
    assert err[:100].max() > 0.2  # it had to turn
    assert err[750:].max() < 0.05
    assert abs(c.offset) <= c.max_offset


def test_heading_controller_arguments():
    with pytest.raises(ParameterError, match="kp"):
        HeadingController(kp=-1.0)
    with pytest.raises(ParameterError, match="offset_sign"):
        HeadingController(offset_sign=0.5)
    c = HeadingController(0.5, direction=(1.0, 1.0))
    assert np.array_equal(c.direction, [1.0, 1.0])
