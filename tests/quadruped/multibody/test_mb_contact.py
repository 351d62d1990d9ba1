"""The soil force at the feet: law of record, compiled kernel, application as a Cartesian force."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from aquarom.quadruped.fivebar import home_pose
from aquarom.quadruped.soil import SOIL_PRESETS, sphere_plane_force
from aquarom.quadruped.multibody import RobotParams, ServoParams, SimOptions, build_model, foot_forces, plane_depth, resolve_soil


@pytest.mark.parametrize("name", ["firm_mud", "soft_clay", "dense_sand"])
def test_foot_forces_match_soil_law(name):
    soil = SOIL_PRESETS[name]
    rng = np.random.default_rng(0)
    pos = np.column_stack([rng.normal(size=50), rng.normal(size=50), 0.031 + rng.uniform(-0.002, 0.001, 50)])
    vel = rng.normal(scale=2e-3, size=(50, 3))
    ours = foot_forces(soil, 0.031, pos, vel)
    ref = sphere_plane_force(pos, vel, soil, radius=0.031)
    np.testing.assert_allclose(ours["force"], ref, rtol=1e-12, atol=1e-12)
    assert np.all(ours["normal"] >= 0)
    assert np.array_equal(ours["contact"], pos[:, 2] < 0.031)


def test_resolve_soil_names():
    assert resolve_soil("firm-mud") is SOIL_PRESETS["firm_mud"]
    assert plane_depth(0.031) == pytest.approx(0.0155)
    with pytest.raises(Exception, match="unknown soil preset"):
        resolve_soil("quicksand")


def test_explicit_kernel_equals_law():
    """The compiled per-step kernel (explicit mode) writes exactly the soil law's force."""
    from aquarom.quadruped.multibody._kernels import pre_kernel

    soil = SOIL_PRESETS["soft_clay"]
    rng = np.random.default_rng(1)
    nu = 20
    soil_act = np.arange(12, dtype=np.int64).reshape(4, 3)
    servo_act = np.arange(12, 20, dtype=np.int64).reshape(4, 2)
    act_len = np.zeros(nu)
    act_vel = np.zeros(nu)
    pos = np.column_stack([rng.normal(size=4), rng.normal(size=4), 0.031 - rng.uniform(0, 1e-3, 4)])
    vel = rng.normal(scale=2e-3, size=(4, 3))
    act_len[:12] = pos.ravel()
    act_vel[:12] = vel.ravel()
    ctrl = np.zeros(nu)
    fc = np.array([*soil.kernel_args(), 0.031, 0.0, 100.0, 1.0, 0.0, 1.0, 1e-3, 0.0, 1e300])
    f_prev = np.zeros((4, 3))
    pre_kernel(0, np.zeros(30), np.zeros(30), act_len, act_vel, ctrl, np.zeros((2, 6)), np.eye(3).ravel(), fc, soil_act,
               servo_act, np.zeros((4, 2), dtype=np.int64), np.zeros((1, 8)), np.zeros((1, 8)), np.zeros(8), np.zeros(12), 1,
               f_prev, np.zeros(4, dtype=np.bool_), np.zeros(30))
    ref = sphere_plane_force(pos, vel, soil, radius=0.031)
    np.testing.assert_allclose(ctrl[:12].reshape(4, 3), ref, rtol=1e-12, atol=1e-12)


def test_site_actuator_applies_cartesian_force():
    """The soil actuators apply J^T F at the foot centre: same generalized force as mj_applyFT."""
    robot = RobotParams()
    h = build_model(robot, ServoParams(), SimOptions(), home_pose(robot.leg))
    m = h.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(2)
    d.qpos[:] = m.qpos0
    d.qpos[7:] += rng.normal(scale=0.01, size=m.nq - 7)
    F = rng.normal(size=3) * 10
    d.ctrl[:] = 0
    d.ctrl[h.soil_act[2]] = F
    m2 = m  # servos off: zero gain
    m2.actuator_gainprm[h.servo_act.ravel(), 0] = 0
    m2.actuator_biasprm[h.servo_act.ravel(), :3] = 0
    mujoco.mj_forward(m2, d)
    qfrc = np.zeros(m.nv)
    body = m.site_bodyid[h.foot_site[2]]
    mujoco.mj_applyFT(m, d, F, np.zeros(3), d.site_xpos[h.foot_site[2]].copy(), int(body), qfrc)
    np.testing.assert_allclose(d.qfrc_actuator, qfrc, atol=1e-10)
