"""Foot trajectories (Table 3), joint trajectories (Fig. 8), gait phase offsets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.errors import ParameterError, WorkspaceError
from aquarom.quadruped import PAPER_LEG, forward_kinematics
from aquarom.quadruped.gait import (
    GAITS,
    TABLE3,
    TRAJECTORY_PRESETS,
    FootTrajectory,
    GaitOffsets,
    SineSignal,
    gait_trajectories,
    implied_speed,
    joint_trajectory,
    leg_phase_offsets,
    stride_length,
)


def test_signal_derivatives_match_finite_differences():
    s = SineSignal(amplitude=-0.3, bias=0.1, frequency=4.0, phase=0.7)
    t = np.linspace(0, 2, 50)
    h = 1e-6
    assert np.allclose(s.rate(t), (s.value(t + h) - s.value(t - h)) / (2 * h), atol=1e-7)
    assert np.allclose(s.accel(t), (s.rate(t + h) - s.rate(t - h)) / (2 * h), atol=1e-6)


def test_table3_is_an_ellipse_run_forward_while_lifted():
    t = TABLE3.times()
    p = TABLE3.position(t)
    x = (p[:, 0] - TABLE3.x.bias) / abs(TABLE3.x.amplitude)
    y = (p[:, 1] - TABLE3.y.bias) / TABLE3.y.amplitude
    assert np.allclose(x**2 + y**2, 1.0)
    v = TABLE3.velocity(t)
    lifted = p[:, 1] > TABLE3.y.bias + 1e-9
    assert np.all(v[lifted, 0] >= -1e-12)  # swing forwards
    assert np.all(v[~lifted & (p[:, 1] < TABLE3.y.bias - 1e-9), 0] <= 1e-12)  # stance backwards


def test_table3_about_the_base_origin_is_outside_the_workspace():
    with pytest.raises(WorkspaceError, match=r"t = 0 s.*nearest reachable point"):
        joint_trajectory(PAPER_LEG, TABLE3)


@pytest.mark.parametrize("name", ["table3-home", "walk-demo"])
def test_joint_speeds_match_time_derivative_of_angles(name):
    tr = TRAJECTORY_PRESETS[name]
    t = np.linspace(0, tr.period, 801)
    r = joint_trajectory(PAPER_LEG, tr, t)
    q = r.states
    dq = np.gradient(np.unwrap(q, axis=0), t, axis=0, edge_order=2)
    w = np.stack([r["omega1"], r["omega2"]], axis=-1)
    assert np.max(np.abs(dq - w)) < 1e-3 * np.max(np.abs(w))
    assert np.allclose(forward_kinematics(PAPER_LEG, q), tr.position(t), atol=1e-10)
    # periodic
    assert np.allclose(np.angle(np.exp(1j * (q[-1] - q[0]))), 0, atol=1e-9)


def test_user_trajectory_function():
    tr = TRAJECTORY_PRESETS["walk-demo"]
    t = np.linspace(0, 1, 11)
    r1 = joint_trajectory(PAPER_LEG, lambda tt: (tr.position(tt), tr.velocity(tt)), t)
    r2 = joint_trajectory(PAPER_LEG, tr, t)
    assert np.allclose(r1.states, r2.states) and np.allclose(r1["omega2"], r2["omega2"])
    with pytest.raises(ParameterError, match="t is required"):
        joint_trajectory(PAPER_LEG, lambda tt: (tt, tt))


def test_gait_offsets_delay_each_leg():
    tr = TRAJECTORY_PRESETS["walk-demo"]
    legs = gait_trajectories(tr, "walk")
    assert set(legs) == {"LF", "RF", "LH", "RH"}
    t = np.linspace(0, 3, 17)
    for leg, f in GAITS["walk"].items():
        assert np.allclose(legs[leg].position(t), tr.position(t - f * tr.period))
    # trot: diagonal pairs in phase, the pairs half a cycle apart
    off = leg_phase_offsets("trot")
    assert off["LF"] == off["RH"] and abs(off["LF"] - off["RF"]) == 0.5
    with pytest.raises(ParameterError, match="unknown gait"):
        leg_phase_offsets("gallop")
    # the registry's entries read like the {leg: offset} dicts they replace
    assert dict(GAITS["walk"]) == leg_phase_offsets("walk") == {"LH": 0.0, "LF": 0.25, "RH": 0.5, "RF": 0.75}
    assert GAITS["pronk"]["RH"] == 0.0 and "walk" in GAITS and GAITS["Walk"] is GAITS["walk"]
    with pytest.raises(ParameterError, match="lf"):
        GaitOffsets(lf=1.0)


def test_stride_and_speed_of_table3():
    assert stride_length(TABLE3) == pytest.approx(8.4e-4)
    assert implied_speed(TABLE3) == pytest.approx(4.2e-4 * 4 / math.pi)
    with pytest.raises(ParameterError, match="frequency"):
        FootTrajectory(y=SineSignal(frequency=3.0))
